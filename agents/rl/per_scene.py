"""λ per scene: a policy trained on ``vo_gym/SceneLambda-v0`` picks λ for a scene from its first laser scan.

:class:`SceneTuner` is the sibling of :class:`~vo_gym.agents.rl.amortised.AmortisedTuner` for scenes: it
wraps a trained SB3 policy and its run configuration, turns scenes (names such as ``barn:17``, scenario
files, :class:`~vo_gym.core.scenarios.Scenario` objects, or scene seeds) into the env's own first
observations (:class:`vo_gym.sim.envs.scene_lambda.SceneBatch`) and answers with λ for all of them in one
forward pass of the policy.

The evaluation's pieces, used by :mod:`vo_gym.agents.rl.experiment.scene`:

- :func:`grid_outcomes`: every λ of a grid on every scene of a batch (one call of the env's path makers),
  from which :func:`best_static` (the one λ with the lowest mean failure score over training scenes, as
  the tuning harness' grid chooses it) and :func:`oracle` (each scene's best λ) are read;
- :func:`outcome_record` / :func:`scene_metrics`: a method's per-scene outcomes and their rates;
- :func:`compare`: success, collisions, mean F on the scenes both reach, regret against the oracle and the
  paired differences against the static λ, with bootstrap intervals over training seeds and scenes
  (:func:`vo_gym.agents.stats.stratified_bootstrap_ci`, :func:`~vo_gym.agents.stats.paired_difference_ci`).

Scores are the env's reward with its sign turned: the collision-aware failure score of the whole path
(:func:`vo_gym.core.algorithm2.failure_score`): F for a path that reaches the goal without a collision,
between the failure penalty and twice it for any other.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.rl.amortised import _to_lambda, checked_model
from vo_gym.agents.rl.policy_files import load_run
from vo_gym.agents.rl.training import make_env
from vo_gym.agents.stats import paired_difference_ci, stratified_bootstrap_ci
from vo_gym.core.algorithm2 import lambda_grid
from vo_gym.sim.envs.scene_lambda import SceneBatch, SceneLambdaConfig, SceneOutcome

__all__ = [
    "SceneTuner",
    "ENV_ID",
    "MAX_SCENES",
    "grid_outcomes",
    "best_static",
    "oracle",
    "outcome_record",
    "scene_metrics",
    "compare",
]

ENV_ID = "vo_gym/SceneLambda-v0"

#: The most scenes one prediction takes (each is a reset of the pymunk world to read its first scan).
MAX_SCENES = 100_000


def scene_config(env_kwargs: Mapping[str, Any]) -> SceneLambdaConfig:
    """The :class:`SceneLambdaConfig` of a run's ``env_kwargs`` (checked there)."""
    return SceneLambdaConfig(**dict(env_kwargs))


