"""The experiment's runs: the designs, the run directories and configurations, training and evaluation.

See :mod:`vo_gym.agents.rl.experiment` for the whole. Trainings and evaluations run at most
``workers`` at a time in spawned processes (:func:`vo_gym.agents.pool.run_tasks`); each is
resumable: a run whose policy has the budget is skipped, one cut short resumes from its newest
checkpoint (SB3 zips are unpickled: these are the user's own runs, so the experiment passes
``trust_pickle=True``), and evaluations are cached in the run directory (``eval-<split>.json``,
``eval-amortised.json``), keyed by the policy's step count and the seeds.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.pool import check_workers, run_tasks
from vo_gym.agents.rl.amortised import AmortisedTuner, evaluate_amortised
from vo_gym.agents.rl.config import apply_overrides, load_config
from vo_gym.agents.rl.episodes import evaluate_policies
from vo_gym.agents.rl.policies import LearnedPolicy
from vo_gym.agents.rl.policy_files import policy_steps
from vo_gym.agents.rl.seeds import AMORTISED_HELD_OUT_SEED, HELD_OUT_SEED0, STATIC_SEEDS, VALID_SEED0
from vo_gym.agents.rl.training import train
from vo_gym.core.io import write_text_atomic

__all__ = [
    "DESIGNS",
    "SCENARIOS",
    "Design",
    "Experiment",
    "run_dir",
    "run_config",
    "get_design",
    "check_scenario",
    "check_seed_sets",
    "is_complete",
    "train_runs",
    "episode_record",
    "evaluate_runs",
    "amortised_dir",
    "amortised_config",
    "train_amortised",
    "evaluate_amortised_runs",
]


@dataclass(frozen=True)
class Design:
    """A learned design: a shipped configuration (or YAML file) and overrides on top."""

    name: str
    config: str
    label: str
    overrides: tuple[str, ...] = ()


#: The designs of the experiment (their configurations are in ``agents/rl/hyperparams/``).
DESIGNS: dict[str, Design] = {
    d.name: d
    for d in (
        Design("ppo-residual", "VirtualObstacle-v0", "PPO, residual λ = 0.2 + 0.5 a"),
        Design("ppo-framestack", "VirtualObstacle-v0-framestack", "PPO, residual λ, 4 stacked frames"),
        Design("ppo-discrete", "VirtualObstacle-v0-discrete", "PPO, λ from 9 values"),
    )
}

SCENARIOS = ("random", "moving")


@dataclass
class Experiment:
    """What to train and evaluate.

    Attributes:
        root: the directory of the runs (``runs/experiment``).
        train_seeds: the training seeds (each a run; env ``k`` of seed ``s`` is seeded ``s + k``).
        timesteps: env steps per run.
        n_valid, valid_seed0: validation seeds ``valid_seed0 ..``.
        n_test, test_seed0: held-out seeds ``test_seed0 ..``.
        static_seeds: the static λ are tuned on training scenarios ``0 .. static_seeds - 1``.
        vec_env: the training vector env (``native``, ``dummy`` or ``subproc``).
        overrides: ``key=value`` applied to every design's configuration (e.g. for a quick test).
        n_boot: bootstrap resamples of the intervals.
    """

    root: Path = Path("runs/experiment")
    train_seeds: tuple[int, ...] = (0, 1000, 2000)
    timesteps: int = 500_000
    n_valid: int = 100
    valid_seed0: int = VALID_SEED0
    n_test: int = 200
    test_seed0: int | None = None
    static_seeds: int = STATIC_SEEDS
    vec_env: str = "native"
    overrides: tuple[str, ...] = ()
    n_boot: int = 2000

    def __post_init__(self) -> None:
        self.root = Path(self.root)
        if self.test_seed0 is None:
            self.test_seed0 = HELD_OUT_SEED0
        for name in ("timesteps", "n_valid", "n_test", "static_seeds", "n_boot"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {v!r}")
        seeds = list(self.train_seeds)
        if not seeds or any(
            isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0 for s in seeds
        ):
            raise ValueError(f"train_seeds must be whole numbers >= 0, got {self.train_seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"train_seeds must be distinct, got {self.train_seeds!r}")
        self.train_seeds = tuple(int(s) for s in seeds)

    @property
    def valid_seeds(self) -> list[int]:
        return list(range(self.valid_seed0, self.valid_seed0 + self.n_valid))

    @property
    def test_seeds(self) -> list[int]:
        return list(range(int(self.test_seed0), int(self.test_seed0) + self.n_test))

    def seeds(self, split: str) -> list[int]:
        if split not in ("valid", "test"):
            raise ValueError(f"split must be 'valid' or 'test', got {split!r}")
        return self.valid_seeds if split == "valid" else self.test_seeds


def get_design(name: str) -> Design:
    """The design ``name`` of :data:`DESIGNS` (``ValueError`` naming the known ones)."""
    if name not in DESIGNS:
        raise ValueError(f"design {name!r} is not one of {sorted(DESIGNS)}")
    return DESIGNS[name]


def check_scenario(name: str) -> str:
    """``name`` if it is one of :data:`SCENARIOS` (``ValueError`` otherwise)."""
    if name not in SCENARIOS:
        raise ValueError(f"scenario {name!r} is not one of {list(SCENARIOS)}")
    return name


def run_dir(exp: Experiment, design: str, scenario: str, seed: int) -> Path:
    """``<root>/<design>/<scenario>/seed<seed>``."""
    return exp.root / get_design(design).name / check_scenario(scenario) / f"seed{int(seed)}"


def run_config(exp: Experiment, design: str, scenario: str, seed: int) -> dict[str, Any]:
    """The resolved configuration of one run: the design's, on ``scenario``, with ``seed`` and the budget."""
    d = get_design(design)
    cfg = load_config(d.config)
    items = [
        *d.overrides,
        f"env_kwargs.scenario={check_scenario(scenario)}",
        f"seed={int(seed)}",
        f"total_timesteps={int(exp.timesteps)}",
        f"vec_env={exp.vec_env}",
        *exp.overrides,
    ]
    return apply_overrides(cfg, items)


