"""Per-scene λ (``vo_gym/SceneLambda-v0``): SAC and TD3 over training seeds on each scene kind, against the
best static λ and the per-scene oracle (``vo-gym rl-experiment scene-*``).

Each scene kind of :data:`SCENE_KINDS` has a shipped configuration per algorithm
(``agents/rl/hyperparams/SceneLambda-v0[-moving|-barn][-td3].yml``). The steps, each resumable:

- ``scene-train`` (:func:`train_scene_runs`): every (kind, algorithm, seed) run of a :class:`SceneRuns` in
  ``<root>/scene/<kind>/<algo>/seed<seed>``, one at a time (never two trainings at once on this machine);
- ``scene-static`` (:func:`measure_scene_static`): the held-out scenes with every λ of the grid (the oracle
  of each scene) and the best static λ of the training scenes, cached in ``<root>/scene/static-<kind>.json``;
- ``scene-evaluate`` (:func:`evaluate_scene_runs`): each trained policy on the held-out scenes, cached in
  its run directory (``eval-scene.json``);
- ``scene-summary`` (:func:`scene_summary`): the ``per_scene_lambda`` section of
  ``docs/results/rl-summary.json`` (the other sections kept as they are) and, with ``--write-docs``, its
  tables in ``docs/rl.md`` (:func:`vo_gym.agents.rl.experiment.report.scene_tables`).

The tuner and the statistics are those of :mod:`vo_gym.agents.rl.per_scene`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vo_gym.agents.rl.config import apply_overrides, load_config
from vo_gym.agents.rl.experiment.runs import Experiment, _pending, _train_jobs, is_complete
from vo_gym.agents.rl.experiment.summary import _wall
from vo_gym.agents.rl.per_scene import (
    SceneTuner,
    best_static,
    compare,
    grid_outcomes,
    oracle,
    outcome_record,
    scene_metrics,
)
from vo_gym.agents.rl.policy_files import policy_steps
from vo_gym.core.barn import BARN_TEST_WORLDS, BARN_TRAIN_WORLDS
from vo_gym.core.io import write_text_atomic
from vo_gym.sim.envs.scene_lambda import SceneBatch, SceneLambdaConfig

__all__ = [
    "SCENE_KINDS",
    "SCENE_ALGOS",
    "scene_config_name",
    "scene_run_dir",
    "scene_run_config",
    "check_kind",
    "SceneRuns",
    "train_scene_runs",
    "GRID_RESOLUTION",
    "kind_env_kwargs",
    "training_scenes",
    "held_out_scenes",
    "measure_scene_static",
    "evaluate_scene_runs",
    "scene_summary",
    "write_scene_summary",
]

#: The scene kinds: random scenes, moving scenes, BARN's worlds (trained on barn-train, held out: barn-test).
SCENE_KINDS = ("random", "moving", "barn")
#: The algorithms, each a shipped configuration per kind.
SCENE_ALGOS = ("sac", "td3")


def check_kind(kind: str) -> str:
    """``kind`` if it is one of :data:`SCENE_KINDS` (``ValueError`` otherwise)."""
    if kind not in SCENE_KINDS:
        raise ValueError(f"scene kind {kind!r} is not one of {list(SCENE_KINDS)}")
    return kind


def _check_algo(algo: str) -> str:
    if algo not in SCENE_ALGOS:
        raise ValueError(f"algorithm {algo!r} is not one of {list(SCENE_ALGOS)} for the per-scene runs")
    return algo


def scene_config_name(kind: str, algo: str) -> str:
    """The shipped configuration of ``algo`` on ``kind``: ``SceneLambda-v0`` (SAC, random scenes),
    ``SceneLambda-v0-td3``, ``SceneLambda-v0-moving``, ``SceneLambda-v0-barn-td3``, ..."""
    check_kind(kind)
    _check_algo(algo)
    return "SceneLambda-v0" + ("" if kind == "random" else f"-{kind}") + ("" if algo == "sac" else f"-{algo}")


def scene_run_dir(exp: Experiment, kind: str, algo: str, seed: int) -> Path:
    """``<root>/scene/<kind>/<algo>/seed<seed>``."""
    scene_config_name(kind, algo)
    return exp.root / "scene" / kind / algo / f"seed{int(seed)}"


def scene_run_config(exp: Experiment, kind: str, algo: str, seed: int) -> dict[str, Any]:
    """The shipped configuration of the run, with ``seed`` and the experiment's overrides (``--set``; the
    budget is the file's unless overridden)."""
    cfg = load_config(scene_config_name(kind, algo))
    return apply_overrides(cfg, [f"seed={int(seed)}", *exp.overrides])