class SceneTuner:
    """λ for scenes from a policy trained on ``vo_gym/SceneLambda-v0``: one forward pass per batch.

    Args:
        model: the SB3 model (its ``policy.predict`` takes a batch of observations).
        config: the run configuration it was trained with: its ``env_kwargs`` make the scenes'
            observations (the robot, the lidar) and its ``wrappers`` map the actions to λ, as in training.
    """

    name = "scene"

    def __init__(self, model: Any, config: Mapping[str, Any]):
        self.model, self.config = checked_model(model, config, ENV_ID)
        self.env_config = scene_config(self.config.get("env_kwargs", {}))
        self._env = make_env(ENV_ID, self.config.get("env_kwargs", {}), self.config.get("wrappers", []))
        want = self._env.observation_space.shape
        got = getattr(model, "observation_space", None)
        if got is not None and got.shape != want:
            raise ValueError(f"the model observes shape {got.shape}, the run's env gives {want}")

    @classmethod
    def from_run(cls, run: str | Path, which: str = "final", *, trust_pickle: bool = False) -> SceneTuner:
        """The tuner of a run directory (or a policy file inside one), loaded from its
        ``policy.safetensors`` and ``config.yml`` without unpickling anything
        (:func:`vo_gym.agents.rl.policy_files.load_run`)."""
        model, cfg = load_run(run, which, trust_pickle=trust_pickle)
        return cls(model, cfg)

    @property
    def robot(self):
        return self.env_config.robot

    def scenes(self, scenarios: Sequence[Any]) -> SceneBatch:
        """A :class:`SceneBatch` of given scenarios (names, files, ``Scenario`` objects) for this run's
        robot and sensor."""
        items = _items(scenarios, "scenarios")
        return SceneBatch.from_scenarios(self.env_config, items)

    def seed_scenes(self, seeds: Sequence[int], options: Mapping[str, Any] | None = None) -> SceneBatch:
        """The scenes of scene seeds (``VirtualObstacle-v0``'s ``reset(seed=k)`` with the run's scenes)."""
        return SceneBatch.from_seeds(self.env_config, _items(seeds, "seeds"), options)

    def predict_batch(self, batch: SceneBatch) -> np.ndarray:
        """λ for every scene of ``batch`` (made with this run's configuration), shape ``(B,)``: one
        deterministic forward pass of the policy on the scenes' first observations."""
        if not isinstance(batch, SceneBatch):
            raise ValueError(f"batch must be a SceneBatch, got {batch!r}")
        if batch.config.observation_space() != self.env_config.observation_space() or (
            batch.config.robot != self.env_config.robot
        ):
            raise ValueError("the scene batch was made for another robot or sensor than the run's")
        return self.predict_observations(batch.obs)

    def predict_observations(self, obs: Any) -> np.ndarray:
        """λ for observations ``(B, lidar_beams + 5)`` as the env gives them, one forward pass."""
        space = self._env.observation_space
        try:
            arr = np.asarray(obs, dtype=np.float32)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"obs must be an array of shape (B, {space.shape[0]}), got {obs!r}") from exc
        if arr.ndim != 2 or arr.shape[1:] != space.shape or arr.shape[0] < 1:
            raise ValueError(f"obs must be an array of shape (B, {space.shape[0]}), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("obs must be finite")
        actions, _ = self.model.policy.predict(arr, deterministic=True)
        lam = _to_lambda(self._env, actions)
        if not np.all(np.isfinite(lam)):  # pragma: no cover - a broken model
            raise ValueError(f"the policy predicted non-finite λ {lam.tolist()}")
        return lam

    def predict(self, scenarios: Sequence[Any]) -> np.ndarray:
        """λ for every scenario, shape ``(B,)`` (see :meth:`scenes`)."""
        return self.predict_batch(self.scenes(scenarios))

    def close(self) -> None:
        self._env.close()


def _items(values: Any, what: str) -> list[Any]:
    if isinstance(values, (str, Path)) or not isinstance(values, Sequence):
        raise ValueError(f"{what} must be a list, got {values!r}")
    items = list(values)
    if not items:
        raise ValueError(f"{what} must hold at least one scene, got none")
    if len(items) > MAX_SCENES:
        raise ValueError(f"{what}: {len(items):,} scenes, more than MAX_SCENES = {MAX_SCENES:,}")
    return items


# -- the grid, the static λ and the oracle ----------------------------------------------------------------


def grid_outcomes(batch: SceneBatch, resolution: float = 0.01) -> tuple[np.ndarray, SceneOutcome]:
    """``(grid, outcome)``: every λ of the grid of ``resolution`` on [0, 1] on every scene, the outcome of
    shape ``(B, K)`` (the static scenes' rows in one core-planner call, the moving ones in the pymunk
    world)."""
    grid = lambda_grid(resolution)
    B, K = len(batch), grid.size
    step = max(1, batch.config.MAX_ROWS // K)
    parts = []
    for i in range(0, B, step):
        sub = _sub_batch(batch, range(i, min(B, i + step)))
        parts.append(sub.evaluate(np.broadcast_to(grid, (len(sub), K)).copy()))
    if len(parts) == 1:
        return grid, parts[0]
    keys = SceneOutcome._ARRAYS
    return grid, SceneOutcome(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in keys})


def _sub_batch(batch: SceneBatch, ids: range) -> SceneBatch:
    if len(ids) == len(batch):
        return batch
    sub = copy.copy(batch)
    sub.seeds = [batch.seeds[i] for i in ids]
    sub.options = [batch.options[i] for i in ids]
    sub.scenarios = [batch.scenarios[i] for i in ids]
    sub.obs = batch.obs[list(ids)]
    return sub


def best_static(grid: np.ndarray, outcome: SceneOutcome) -> tuple[int, np.ndarray]:
    """``(k, mean_score)``: the grid index of the λ with the lowest mean score over the scenes (the first
    of equals), and the mean score of every λ."""
    mean = outcome.score.mean(axis=0)
    return int(np.argmin(mean)), mean


def oracle(outcome: SceneOutcome) -> np.ndarray:
    """Each scene's best grid index (the first of equals), shape ``(B,)``."""
    return np.argmin(outcome.score, axis=1)


def outcome_record(res: SceneOutcome, index: np.ndarray | None = None) -> dict[str, list]:
    """Per-scene lists ``lam, score, fitness (None: not reached), reached, collided, success`` of a
    ``(B,)`` outcome, or of a ``(B, K)`` one at each scene's column ``index``."""
    if index is not None:
        rows = np.arange(res.score.shape[0])
        pick = {k: getattr(res, k)[rows, index] for k in ("lam", "score", "fitness", "reached", "collided")}
        pick["success"] = res.success[rows, index]
    else:
        pick = {k: getattr(res, k) for k in ("lam", "score", "fitness", "reached", "collided", "success")}
    fit = [float(f) if np.isfinite(f) else None for f in pick["fitness"]]
    return {
        "lam": [round(float(x), 6) for x in pick["lam"]],
        "score": [float(x) for x in pick["score"]],
        "fitness": fit,
        "reached": [bool(x) for x in pick["reached"]],
        "collided": [bool(x) for x in pick["collided"]],
        "success": [bool(x) for x in pick["success"]],
    }


def _arr(rec: Mapping[str, Any], key: str) -> np.ndarray:
    if key == "fitness":
        return np.array([np.nan if f is None else f for f in rec[key]], dtype=np.float64)
    return np.asarray(rec[key], dtype=np.float64)


def scene_metrics(rec: Mapping[str, Any]) -> dict[str, Any]:
    """Rates of one method's per-scene record: success (reached without a collision), collision, mean F
    of its successes, mean score, mean λ."""
    ok = _arr(rec, "success").astype(bool)
    fit = _arr(rec, "fitness")
    return {
        "scenes": int(ok.size),
        "success": float(ok.mean()),
        "collision": float(_arr(rec, "collided").mean()),
        "mean_F_success": float(fit[ok].mean()) if ok.any() else None,
        "mean_score": float(_arr(rec, "score").mean()),
        "mean_lambda": float(_arr(rec, "lam").mean()),
    }


def _ci(value: tuple[float, float, float]) -> dict[str, float]:
    return {"mean": value[0], "lo": value[1], "hi": value[2]}


def compare(
    runs: Sequence[Mapping[str, Any]],
    static: Mapping[str, Any],
    best: Mapping[str, Any],
    *,
    n_boot: int = 2000,
) -> dict[str, Any]:
    """A method's runs (per-scene records, one per training seed, on the same scenes) against the static
    λ's and the oracle's records: the means over runs and scenes of success, collision and score with
    stratified bootstrap intervals (runs within scenes, and the scenes), the mean F on the scenes where
    both the run and the static λ succeed, the regret ``score - oracle score``, and the paired differences
    against the static λ (``F`` where both succeed, NaN elsewhere; the score on every scene; collisions)."""
    if not runs:
        raise ValueError("runs must hold at least one run's record, got none")
    n = len(static["score"])
    if any(len(r["score"]) != n for r in runs) or len(best["score"]) != n:
        raise ValueError("the runs, the static lambda and the oracle must be records of the same scenes")
    succ = np.stack([_arr(r, "success") for r in runs])
    coll = np.stack([_arr(r, "collided") for r in runs])
    score = np.stack([_arr(r, "score") for r in runs])
    fit = np.stack([np.where(_arr(r, "success") > 0, _arr(r, "fitness"), np.nan) for r in runs])
    s_ok = _arr(static, "success") > 0
    s_fit = np.where(s_ok, _arr(static, "fitness"), np.nan)
    both = np.isfinite(fit) & s_ok[None, :]

    def mean_ci(m: np.ndarray) -> dict[str, float]:
        return _ci(stratified_bootstrap_ci(m, lambda x: float(np.mean(x)), n_boot=n_boot, seed=0))

    d_f = np.where(both, fit - s_fit[None, :], np.nan)
    out: dict[str, Any] = {
        "runs": len(runs),
        "scenes": n,
        "success": mean_ci(succ),
        "collision": mean_ci(coll),
        "mean_score": mean_ci(score),
        "regret": mean_ci(score - _arr(best, "score")[None, :]),
        "both_succeed": int(both.sum()),
        "mean_F_both": float(np.mean(fit[both])) if both.any() else None,
        "static_mean_F_both": float(np.mean(np.broadcast_to(s_fit, fit.shape)[both])) if both.any() else None,
        "vs_static_F": _ci(paired_difference_ci(d_f, n_boot=n_boot, seed=0)) if both.any() else None,
        "vs_static_score": mean_ci(score - _arr(static, "score")[None, :]),
        "vs_static_collision": mean_ci(coll - _arr(static, "collided")[None, :]),
        "vs_static_success": mean_ci(succ - _arr(static, "success")[None, :]),
        "lower_F_than_static": int(np.sum(d_f[both] < 0)),
        "higher_F_than_static": int(np.sum(d_f[both] > 0)),
    }
    return out
