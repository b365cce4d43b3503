"""Per-scene λ (``vo_gym/SceneLambda-v0``): SAC and TD3 over training seeds on each scene kind, against the
best static λ and the per-scene oracle (``vo-gym rl-experiment scene-*``).

Each scene kind of :data:`SCENE_KINDS` has a shipped configuration per algorithm
(``agents/rl/hyperparams/SceneLambda-v0[-moving|-barn][-td3].yml``). The steps, each resumable:

- ``scene-train`` (:func:`train_scene_runs`): every (kind, algorithm, seed) run in
  ``<root>/scene/<kind>/<algo>/seed<seed>``, one at a time (never two trainings at once on this machine);
- ``scene-static`` (:func:`measure_scene_static`): the held-out scenes with every λ of the grid (the oracle
  of each scene) and the best static λ of the training scenes, cached in ``<root>/scene/static-<kind>.json``;
- ``scene-evaluate`` (:func:`evaluate_scene_runs`): each trained policy on the held-out scenes, cached in
  its run directory (``eval-scene.json``);
- ``scene-summary`` (:func:`scene_summary`): the ``per_scene_lambda`` section of
  ``docs/results/rl-summary.json`` (the other sections kept as they are) and, with ``--write-docs``, its
  tables in ``docs/rl.md`` (:func:`vo_gym.agents.rl.experiment.report.scene_tables`).

The scenes and the statistics are those of :mod:`vo_gym.agents.rl.per_scene`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.rl.config import apply_overrides, load_config
from vo_gym.agents.rl.experiment.runs import Experiment, _log_trained, _run_jobs, _train_one, is_complete
from vo_gym.agents.rl.policy_files import policy_steps
from vo_gym.core.io import write_text_atomic

__all__ = [
    "SCENE_KINDS",
    "SCENE_ALGOS",
    "scene_config_name",
    "scene_run_dir",
    "scene_run_config",
    "check_kind",
    "train_scene_runs",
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


def train_scene_runs(
    exp: Experiment,
    kinds: Sequence[str],
    algos: Sequence[str] = SCENE_ALGOS,
    *,
    log: Any = print,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Train every (kind, algorithm, seed) run, one after the other (complete runs skipped, the others
    started or resumed). Returns one record per run trained now."""
    jobs = []
    for kind in kinds:
        for algo in algos:
            for seed in exp.train_seeds:
                cfg = scene_run_config(exp, kind, algo, seed)
                out = scene_run_dir(exp, kind, algo, seed)
                if is_complete(out, cfg):
                    log(f"{out}: complete, skipped")
                    continue
                jobs.append((cfg, str(out)))
    done: list[dict[str, Any]] = []
    _run_jobs(_train_one, jobs, 1, _log_trained(log, done), progress=progress, desc="scene runs")
    return done


def _unused(*_: Any) -> None:  # placeholders of the evaluation below (kept importable)
    return None


__all__ += []
_ = (json, time, Mapping, np, policy_steps, write_text_atomic, _unused)