def _names(value: str | Sequence[str] | None) -> tuple[str, ...]:
    return () if value is None else (value,) if isinstance(value, str) else tuple(value)


@dataclass(frozen=True)
class SceneRuns:
    """The per-scene runs one step works on: every (kind, algorithm, seed) of ``kinds`` x ``algos`` x
    ``exp.train_seeds``, in that order (iterate it for the triples).

    ``kinds`` and ``algos`` (a name or a sequence of names, kept as tuples) are checked when it is made,
    before any work (one-line ``ValueError``); ``None`` or empty: all of :data:`SCENE_KINDS` or
    :data:`SCENE_ALGOS`.
    """

    exp: Experiment
    kinds: tuple[str, ...] = SCENE_KINDS
    algos: tuple[str, ...] = SCENE_ALGOS

    def __post_init__(self) -> None:
        kinds = tuple(check_kind(k) for k in _names(self.kinds)) or SCENE_KINDS
        algos = tuple(_check_algo(a) for a in _names(self.algos)) or SCENE_ALGOS
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "algos", algos)

    def __iter__(self) -> Iterator[tuple[str, str, int]]:
        return itertools.product(self.kinds, self.algos, self.exp.train_seeds)

    def __len__(self) -> int:
        return len(self.kinds) * len(self.algos) * len(self.exp.train_seeds)

    def of(self, exp: Experiment) -> SceneRuns:
        """The same kinds and algorithms in another experiment (``--extra-root``)."""
        return dataclasses.replace(self, exp=exp)


def train_scene_runs(runs: SceneRuns, *, log: Any = print, progress: bool = False) -> list[dict[str, Any]]:
    """Train every run of ``runs``, one after the other (complete runs skipped, the others started or
    resumed). Returns one record per run trained now."""
    exp = runs.exp
    jobs = (
        (scene_run_config(exp, kind, algo, seed), scene_run_dir(exp, kind, algo, seed))
        for kind, algo, seed in runs
    )
    return _train_jobs(_pending(jobs, log), 1, log, progress=progress, desc="scene runs")


# -- the scenes of each kind ------------------------------------------------------------------------------

#: The grid of the static λ and of the per-scene oracle: 101 points of [0, 1] (the harness' grid).
GRID_RESOLUTION = 0.01


def kind_env_kwargs(kind: str) -> dict[str, Any]:
    """The scenes' and the robot's env keyword arguments of ``kind`` (the SAC configuration's; the TD3 one
    has the same, tested)."""
    return dict(load_config(scene_config_name(kind, "sac"))["env_kwargs"])


def kind_config(kind: str) -> SceneLambdaConfig:
    return SceneLambdaConfig(**kind_env_kwargs(kind))


def training_scenes(exp: Experiment, kind: str) -> tuple[SceneBatch, str]:
    """The scenes the static λ is chosen on, and their description: scene seeds ``0 .. static_seeds - 1``
    of the training distribution (random, moving), or BARN's 250 training worlds (``barn-train``)."""
    cfg = kind_config(kind)
    if kind == "barn":
        names = [f"barn:{i}" for i in BARN_TRAIN_WORLDS]
        return SceneBatch.from_scenarios(cfg, names), f"barn-train ({len(names)} worlds)"
    seeds = list(range(exp.static_seeds))
    return SceneBatch.from_seeds(cfg, seeds), f"scene seeds 0..{exp.static_seeds - 1}"


def held_out_scenes(exp: Experiment, kind: str) -> tuple[SceneBatch, str]:
    """The held-out scenes: the experiment's held-out seeds (``HELD_OUT_SEED0 ..``, 200 by default) for
    random and moving scenes; BARN's 50 test worlds (``barn-test``) for BARN, which has no other world."""
    cfg = kind_config(kind)
    if kind == "barn":
        names = [f"barn:{i}" for i in BARN_TEST_WORLDS]
        return SceneBatch.from_scenarios(cfg, names), f"barn-test ({len(names)} worlds)"
    seeds = exp.test_seeds
    return SceneBatch.from_seeds(cfg, seeds), f"scene seeds {seeds[0]}..{seeds[-1]}"


def _static_path(exp: Experiment, kind: str) -> Path:
    return exp.root / "scene" / f"static-{kind}.json"


