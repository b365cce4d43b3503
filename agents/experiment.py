"""Learned λ designs over several training seeds, against the best static λ (``scripts/rl_experiment.py``).

An experiment trains each *design* (a shipped configuration, :data:`DESIGNS`) on a scenario kind
(``random``, ``moving``) with several training seeds, evaluates every trained seed on *validation*
seeds (for choosing a design) and on *held-out* seeds (for the report; nothing is chosen on them),
measures the two static λ of the tuning harness and of the env grid on the training seeds, and
aggregates across training seeds (:mod:`vo_gym.agents.stats`: interquartile mean and bootstrap
intervals, the paired difference of F against the static λ). The result is
``docs/results/rl-summary.json`` (:func:`build_summary`), from which the tables of ``docs/rl.md`` are
generated (:func:`write_docs`).

The steps, each resumable:

- :func:`train_runs`: the runs ``<root>/<design>/<scenario>/seed<seed>``, at most ``workers`` at a
  time in spawned processes; a run whose policy has the budget is skipped, one cut short resumes
  from its newest checkpoint (SB3 zips are unpickled: these are the user's own runs, so the
  experiment passes ``trust_pickle=True``);
- :func:`evaluate_runs`: each run's policy on the validation and the held-out seeds, cached in the
  run directory (``eval-<split>.json``, keyed by the policy's step count and the seeds);
- :func:`measure_static`: the harness' and the env grid's static λ on the training seeds
  ``0 .. static_seeds - 1``, and their episodes on both seed sets (``<root>/static-<scenario>.json``).

Seeds: training env ``k`` of a run of seed ``s`` starts from scenario ``s + k``; the evaluation
callback uses ``eval_seed`` (10 000); static λ are tuned on scenarios ``0 .. 99``; validation seeds
start at :data:`VALID_SEED0` (500 000), held-out seeds at
:data:`~vo_gym.agents.evaluation.HELD_OUT_SEED0` (1 000 000). :func:`check_seed_sets` refuses any overlap.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.core.io import write_text_atomic

__all__ = [
    "DESIGNS",
    "Design",
    "Experiment",
    "VALID_SEED0",
    "FAILURE_SCORE",
    "check_seed_sets",
    "run_dir",
    "run_config",
    "policy_steps",
    "train_runs",
    "evaluate_runs",
    "measure_static",
    "choose_design",
    "build_summary",
    "check_summary",
    "summary_tables",
    "write_docs",
    "amortised_dir",
    "amortised_config",
    "train_amortised",
    "evaluate_amortised_runs",
    "amortised_entry",
    "merge_summaries",
]

VALID_SEED0 = 500_000
"""Validation seeds (for choosing a design) start here: above every training seed, below the held-out ones."""

FAILURE_SCORE = 1000.0
"""The score of an episode that did not reach the goal, in the interquartile mean of F (the harness'
failure penalty, :data:`vo_gym.core.algorithm2.DEFAULT_FAILURE_PENALTY`): worse than any reached path."""


@dataclass(frozen=True)
class Design:
    """A learned design: a shipped configuration (or YAML file) and overrides on top."""

    name: str
    config: str
    label: str
    overrides: tuple[str, ...] = ()


#: The designs of the experiment (their configurations are in ``agents/hyperparams/``).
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
    static_seeds: int = 100
    vec_env: str = "native"
    overrides: tuple[str, ...] = ()
    n_boot: int = 2000

    def __post_init__(self) -> None:
        from vo_gym.agents.evaluation import HELD_OUT_SEED0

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


def _design(name: str) -> Design:
    if name not in DESIGNS:
        raise ValueError(f"design {name!r} is not one of {sorted(DESIGNS)}")
    return DESIGNS[name]


def _scenario(name: str) -> str:
    if name not in SCENARIOS:
        raise ValueError(f"scenario {name!r} is not one of {list(SCENARIOS)}")
    return name


def run_dir(exp: Experiment, design: str, scenario: str, seed: int) -> Path:
    """``<root>/<design>/<scenario>/seed<seed>``."""
    return exp.root / _design(design).name / _scenario(scenario) / f"seed{int(seed)}"


def run_config(exp: Experiment, design: str, scenario: str, seed: int) -> dict[str, Any]:
    """The resolved configuration of one run: the design's, on ``scenario``, with ``seed`` and the budget."""
    from vo_gym.agents.run_config import apply_overrides, load_config

    d = _design(design)
    cfg = load_config(d.config)
    items = [
        *d.overrides,
        f"env_kwargs.scenario={_scenario(scenario)}",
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


def policy_steps(path: Path) -> int | None:
    """The step count recorded in a ``policy.safetensors`` (None if there is no readable file)."""
    try:
        from safetensors import safe_open

        with safe_open(str(path), framework="pt") as fh:
            return int((fh.metadata() or {}).get("num_timesteps", "0"))
    except Exception:  # a missing or damaged file: the run is not complete
        return None


def _rollout(cfg: Mapping[str, Any]) -> int:
    hp = cfg["hyperparams"]
    if cfg["algo"] in ("ppo", "a2c"):
        return int(hp.get("n_steps", 2048 if cfg["algo"] == "ppo" else 5)) * int(cfg["n_envs"])
    return int(cfg["n_envs"])


def _complete(out: Path, cfg: Mapping[str, Any]) -> bool:
    """The run's final policy has the budget (PPO trains whole rollouts, so it may exceed it a little)."""
    steps = policy_steps(out / "policy.safetensors")
    return steps is not None and steps + _rollout(cfg) > int(cfg["total_timesteps"])


def _train_one(cfg: dict[str, Any], out: str) -> dict[str, Any]:
    """One run in a worker process (resumes from the newest checkpoint)."""
    from vo_gym.agents.training import train

    r = train(
        cfg,
        out,
        resume=True,
        trust_pickle=True,  # resuming the experiment's own checkpoints
        command=f"scripts/rl_experiment.py train (seed {cfg['seed']}, {cfg['total_timesteps']} steps)",
    )
    return {"out": out, "steps": r.num_timesteps, "wall_time_s": r.wall_time}


def train_runs(
    exp: Experiment,
    designs: Sequence[str],
    scenario: str,
    *,
    workers: int = 2,
    log: Any = print,
) -> list[dict[str, Any]]:
    """Train every (design, seed) run on ``scenario``, at most ``workers`` at a time (spawned processes).

    Complete runs are skipped; the others start or resume. Returns one record per run trained now.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    jobs = []
    for design in designs:
        for seed in exp.train_seeds:
            cfg = run_config(exp, design, scenario, seed)
            out = run_dir(exp, design, scenario, seed)
            if _complete(out, cfg):
                log(f"{out}: complete, skipped")
                continue
            jobs.append((cfg, str(out)))
    check_seed_sets(exp, [c for c, _ in jobs])
    done = []
    if not jobs:
        return done
    if workers == 1 or len(jobs) == 1:
        for cfg, out in jobs:
            done.append(_train_one(cfg, out))
            log(f"{out}: {done[-1]['steps']} steps")
        return done
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
        futures = {pool.submit(_train_one, cfg, out): out for cfg, out in jobs}
        for fut in as_completed(futures):
            rec = fut.result()
            done.append(rec)
            log(f"{rec['out']}: {rec['steps']} steps, {rec['wall_time_s']:.0f} s")
    return done


# -- evaluation ---------------------------------------------------------------------------------------


def _episode_record(e: Any) -> dict[str, Any]:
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


def _evaluate_one(run: str, split: str, seeds: list[int], scenario: str) -> dict[str, Any]:
    """The policy of ``run`` on ``seeds``, cached in ``<run>/eval-<split>.json``."""
    from vo_gym.agents.evaluation import LearnedPolicy, evaluate_policies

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
        "episodes": [_episode_record(e) for e in episodes],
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
) -> None:
    """Evaluate every complete run of ``designs`` on ``scenario`` on each split (cached per run)."""
    jobs = []
    for design in designs:
        for seed in exp.train_seeds:
            out = run_dir(exp, design, scenario, seed)
            if not _complete(out, run_config(exp, design, scenario, seed)):
                log(f"{out}: not trained to its budget yet, not evaluated")
                continue
            for split in splits:
                jobs.append((str(out), split, exp.seeds(split), scenario))
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            _evaluate_one(*job)
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
        for fut in as_completed([pool.submit(_evaluate_one, *job) for job in jobs]):
            rec = fut.result()
            log(f"{rec['run']} {rec['split']}: {len(rec['episodes'])} episodes")


def _static_penalties(exp: Experiment) -> dict[str, float]:
    from vo_gym.agents.run_evaluation import _training_penalties

    return _training_penalties(run_config(exp, "ppo-residual", "random", exp.train_seeds[0])["wrappers"])


def measure_static(exp: Experiment, scenario: str, *, log: Any = print) -> dict[str, Any]:
    """The harness' and the env grid's best static λ on the training scenarios ``0 .. static_seeds - 1``
    of ``scenario``, and their episodes on the validation and the held-out seeds; cached in
    ``<root>/static-<scenario>.json``."""
    from vo_gym.agents.evaluation import (
        StaticLambdaPolicy,
        best_static_lambda,
        env_grid_lambda,
        evaluate_policies,
    )

    path = exp.root / f"static-{_scenario(scenario)}.json"
    key = {
        "static_seeds": exp.static_seeds,
        "valid": exp.valid_seeds,
        "test": exp.test_seeds,
        "overrides": list(exp.overrides),
    }
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("key") == key:
            return old
    cfg = run_config(exp, "ppo-residual", scenario, exp.train_seeds[0])
    env_kwargs = dict(cfg["env_kwargs"])
    seeds = range(exp.static_seeds)
    t0 = time.perf_counter()
    lam_h, res = best_static_lambda(env_kwargs, seeds, collisions="fail")
    t_h = time.perf_counter() - t0
    pen = _static_penalties(exp)
    t0 = time.perf_counter()
    lam_e, grid = env_grid_lambda(
        env_kwargs, seeds, unreached_penalty=pen["unreached"], collision_penalty=pen["collision"]
    )
    t_e = time.perf_counter() - t0
    log(f"static λ on {scenario}: harness {lam_h:.2f} ({t_h:.0f} s), env grid {lam_e:.2f} ({t_e:.0f} s)")
    out: dict[str, Any] = {
        "key": key,
        "scenario": scenario,
        "harness": {
            "lambda": float(lam_h),
            "method": "grid (Algorithm 2, 101 points), collisions='fail', mean over the scenarios",
            "train_success": float(res.best.success),
            "train_collision": None
            if getattr(res.best, "collision", None) is None
            else float(res.best.collision),
            "train_score": float(res.best.score),
            "wall_time_s": round(t_h, 1),
        },
        "env_grid": {
            "lambda": float(lam_e),
            "method": "grid of 21 λ in the env, the mean FitnessReward + CollisionPenalty return",
            "grid": grid,
            **pen,
            "wall_time_s": round(t_e, 1),
        },
    }
    for which in ("harness", "env_grid"):
        lam = out[which]["lambda"]
        pol = StaticLambdaPolicy(name=f"static {lam:g}", lam=lam)
        for split in ("valid", "test"):
            eps = evaluate_policies([pol], env_kwargs, exp.seeds(split))
            out[which][split] = [_episode_record(e) for e in eps]
    write_text_atomic(path, json.dumps(out) + "\n")
    return out


# -- aggregation --------------------------------------------------------------------------------------


def _load_eval(exp: Experiment, design: str, scenario: str, split: str) -> list[dict[str, Any]]:
    """The cached evaluations of the design's seeds on ``split`` (complete runs only)."""
    out = []
    for seed in exp.train_seeds:
        run = run_dir(exp, design, scenario, seed)
        p = run / f"eval-{split}.json"
        if p.is_file():
            rec = json.loads(p.read_text())
            steps = policy_steps(run / "policy.safetensors")
            if steps is not None and (
                rec.get("num_timesteps") != steps or not _complete(run, run_config(exp, design, scenario, seed))
            ):
                continue  # an evaluation of another policy, or a run short of this experiment's budget
            if rec.get("seeds") == exp.seeds(split):
                rec["train_seed"] = seed
                out.append(rec)
    return out


def _f_scores(episodes: Sequence[Mapping[str, Any]]) -> np.ndarray:
    return np.array([e["fitness"] if e["reached"] else FAILURE_SCORE for e in episodes], dtype=np.float64)


def _rates(episodes: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(episodes)
    reached = [e["fitness"] for e in episodes if e["reached"]]
    return {
        "episodes": n,
        "success": sum(e["reached"] for e in episodes) / n,
        "collision": sum(e["collided"] for e in episodes) / n,
        "timeout": sum((not e["reached"]) and not e["collided"] for e in episodes) / n,
        "margin_violation": sum(e["min_safe"] < 0 for e in episodes) / n,
        "mean_F": float(np.mean(reached)) if reached else None,
        "mean_lambda": float(np.mean([e["mean_lambda"] for e in episodes if e["mean_lambda"] is not None])),
    }


def _paired_matrix(
    runs: Sequence[Sequence[Mapping[str, Any]]], static: Sequence[Mapping[str, Any]]
) -> np.ndarray:
    """``F(run r, seed s) - F(static, seed s)`` where both reached, NaN elsewhere (runs x seeds)."""
    fs = np.array([e["fitness"] if e["reached"] else np.nan for e in static], dtype=np.float64)
    out = np.full((len(runs), len(static)), np.nan)
    for r, eps in enumerate(runs):
        fr = np.array([e["fitness"] if e["reached"] else np.nan for e in eps], dtype=np.float64)
        out[r] = fr - fs
    return out


def _paired(
    runs: Sequence[Sequence[Mapping[str, Any]]], static: Sequence[Mapping[str, Any]], n_boot: int
) -> dict[str, Any]:
    from vo_gym.agents.stats import paired_difference_ci

    m = _paired_matrix(runs, static)
    ok = np.isfinite(m)
    out = {
        "pairs": int(ok.sum()),
        "learned_lower": int(np.sum(m[ok] < 0)),
        "learned_higher": int(np.sum(m[ok] > 0)),
    }
    if not ok.any():
        return {**out, "mean": None, "lo": None, "hi": None}
    mean, lo, hi = paired_difference_ci(m, n_boot=n_boot, seed=0)
    return {**out, "mean": mean, "lo": lo, "hi": hi}


def _aggregate(runs: Sequence[Sequence[Mapping[str, Any]]], n_boot: int) -> dict[str, Any]:
    """IQM of F (failures scored :data:`FAILURE_SCORE`) over runs x seeds with a stratified bootstrap
    interval; the mean of each rate over the runs with a bootstrap interval over the runs and seeds."""
    from vo_gym.agents.stats import iqm, stratified_bootstrap_ci

    scores = np.stack([_f_scores(eps) for eps in runs])
    agg: dict[str, Any] = {"runs": len(runs)}
    v, lo, hi = stratified_bootstrap_ci(scores, iqm, n_boot=n_boot, seed=0)
    agg["iqm_F"] = {"value": v, "lo": lo, "hi": hi}
    for key in ("reached", "collided"):
        m = np.stack([[float(e[key]) for e in eps] for eps in runs])
        v, lo, hi = stratified_bootstrap_ci(m, lambda x: float(np.mean(x)), n_boot=n_boot, seed=0)
        agg["success" if key == "reached" else "collision"] = {"value": v, "lo": lo, "hi": hi}
    per_seed = [_rates(eps)["mean_F"] for eps in runs]
    finite = [x for x in per_seed if x is not None]
    agg["mean_F_over_seeds"] = float(np.mean(finite)) if finite else None
    agg["iqm_mean_F_over_seeds"] = iqm(np.array(finite)) if finite else None
    return agg


def _static_entry(static: Mapping[str, Any], which: str, split: str) -> dict[str, Any]:
    from vo_gym.agents.stats import iqm

    eps = static[which][split]
    r = _rates(eps)
    return {
        "scenario": static["scenario"],
        "lambda": static[which]["lambda"],
        "source": which,
        "success": r["success"],
        "collision": r["collision"],
        "mean_F": r["mean_F"],
        "timeout": r["timeout"],
        "margin_violation": r["margin_violation"],
        "iqm_F": float(iqm(_f_scores(eps))),
        "episodes": r["episodes"],
    }


def _wall(run: Path) -> dict[str, Any]:
    p = run / "summary.json"
    if not p.is_file():
        return {}
    sessions = json.loads(p.read_text())
    steps = sum(s["num_timesteps"] - s["started_at_step"] for s in sessions)
    wall = sum(s["wall_time_s"] for s in sessions)
    return {
        "train_steps": int(sessions[-1]["num_timesteps"]),
        "wall_time_s": round(wall, 1),
        "s_per_million_steps": round(wall / steps * 1e6, 1) if steps else None,
        "sessions": len(sessions),
    }


def method_entry(
    exp: Experiment, design: str, scenario: str, static: Mapping[str, Any]
) -> dict[str, Any] | None:
    """The summary's entry of one design on one scenario kind (None if no seed is evaluated)."""
    test = _load_eval(exp, design, scenario, "test")
    valid = {r["train_seed"]: r for r in _load_eval(exp, design, scenario, "valid")}
    if not test:
        return None
    cfg = run_config(exp, design, scenario, exp.train_seeds[0])
    seeds = []
    for rec in test:
        s = rec["train_seed"]
        eps = rec["episodes"]
        entry = {"seed": s, **_rates(eps)}
        entry["vs_env_grid"] = _paired([eps], static["env_grid"]["test"], exp.n_boot)
        entry["vs_harness"] = _paired([eps], static["harness"]["test"], exp.n_boot)
        if s in valid:
            v = valid[s]["episodes"]
            entry["valid"] = {
                **_rates(v),
                "vs_env_grid": _paired([v], static["env_grid"]["valid"], exp.n_boot),
            }
        entry.update(_wall(run_dir(exp, design, scenario, s)))
        seeds.append(entry)
    runs = [rec["episodes"] for rec in test]
    out = {
        "name": design,
        "label": _design(design).label,
        "scenario": scenario,
        "config": _design(design).config,
        "algo": cfg["algo"],
        "vec_env": cfg["vec_env"],
        "n_envs": cfg["n_envs"],
        "timesteps": cfg["total_timesteps"],
        "seeds": seeds,
        "aggregate": {
            **_aggregate(runs, exp.n_boot),
            "vs_env_grid": _paired(runs, static["env_grid"]["test"], exp.n_boot),
            "vs_harness": _paired(runs, static["harness"]["test"], exp.n_boot),
        },
    }
    if len(valid) == len(test):
        vruns = [valid[r["train_seed"]]["episodes"] for r in test]
        out["valid_aggregate"] = {
            **_aggregate(vruns, exp.n_boot),
            "vs_env_grid": _paired(vruns, static["env_grid"]["valid"], exp.n_boot),
        }
    walls = [s["s_per_million_steps"] for s in seeds if s.get("s_per_million_steps")]
    out["s_per_million_steps"] = round(float(np.mean(walls)), 1) if walls else None
    return out


def choose_design(methods: Sequence[Mapping[str, Any]], static_valid_collision: float) -> str | None:
    """The design chosen on the VALIDATION seeds: the lowest mean paired difference of F against the
    env grid's static λ among the designs whose mean collision rate is no higher than the static λ's;
    if none is that safe, the one with the fewest collisions. None if no design has validation results."""
    cands = [
        m
        for m in methods
        if "valid_aggregate" in m and m["valid_aggregate"]["vs_env_grid"]["mean"] is not None
    ]
    if not cands:
        return None
    safe = [m for m in cands if m["valid_aggregate"]["collision"]["value"] <= static_valid_collision + 1e-12]
    if safe:
        return min(safe, key=lambda m: m["valid_aggregate"]["vs_env_grid"]["mean"])["name"]
    return min(cands, key=lambda m: m["valid_aggregate"]["collision"]["value"])["name"]


def build_summary(exp: Experiment, designs: Sequence[str] | None = None) -> dict[str, Any]:
    """``rl-summary.json``: ``methods`` (per design and scenario kind, per training seed and aggregated)
    and ``static`` (the env grid's best static λ per scenario kind, on the held-out seeds), plus the
    harness' λ, the chosen design and the settings."""
    designs = list(designs or DESIGNS)
    methods, static_rows, harness_rows, chosen = [], [], [], {}
    for scenario in SCENARIOS:
        path = exp.root / f"static-{scenario}.json"
        if not path.is_file():
            continue
        static = json.loads(path.read_text())
        entry = _static_entry(static, "env_grid", "test")
        entry["train_grid"] = static["env_grid"]["grid"]
        entry["valid"] = _static_entry(static, "env_grid", "valid")
        static_rows.append(entry)
        h = _static_entry(static, "harness", "test")
        h["train"] = {k: static["harness"][k] for k in ("train_success", "train_collision", "train_score")}
        h["valid"] = _static_entry(static, "harness", "valid")
        harness_rows.append(h)
        ms = [m for m in (method_entry(exp, d, scenario, static) for d in designs) if m is not None]
        methods.extend(ms)
        if scenario == "random":
            chosen["random"] = choose_design(ms, entry["valid"]["collision"])
    amortised = amortised_entry(exp)
    return {
        "methods": methods,
        "static": static_rows,
        **({"amortised": amortised} if amortised else {}),
        "static_harness": harness_rows,
        "chosen_design": chosen,
        "settings": {
            "train_seeds": list(exp.train_seeds),
            "timesteps": exp.timesteps,
            "valid_seeds": [exp.valid_seeds[0], exp.valid_seeds[-1]],
            "test_seeds": [exp.test_seeds[0], exp.test_seeds[-1]],
            "static_seeds": [0, exp.static_seeds - 1],
            "failure_score": FAILURE_SCORE,
            "n_boot": exp.n_boot,
            "vec_env": exp.vec_env,
            "overrides": list(exp.overrides),
        },
    }


def check_summary(summary: Mapping[str, Any]) -> None:
    """Raise ``ValueError`` unless ``summary`` has the keys of ``rl-summary.json``."""
    if not isinstance(summary, Mapping) or not {"methods", "static"} <= set(summary):
        raise ValueError("summary must be a mapping with 'methods' and 'static'")
    for m in summary["methods"]:
        for k in ("name", "scenario", "seeds"):
            if k not in m:
                raise ValueError(f"method entry without {k!r}: {sorted(m)}")
        for s in m["seeds"]:
            for k in ("seed", "success", "collision", "mean_F"):
                if k not in s:
                    raise ValueError(f"seed entry of {m['name']} without {k!r}")
    for s in summary["static"]:
        for k in ("scenario", "lambda", "success", "collision", "mean_F"):
            if k not in s:
                raise ValueError(f"static entry without {k!r}")
    kinds = [s["scenario"] for s in summary["static"]]
    if len(set(kinds)) != len(kinds):
        raise ValueError(f"static must have one entry per scenario kind, got {kinds}")


# -- the tables of docs/rl.md -------------------------------------------------------------------------

BEGIN = "<!-- rl-summary:begin (generated by scripts/rl_experiment.py --write-docs from docs/results/rl-summary.json; do not edit) -->"
END = "<!-- rl-summary:end -->"


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:.1f}%"


def _num(x: float | None, fmt: str = "{:.3f}") -> str:
    return "—" if x is None else fmt.format(x)


def _ci(d: Mapping[str, Any] | None, fmt: str = "{:+.3f}") -> str:
    if not d or d.get("mean", d.get("value")) is None:
        return "—"
    v = d.get("mean", d.get("value"))
    return f"{fmt.format(v)} [{fmt.format(d['lo'])}, {fmt.format(d['hi'])}]"


def _steps(m: Mapping[str, Any]) -> str:
    t = m.get("timesteps")
    if t is None:
        return "—"
    return f"{t / 1e6:g}M" if t >= 1e6 else (f"{t / 1e3:g}k" if t >= 1000 else str(t))


def merge_summaries(main: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    """``main`` with the methods of ``extra`` (another budget of the same designs) appended, and the
    design ``extra`` would choose on its validation seeds (``chosen_design_<steps>``)."""
    out = dict(main)
    out["methods"] = [*main["methods"], *extra["methods"]]
    steps = extra.get("settings", {}).get("timesteps")
    chosen = dict(main.get("chosen_design", {}))
    for k, v in extra.get("chosen_design", {}).items():
        if "@" not in k:
            chosen[f"{k}@{steps}"] = v
    out["chosen_design"] = chosen
    out["settings"] = {**main.get("settings", {}), "extra_budgets": [steps]}
    return out


def summary_tables(summary: Mapping[str, Any]) -> str:
    """The Markdown of the generated block of ``docs/rl.md`` (tables only, from the summary)."""
    check_summary(summary)
    st = summary.get("settings", {})
    lines = []
    if st:
        lines += [
            f"Training seeds {st['train_seeds']}, {st['timesteps']:,} env steps each (`{st['vec_env']}` vector env); "
            f"validation seeds {st['valid_seeds'][0]}..{st['valid_seeds'][1]}, held-out seeds "
            f"{st['test_seeds'][0]}..{st['test_seeds'][1]}; static λ tuned on scenarios "
            f"{st['static_seeds'][0]}..{st['static_seeds'][1]}. Failures count {st['failure_score']:g} in the IQM of F.",
            "",
        ]
    lines += [
        "**Static λ** (tuned on the training scenarios; evaluated on the held-out seeds):",
        "",
        "| scenario | source | λ | success | collision | mean F (reached) | IQM of F |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for s in [*summary["static"], *summary.get("static_harness", [])]:
        lines.append(
            f"| {s['scenario']} | {'env grid' if s.get('source', 'env_grid') == 'env_grid' else 'harness'} | "
            f"{s['lambda']:.2f} | {_pct(s['success'])} | {_pct(s['collision'])} | {_num(s['mean_F'])} | "
            f"{_num(s.get('iqm_F'))} |"
        )
    lines += [
        "",
        "**Per training seed** (held-out seeds; the paired difference is F(learned) − F(static λ of the env "
        "grid) on the seeds both reached, 95 % bootstrap interval over those seeds):",
        "",
        "| design | scenario | steps | seed | success | collision | timeout | mean F (reached) | mean λ | Δ F vs env-grid λ | validation Δ F | s per 1M steps |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for m in summary["methods"]:
        for s in m["seeds"]:
            v = s.get("valid", {}).get("vs_env_grid")
            lines.append(
                f"| {m['name']} | {m['scenario']} | {_steps(m)} | {s['seed']} | {_pct(s['success'])} | {_pct(s['collision'])} | "
                f"{_pct(s.get('timeout'))} | {_num(s['mean_F'])} | {_num(s.get('mean_lambda'), '{:.2f}')} | "
                f"{_ci(s.get('vs_env_grid'))} | {_num(v['mean'] if v else None, '{:+.3f}')} | "
                f"{_num(s.get('s_per_million_steps'), '{:.0f}')} |"
            )
    lines += [
        "",
        "**Aggregated over training seeds** (held-out seeds; IQM and rates with stratified bootstrap 95 % "
        "intervals resampling training seeds and held-out seeds; Δ F: mean paired difference over every "
        "(training seed, held-out seed) pair both reached, the same two-way bootstrap):",
        "",
        "| design | scenario | steps | seeds | success | collision | IQM of F | mean F (reached, mean of seeds) | Δ F vs env-grid λ | Δ F vs harness λ | validation Δ F vs env-grid λ | vector env, s per 1M steps |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for m in summary["methods"]:
        a = m["aggregate"]
        va = m.get("valid_aggregate", {}).get("vs_env_grid")
        lines.append(
            f"| {m['name']} | {m['scenario']} | {_steps(m)} | {a['runs']} | {_ci(a['success'], '{:.3f}')} | "
            f"{_ci(a['collision'], '{:.3f}')} | {_ci(a['iqm_F'], '{:.3f}')} | {_num(a['mean_F_over_seeds'])} | "
            f"{_ci(a['vs_env_grid'])} | {_ci(a['vs_harness'])} | {_ci(va)} | "
            f"{m.get('vec_env')}, {_num(m.get('s_per_million_steps'), '{:.0f}')} |"
        )
    am = summary.get("amortised")
    if am:
        lines += [
            "",
            f"**Amortised λ** (SAC on LambdaTuning-v0, collision-aware reward; {am['n_configs']} held-out robot "
            "configurations; regret in F = F(λ) − F(λ*) against the per-configuration optimum of the dense grid; "
            "across seeds: stratified bootstrap 95 % intervals over training seeds and configurations):",
            "",
            "| method | seed | success | mean regret in F | IQM of the regret in F | median regret in F | mean regret in λ |",
            "| --- | --- | ---: | ---: | ---: | ---: | ---: |",
        ]
        for name, agg in am["aggregate"].items():
            for s in am["seeds"]:
                e = s[name]
                lines.append(
                    f"| {name} | {s['seed']} | {_pct(e['success'])} | {e['mean_regret_F']:.3f} | {e['iqm_regret_F']:.3f} | "
                    f"{e['median_regret_F']:.3f} | {e['mean_regret_lam']:.3f} |"
                )
            lines.append(
                f"| **{name}** | all | {_ci(agg['success'], '{:.3f}')} | {_ci(agg['mean_regret_F'], '{:.3f}')} | "
                f"{_ci(agg['iqm_regret_F'], '{:.3f}')} | {agg['median_regret_F']:.3f} | "
                f"{_ci(agg['mean_regret_lam'], '{:.3f}')} |"
            )
        pd = am.get("amortised_minus_static_F")
        if pd:
            lines += [
                "",
                f"Paired difference of F, amortised minus the static λ, over the {pd['pairs']} (seed, configuration) "
                f"pairs: {_ci(pd)} (amortised lower on {pd['amortised_lower']}, higher on {pd['amortised_higher']}).",
            ]
    ch = summary.get("chosen_design", {})
    for k, v in ch.items():
        if v:
            where = k.replace("@", " scenarios, ") + " steps" if "@" in k else f"{k} scenarios"
            lines += ["", f"Design chosen on the validation seeds ({where}): **{v}**."]
    return "\n".join(lines)


def write_docs(summary: Mapping[str, Any], path: str | Path) -> Path:
    """Replace the block between :data:`BEGIN` and :data:`END` in ``path`` by :func:`summary_tables`."""
    path = Path(path)
    text = path.read_text()
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"{str(path)!r} has no block {BEGIN!r} ... {END!r} to replace")
    new = text[: i + len(BEGIN)] + "\n" + summary_tables(summary) + "\n" + text[j:]
    return write_text_atomic(path, new)


def copy_episodes(exp: Experiment, out_dir: str | Path, designs: Sequence[str] | None = None) -> list[Path]:
    """Every evaluated run's held-out and validation episodes as small CSV files in ``out_dir``
    (``<design>-<scenario>-<budget>-seed<seed>-<split>.csv``, e.g. ``ppo-residual-random-400k-seed0-test.csv``),
    and the static λ's."""
    from vo_gym.agents.evaluation import csv_text

    out_dir = Path(out_dir)
    written = []
    for scenario in SCENARIOS:
        for design in designs or DESIGNS:
            for split in ("valid", "test"):
                for rec in _load_eval(exp, design, scenario, split):
                    steps = _steps({"timesteps": exp.timesteps})
                    p = out_dir / f"{design}-{scenario}-{steps}-seed{rec['train_seed']}-{split}.csv"
                    written.append(write_text_atomic(p, csv_text(rec["episodes"])))
        path = exp.root / f"static-{scenario}.json"
        if path.is_file():
            st = json.loads(path.read_text())
            for which in ("harness", "env_grid"):
                for split in ("valid", "test"):
                    p = out_dir / f"static-{which}-{scenario}-{split}.csv"
                    rows = [{"lambda": st[which]["lambda"], **e} for e in st[which][split]]
                    written.append(write_text_atomic(p, csv_text(rows)))
    for seed in exp.train_seeds:
        p = amortised_dir(exp, seed) / "eval-amortised.json"
        if p.is_file():
            rows = json.loads(p.read_text())["configs"]
            written.append(write_text_atomic(out_dir / f"amortised-seed{seed}-configs.csv", csv_text(rows)))
    return written


# -- amortised λ (LambdaTuning-v0) ---------------------------------------------------------------------


def amortised_dir(exp: Experiment, seed: int) -> Path:
    """``<root>/amortised/seed<seed>``."""
    return exp.root / "amortised" / f"seed{int(seed)}"


def amortised_config(exp: Experiment, seed: int, timesteps: int | None = None) -> dict[str, Any]:
    """The shipped ``LambdaTuning-v0.yml`` (SAC, the env's collision-aware reward) with ``seed``."""
    from vo_gym.agents.run_config import apply_overrides, load_config

    items = [f"seed={int(seed)}"] + ([f"total_timesteps={int(timesteps)}"] if timesteps else [])
    return apply_overrides(load_config("LambdaTuning-v0"), items)


def train_amortised(
    exp: Experiment, *, timesteps: int | None = None, workers: int = 2, log: Any = print
) -> list[dict[str, Any]]:
    """Train the amortised policy with each training seed (resumable; complete runs skipped)."""
    jobs = []
    for seed in exp.train_seeds:
        cfg = amortised_config(exp, seed, timesteps)
        if cfg["env_kwargs"].get("collision_blind"):
            raise ValueError(
                "the amortised experiment trains on the collision-aware reward: collision_blind must be false"
            )
        out = amortised_dir(exp, seed)
        if _complete(out, cfg):
            log(f"{out}: complete, skipped")
            continue
        jobs.append((cfg, str(out)))
    done = []
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            done.append(_train_one(*job))
        return done
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
        for fut in as_completed([pool.submit(_train_one, *job) for job in jobs]):
            done.append(fut.result())
            log(f"{done[-1]['out']}: {done[-1]['steps']} steps")
    return done


def _evaluate_amortised_one(run: str, n_configs: int, static_configs: int) -> dict[str, Any]:
    from vo_gym.agents.amortised import AMORTISED_HELD_OUT_SEED, AmortisedTuner, evaluate_amortised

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
    exp: Experiment, *, n_configs: int = 200, static_configs: int = 200, workers: int = 2
) -> None:
    """Each amortised run against the per-configuration optimum on held-out configurations (cached)."""
    runs = [
        str(amortised_dir(exp, s))
        for s in exp.train_seeds
        if (amortised_dir(exp, s) / "policy.safetensors").is_file()
    ]
    if workers == 1 or len(runs) <= 1:
        for r in runs:
            _evaluate_amortised_one(r, n_configs, static_configs)
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(runs)), mp_context=ctx) as pool:
        for fut in as_completed(
            [pool.submit(_evaluate_amortised_one, r, n_configs, static_configs) for r in runs]
        ):
            fut.result()


def amortised_entry(exp: Experiment) -> dict[str, Any] | None:
    """Regret of the amortised policy per training seed and across seeds (IQM and mean of the regret
    in F over seeds x configurations with the stratified bootstrap), and of the baselines."""
    from vo_gym.agents.stats import iqm, stratified_bootstrap_ci

    recs = []
    for seed in exp.train_seeds:
        p = amortised_dir(exp, seed) / "eval-amortised.json"
        if p.is_file():
            recs.append((seed, json.loads(p.read_text())))
    if not recs:
        return None
    methods = [
        k[len("regret_fitness[") : -1] for k in recs[0][1]["configs"][0] if k.startswith("regret_fitness[")
    ]
    n = min(len(r["configs"]) for _, r in recs)
    out: dict[str, Any] = {"n_configs": n, "seeds": [], "aggregate": {}}
    for seed, r in recs:
        rows = r["configs"][:n]
        entry: dict[str, Any] = {"seed": seed, "static_lambda": r["info"]["static_lambda"]}
        for m in methods:
            rf = np.array([c[f"regret_fitness[{m}]"] for c in rows])
            rl = np.array([c[f"regret_lam[{m}]"] for c in rows])
            entry[m] = {
                "mean_regret_F": float(rf.mean()),
                "median_regret_F": float(np.median(rf)),
                "iqm_regret_F": iqm(rf),
                "mean_regret_lam": float(rl.mean()),
                "success": float(np.mean([c[f"success[{m}]"] for c in rows])),
            }
        entry.update(_wall(amortised_dir(exp, seed)))
        out["seeds"].append(entry)
    for m in methods:
        rf = np.stack([[c[f"regret_fitness[{m}]"] for c in r["configs"][:n]] for _, r in recs])
        rl = np.stack([[c[f"regret_lam[{m}]"] for c in r["configs"][:n]] for _, r in recs])
        succ = np.stack([[float(c[f"success[{m}]"]) for c in r["configs"][:n]] for _, r in recs])
        agg = {}
        for key, mat, stat in (
            ("iqm_regret_F", rf, iqm),
            ("mean_regret_F", rf, lambda x: float(np.mean(x))),
            ("mean_regret_lam", rl, lambda x: float(np.mean(x))),
            ("success", succ, lambda x: float(np.mean(x))),
        ):
            v, lo, hi = stratified_bootstrap_ci(mat, stat, n_boot=exp.n_boot, seed=0)
            agg[key] = {"value": v, "lo": lo, "hi": hi}
        agg["median_regret_F"] = float(np.median(rf))
        out["aggregate"][m] = agg
    static = "static λ (training configs)"
    if "amortised" in methods and static in methods:
        from vo_gym.agents.stats import paired_difference_ci

        d = np.stack(
            [[c["fitness[amortised]"] - c[f"fitness[{static}]"] for c in r["configs"][:n]] for _, r in recs]
        )
        v, lo, hi = paired_difference_ci(d, n_boot=exp.n_boot, seed=0)
        out["amortised_minus_static_F"] = {
            "mean": v,
            "lo": lo,
            "hi": hi,
            "amortised_lower": int(np.sum(d < 0)),
            "amortised_higher": int(np.sum(d > 0)),
            "pairs": int(d.size),
        }
    return out