def check_seed_sets(exp: Experiment, cfgs: Sequence[Mapping[str, Any]]) -> None:
    """Refuse validation or held-out seeds that meet a training seed, the evaluation callback's seed,
    the static-λ seeds, or each other (``ValueError`` naming the clash)."""
    used: dict[int, str] = {}
    for cfg in cfgs:
        s, n = int(cfg["seed"]), int(cfg["n_envs"])
        for k in range(s, s + n):
            used[k] = f"training seed {s}"
        used[int(cfg["eval_seed"])] = "the evaluation callback's eval_seed"
    for k in range(exp.static_seeds):
        used.setdefault(k, "the static-λ seeds")
    valid = set(exp.valid_seeds)
    for split, seeds in (("validation", exp.valid_seeds), ("held-out", exp.test_seeds)):
        for k in seeds:
            if k in used:
                raise ValueError(f"{split} seed {k} is also {used[k]}; move the {split} seeds")
    both = valid & set(exp.test_seeds)
    if both:
        raise ValueError(f"validation and held-out seeds overlap at {sorted(both)[:5]}")


def _rollout(cfg: Mapping[str, Any]) -> int:
    hp = cfg["hyperparams"]
    if cfg["algo"] in ("ppo", "a2c"):
        return int(hp.get("n_steps", 2048 if cfg["algo"] == "ppo" else 5)) * int(cfg["n_envs"])
    return int(cfg["n_envs"])


def is_complete(out: Path, cfg: Mapping[str, Any]) -> bool:
    """The run's final policy has the budget (PPO trains whole rollouts, so it may exceed it a little)."""
    steps = policy_steps(out / "policy.safetensors")
    return steps is not None and steps + _rollout(cfg) > int(cfg["total_timesteps"])


def _train_one(job: tuple[dict[str, Any], str]) -> dict[str, Any]:
    """One run ``(cfg, out)`` (in a worker process); it resumes from its newest checkpoint."""
    cfg, out = job
    r = train(
        cfg,
        out,
        resume=True,
        trust_pickle=True,  # resuming the experiment's own checkpoints
        command=f"vo-gym rl-experiment train (seed {cfg['seed']}, {cfg['total_timesteps']} steps)",
    )
    return {"out": out, "steps": r.num_timesteps, "wall_time_s": r.wall_time}