def measure_scene_static(exp: Experiment, kind: str, *, log: Any = print, progress: bool = False) -> dict:
    """The grid on the training scenes (the best static λ: the lowest mean failure score) and on the
    held-out scenes (each scene's best λ: the oracle; the static λ's outcome), cached in
    ``<root>/scene/static-<kind>.json``."""
    path = _static_path(exp, kind)
    held, held_what = held_out_scenes(exp, kind)
    if path.is_file():
        rec = json.loads(path.read_text())
        if rec.get("held_out") == held_what and rec.get("resolution") == GRID_RESOLUTION:
            return rec
    t0 = time.perf_counter()
    train, train_what = training_scenes(exp, kind)
    grid, res = grid_outcomes(train, GRID_RESOLUTION)
    k, mean = best_static(grid, res)
    t_train = time.perf_counter() - t0
    t0 = time.perf_counter()
    grid, out = grid_outcomes(held, GRID_RESOLUTION)
    t_held = time.perf_counter() - t0
    best = oracle(out)
    rec = {
        "kind": kind,
        "resolution": GRID_RESOLUTION,
        "training": train_what,
        "held_out": held_what,
        "lambda": float(grid[k]),
        "training_mean_score": [float(x) for x in mean],
        "training_success": [float(x) for x in res.success.mean(axis=0)],
        "static": outcome_record(out, np.full(len(held), k)),
        "oracle": outcome_record(out, best),
        "wall_time_s": {"training_grid": round(t_train, 2), "held_out_grid": round(t_held, 2)},
        "rows": {"training_grid": int(res.score.size), "held_out_grid": int(out.score.size)},
    }
    write_text_atomic(path, json.dumps(rec) + "\n")
    log(f"{path}: static lambda {rec['lambda']:.2f} ({train_what}), oracle on {held_what}")
    return rec


def _eval_path(run: Path) -> Path:
    return run / "eval-scene.json"


def evaluate_scene_runs(runs: SceneRuns, *, log: Any = print, progress: bool = False) -> list[dict[str, Any]]:
    """Each complete run's policy on the held-out scenes of its kind (one forward pass for all of them,
    then every path at once), cached in the run directory as ``eval-scene.json`` (keyed by the policy's
    step count and the scenes). ``progress``: a bar of the runs done, on stderr."""
    from tqdm.auto import tqdm  # (the rl extra's: imported where a bar is drawn, as the other bars)

    exp = runs.exp
    done = []
    held: SceneBatch | None = None
    held_kind = None
    bar = dict(total=len(runs), desc="scene evaluations", unit="run", file=sys.stderr, disable=not progress)
    for kind, algo, seed in tqdm(runs, **bar):
        if kind != held_kind:  # the held-out scenes of this kind, made at its first complete run
            held, held_kind = None, kind
        run = scene_run_dir(exp, kind, algo, seed)
        cfg = scene_run_config(exp, kind, algo, seed)
        if not is_complete(run, cfg):
            log(f"{run}: not trained to its budget yet, not evaluated")
            continue
        steps = policy_steps(run / "policy.safetensors")
        path = _eval_path(run)
        if held is None:
            t0 = time.perf_counter()
            held, held_what = held_out_scenes(exp, kind)
            t_observe = time.perf_counter() - t0  # the first scans: one reset of each scene
        if path.is_file():
            rec = json.loads(path.read_text())
            if rec.get("num_timesteps") == steps and rec.get("held_out") == held_what:
                continue
        t0 = time.perf_counter()
        tuner = SceneTuner.from_run(run)
        t1 = time.perf_counter()
        lam = tuner.predict_batch(held)
        t2 = time.perf_counter()
        res = held.evaluate(lam)
        t3 = time.perf_counter()
        rec = {
            "kind": kind, "algo": algo, "seed": int(seed), "num_timesteps": steps,
            "held_out": held_what, **outcome_record(res),
            "wall_time_s": {"load": round(t1 - t0, 3), "observe": round(t_observe, 3),
                            "predict": round(t2 - t1, 4), "paths": round(t3 - t2, 3)},
        }  # fmt: skip
        write_text_atomic(path, json.dumps(rec) + "\n")
        done.append(rec)
        log(f"{run}: success {np.mean(rec['success']):.1%} on {held_what}")
    return done


# -- the summary --------------------------------------------------------------------------------------


def _verdict(cmp: Mapping[str, Any], static: Mapping[str, Any]) -> str:
    """``beats``: a lower mean score than the static λ (the interval below 0) at no more collisions
    (the collision rate's paired difference not above 0: its mean <= 0); ``worse``: a higher score
    (interval above 0) or more collisions (the interval above 0); ``no clear difference`` otherwise."""
    d, c = cmp["vs_static_score"], cmp["vs_static_collision"]
    if d["hi"] < 0 and c["mean"] <= 0:
        return "beats"
    if d["lo"] > 0 or c["lo"] > 0:
        return "worse"
    return "no clear difference"


def _run_entry(rec: Mapping[str, Any], run: Path) -> dict[str, Any]:
    return {
        "seed": rec["seed"],
        **scene_metrics(rec),
        "train": _wall(run),
        "eval_wall_time_s": rec["wall_time_s"],
    }


def scene_summary(runs: SceneRuns) -> dict[str, Any]:
    """The ``per_scene_lambda`` section of ``rl-summary.json`` from the cached grids and evaluations of
    ``runs``."""
    exp = runs.exp
    out: dict[str, Any] = {
        "env_id": "vo_gym/SceneLambda-v0",
        "train_seeds": list(exp.train_seeds),
        "resolution": GRID_RESOLUTION,
        "n_boot": exp.n_boot,
        "kinds": [],
    }
    for kind in runs.kinds:
        path = _static_path(exp, kind)
        if not path.is_file():
            raise ValueError(f"no grid of {kind!r} scenes in {str(path)!r}: run the scene-static step first")
        st = json.loads(path.read_text())
        rows = st["rows"]["held_out_grid"]
        n = len(st["static"]["score"])
        entry: dict[str, Any] = {
            "kind": kind,
            "env_kwargs": kind_env_kwargs(kind),
            "training": st["training"],
            "held_out": st["held_out"],
            "scenes": n,
            "static": {"lambda": st["lambda"], **scene_metrics(st["static"])},
            "oracle": scene_metrics(st["oracle"]),
            "oracle_regret_of_static": float(
                np.mean(np.asarray(st["static"]["score"]) - np.asarray(st["oracle"]["score"]))
            ),
            "grid_wall_time_s": st["wall_time_s"],
            "grid_s_per_1000_scene_lambda": round(st["wall_time_s"]["held_out_grid"] / rows * 1000, 3),
            "methods": [],
        }
        for algo in runs.algos:
            recs, entries = [], []
            for seed in exp.train_seeds:
                run = scene_run_dir(exp, kind, algo, seed)
                p = _eval_path(run)
                if not p.is_file():
                    continue
                rec = json.loads(p.read_text())
                if rec.get("held_out") != st["held_out"] or rec.get("num_timesteps") != policy_steps(
                    run / "policy.safetensors"
                ):
                    continue
                recs.append(rec)
                entries.append(_run_entry(rec, run))
            if not recs:
                continue
            cmp = compare(recs, st["static"], st["oracle"], n_boot=exp.n_boot)
            evals = [r["wall_time_s"] for r in recs]
            per_1000 = float(np.mean([(e["observe"] + e["predict"] + e["paths"]) / n * 1000 for e in evals]))
            trains = [r["train"].get("wall_time_s") for r in entries if r["train"]]
            saved = yaml.safe_load(
                (scene_run_dir(exp, kind, algo, recs[0]["seed"]) / "config.yml").read_text()
            )
            entry["methods"].append({
                "algo": algo,
                "config": scene_config_name(kind, algo),
                "timesteps": int(saved["total_timesteps"]),  # as the runs were trained
                "normalize_reward": bool(saved.get("normalize_reward", False)),
                **cmp,
                "verdict": _verdict(cmp, entry["static"]),
                "train_wall_time_s": float(np.mean(trains)) if trains else None,
                "eval_s_per_1000_scenes": round(per_1000, 3),
                "predict_s_per_1000_scenes": round(
                    float(np.mean([e["predict"] / n * 1000 for e in evals])), 4
                ),
                "seeds": entries,
            })  # fmt: skip
        out["kinds"].append(entry)
    return out


def write_scene_summary(section: Mapping[str, Any], out: str | Path, *, overwrite: bool = False) -> Path:
    """Put ``section`` as ``per_scene_lambda`` into the summary ``out`` (its other sections kept as they
    are; a new file holds it alone). An existing section is replaced only with ``overwrite``."""
    out = Path(out)
    data: dict[str, Any] = {}
    if out.is_file():
        try:
            data = json.loads(out.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{str(out)!r} is not JSON ({exc})") from None
        if not isinstance(data, dict):
            raise ValueError(f"{str(out)!r} does not hold a JSON object")
        if "per_scene_lambda" in data and not overwrite:
            raise ValueError(f"{str(out)!r} has a per_scene_lambda section already: pass --overwrite")
    data["per_scene_lambda"] = dict(section)
    return write_text_atomic(out, json.dumps(data, indent=1) + "\n")  # the summary step's layout