def _log_trained(log: Any, done: list[dict[str, Any]]) -> Any:
    """``on_result`` of :func:`~vo_gym.agents.pool.run_tasks` for trainings: keep the record, log it."""

    def on_result(_: int, rec: dict[str, Any]) -> None:
        done.append(rec)
        log(f"{rec['out']}: {rec['steps']} steps, {rec['wall_time_s']:.0f} s")

    return on_result


def _run_jobs(fn: Any, jobs: list[Any], workers: int, on_result: Any, *, progress: bool, desc: str) -> None:
    """:func:`~vo_gym.agents.pool.run_tasks` with a bar of the finished jobs on stderr (``progress``)."""
    from tqdm.auto import tqdm

    with tqdm(total=len(jobs), desc=desc, unit="run", file=sys.stderr, disable=not progress) as bar:

        def done(i: int, rec: Any) -> None:
            on_result(i, rec)
            bar.update(1)

        run_tasks(fn, jobs, workers, done)


def _pending(runs: Iterable[tuple[dict[str, Any], Path]], log: Any) -> list[tuple[dict[str, Any], str]]:
    """The jobs ``(cfg, out)`` of :func:`_train_one` for the runs ``(cfg, out)`` that are not complete (a
    complete one is logged and skipped)."""
    jobs = []
    for cfg, out in runs:
        if is_complete(out, cfg):
            log(f"{out}: complete, skipped")
            continue
        jobs.append((cfg, str(out)))
    return jobs


def _train_jobs(
    jobs: list[tuple[dict[str, Any], str]], workers: int, log: Any, *, progress: bool, desc: str
) -> list[dict[str, Any]]:
    """Train ``jobs`` (:func:`_pending`), at most ``workers`` at a time; one record per run, each logged."""
    done: list[dict[str, Any]] = []
    _run_jobs(_train_one, jobs, workers, _log_trained(log, done), progress=progress, desc=desc)
    return done


def train_runs(
    exp: Experiment,
    designs: Sequence[str],
    scenario: str,
    *,
    workers: int = 2,
    log: Any = print,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Train every (design, seed) run on ``scenario``, at most ``workers`` at a time (spawned processes).

    Complete runs are skipped; the others start or resume. Returns one record per run trained now.
    ``progress``: a bar of the runs finished, on stderr.
    """
    check_workers(workers)
    runs = (
        (run_config(exp, design, scenario, seed), run_dir(exp, design, scenario, seed))
        for design in designs
        for seed in exp.train_seeds
    )
    jobs = _pending(runs, log)
    check_seed_sets(exp, [c for c, _ in jobs])
    return _train_jobs(jobs, workers, log, progress=progress, desc="train runs")


# -- evaluation ---------------------------------------------------------------------------------------


def episode_record(e: Any) -> dict[str, Any]:
    """An :class:`~vo_gym.agents.rl.episodes.Episode` as the experiment's JSON caches keep it."""
    return {
        "seed": int(e.seed),
        "reached": bool(e.reached),
        "collided": bool(e.collided),
        "fitness": float(e.fitness) if math.isfinite(e.fitness) else None,
        "min_safe": float(e.min_safe),
        "length_ratio": float(e.length_ratio),
        "steps": int(e.steps),
        "mean_lambda": float(e.lams.mean()) if e.lams.size else None,
    }


def _evaluate_one(job: tuple[str, str, list[int], str]) -> dict[str, Any]:
    """``(run, split, seeds, scenario)``: the policy on ``seeds``, cached in ``<run>/eval-<split>.json``."""
    run, split, seeds, scenario = job
    path = Path(run) / f"eval-{split}.json"
    steps = policy_steps(Path(run) / "policy.safetensors")
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("num_timesteps") == steps and old.get("seeds") == seeds:
            return old
    policy = LearnedPolicy.from_run(run, name="learned")
    env_kwargs = {**policy.env_kwargs, "scenario": scenario}
    t0 = time.perf_counter()
    episodes = evaluate_policies([policy], env_kwargs, seeds)
    rec = {
        "run": str(run),
        "split": split,
        "num_timesteps": steps,
        "seeds": seeds,
        "wall_time_s": round(time.perf_counter() - t0, 1),
        "episodes": [episode_record(e) for e in episodes],
    }
    write_text_atomic(path, json.dumps(rec) + "\n")
    return rec


def evaluate_runs(
    exp: Experiment,
    designs: Sequence[str],
    scenario: str,
    splits: Sequence[str] = ("valid", "test"),
    *,
    workers: int = 2,
    log: Any = print,
    progress: bool = False,
) -> None:
    """Evaluate every complete run of ``designs`` on ``scenario`` on each split (cached per run);
    ``progress``: a bar of the evaluations finished."""
    jobs = []
    for design in designs:
        for seed in exp.train_seeds:
            out = run_dir(exp, design, scenario, seed)
            if not is_complete(out, run_config(exp, design, scenario, seed)):
                log(f"{out}: not trained to its budget yet, not evaluated")
                continue
            for split in splits:
                jobs.append((str(out), split, exp.seeds(split), scenario))

    def on_result(_: int, rec: dict[str, Any]) -> None:
        log(f"{rec['run']} {rec['split']}: {len(rec['episodes'])} episodes")

    _run_jobs(_evaluate_one, jobs, workers, on_result, progress=progress, desc="evaluations")


# -- amortised λ (LambdaTuning-v0) ---------------------------------------------------------------------


def amortised_dir(exp: Experiment, seed: int) -> Path:
    """``<root>/amortised/seed<seed>``."""
    return exp.root / "amortised" / f"seed{int(seed)}"


def amortised_config(exp: Experiment, seed: int, timesteps: int | None = None) -> dict[str, Any]:
    """The shipped ``LambdaTuning-v0.yml`` (SAC, the env's collision-aware reward) with ``seed``."""
    items = [f"seed={int(seed)}"] + ([f"total_timesteps={int(timesteps)}"] if timesteps else [])
    return apply_overrides(load_config("LambdaTuning-v0"), items)


def train_amortised(
    exp: Experiment,
    *,
    timesteps: int | None = None,
    workers: int = 2,
    log: Any = print,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Train the amortised policy with each training seed (resumable; complete runs skipped);
    ``progress``: a bar of the runs finished."""
    runs = [(amortised_config(exp, seed, timesteps), amortised_dir(exp, seed)) for seed in exp.train_seeds]
    if any(cfg["env_kwargs"].get("collision_blind") for cfg, _ in runs):
        raise ValueError(
            "the amortised experiment trains on the collision-aware reward: collision_blind must be false"
        )
    return _train_jobs(_pending(runs, log), workers, log, progress=progress, desc="amortised runs")


def _evaluate_amortised_one(job: tuple[str, int, int]) -> dict[str, Any]:
    """The amortised run ``(run, n_configs, static_configs)`` on held-out configurations, cached in
    ``<run>/eval-amortised.json``."""
    run, n_configs, static_configs = job
    path = Path(run) / "eval-amortised.json"
    steps = policy_steps(Path(run) / "policy.safetensors")
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("num_timesteps") == steps and old.get("n_configs") == n_configs:
            return old
    tuner = AmortisedTuner.from_run(run)
    t0 = time.perf_counter()
    try:
        results, info = evaluate_amortised(
            tuner, n_configs, seed=AMORTISED_HELD_OUT_SEED, static_configs=static_configs
        )
    finally:
        tuner.close()
    rows = [r.row() for r in results]
    rec = {
        "run": run,
        "num_timesteps": steps,
        "n_configs": n_configs,
        "info": info,
        "configs": rows,
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    write_text_atomic(path, json.dumps(rec) + "\n")
    return rec


def evaluate_amortised_runs(
    exp: Experiment,
    *,
    n_configs: int = 200,
    static_configs: int = 200,
    workers: int = 2,
    progress: bool = False,
) -> None:
    """Each amortised run against the per-configuration optimum on held-out configurations (cached);
    ``progress``: a bar of the runs evaluated."""
    runs = [
        str(amortised_dir(exp, s))
        for s in exp.train_seeds
        if (amortised_dir(exp, s) / "policy.safetensors").is_file()
    ]
    jobs = [(r, n_configs, static_configs) for r in runs]
    _run_jobs(
        _evaluate_amortised_one,
        jobs,
        workers,
        lambda _, rec: None,
        progress=progress,
        desc="amortised evaluations",
    )
