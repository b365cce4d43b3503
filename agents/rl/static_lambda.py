"""The static λ baselines of the RL evaluations: the best one λ on training scenarios.

- :func:`best_static_lambda`: the tuning harness' robust λ (an :class:`~vo_gym.agents.tuning.Objective`
  over the training scenarios, tuned by Algorithm 2 or another tuner);
- :func:`env_grid_lambda`: the λ of a grid that maximises the mean ``FitnessReward`` return in the
  env itself (lidar, pymunk, moving obstacles moving), the adaptive policy's own training objective.

Both take the scenarios that ``VirtualObstacle-v0`` draws for training seeds
(:func:`training_scenarios`), below :data:`~vo_gym.agents.rl.seeds.HELD_OUT_SEED0`.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from vo_gym.agents.rl.episodes import check_seeds, make_eval_env
from vo_gym.agents.rl.policies import ENV_ID, StaticLambdaPolicy
from vo_gym.agents.rl.seeds import HELD_OUT_SEED0
from vo_gym.agents.tuning.base import get_tuner
from vo_gym.agents.tuning.objective import Objective
from vo_gym.sim.wrappers import CollisionPenalty, FitnessReward

__all__ = ["training_scenarios", "best_static_lambda", "env_grid_lambda"]


def training_scenarios(env_kwargs: Mapping[str, Any], seeds: Sequence[int]) -> list[Any]:
    """The scenarios that ``VirtualObstacle-v0`` with ``env_kwargs`` draws at ``reset(seed=s)`` for each
    seed, and its robot: ``(scenarios, robot)``."""
    kwargs = {
        k: v for k, v in dict(env_kwargs).items() if k not in ("lam", "render_mode", "virtual_obstacle")
    }
    env = gym.make(ENV_ID, **kwargs)
    try:
        out = []
        for s in check_seeds(seeds, "training seeds"):
            env.reset(seed=s)
            out.append(env.unwrapped.scenario)
        robot = env.unwrapped.robot
    finally:
        env.close()
    return out, robot


def best_static_lambda(
    env_kwargs: Mapping[str, Any],
    seeds: Sequence[int],
    *,
    method: str = "grid",
    budget: int | None = None,
    aggregate: str = "mean",
    tuner_seed: int = 0,
    collisions: str = "fail",
    progress: bool = False,
) -> tuple[float, Any]:
    """The robust static λ of the tuning harness for the env's robot over the scenarios of ``seeds``.

    An :class:`vo_gym.agents.tuning.objective.Objective` over those scenarios (the core planner, exact
    geometry; moving obstacles are taken where they start) tuned by ``method`` (``grid``: the paper's
    Algorithm 2, 101 points of [0, 1]; or ``ga``, ``tpe``, ``gp``, ``cma``); failures count as the harness'
    penalty, so the λ that reaches the goal most often, then with the lowest mean F, wins. With
    ``collisions="fail"`` (the default) a path that runs through an obstacle is a failure, as a contact is in
    the env; ``"allow"`` is the paper's collision-blind objective. Returns ``(λ, TuneResult)``. Keep the seeds
    below :data:`~vo_gym.agents.rl.seeds.HELD_OUT_SEED0` (they are training scenarios). ``progress``:
    the tuner's bar on stderr.
    """
    seeds = check_seeds(seeds, "static-lambda seeds")
    bad = [s for s in seeds if s >= HELD_OUT_SEED0]
    if bad:
        raise ValueError(
            f"static-lambda seeds must be below the held-out seeds ({HELD_OUT_SEED0}), got {bad[:5]}"
        )
    scenarios, robot = training_scenarios(env_kwargs, seeds)
    objective = Objective(tuple(scenarios), robot, aggregate=aggregate, collisions=collisions)
    opts: dict[str, Any] = (
        {"progress": progress} if method == "grid" else {"seed": tuner_seed, "progress": progress}
    )
    tuner = get_tuner(method, **opts)
    result = tuner.tune(objective, budget)
    return result.lam, result


def env_grid_lambda(
    env_kwargs: Mapping[str, Any],
    seeds: Sequence[int],
    grid: Sequence[float] | None = None,
    *,
    unreached_penalty: float = 100.0,
    collision_penalty: float = 0.0,
    progress: bool = False,
) -> tuple[float, list[dict[str, Any]]]:
    """The static λ that maximises the mean ``FitnessReward`` return in the env itself (lidar, pymunk,
    episodes ending on contact; moving obstacles moving) over the scenarios of ``seeds``: the grid
    search of Algorithm 2 with the adaptive policy's own training objective, so that both are
    judged by the same rule. A return is ``-F`` when the goal is reached and
    ``-(partial F + unreached_penalty)`` otherwise, ``collision_penalty`` more on a contact
    (:class:`vo_gym.sim.wrappers.CollisionPenalty`). Returns ``(λ, rows)``, a row per grid point
    (``lam, mean_return, success, collision``); ties go to the smallest λ. ``progress``: a bar of the
    episodes on stderr.
    """
    seeds = check_seeds(seeds, "static-lambda seeds")
    bad = [s for s in seeds if s >= HELD_OUT_SEED0]
    if bad:
        raise ValueError(
            f"static-lambda seeds must be below the held-out seeds ({HELD_OUT_SEED0}), got {bad[:5]}"
        )
    values = np.round(np.linspace(0.0, 1.0, 21), 3) if grid is None else np.asarray(grid, dtype=np.float64)
    if values.size == 0 or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ValueError(f"grid must be finite λ values >= 0, got {grid!r}")
    from tqdm.auto import tqdm

    with tqdm(
        total=values.size * len(seeds),
        desc="static λ (env grid)",
        unit="episode",
        file=sys.stderr,
        leave=False,
        disable=not progress,
    ) as bar:
        rows = []
        for lam in values:
            c = StaticLambdaPolicy(name=f"lam={lam:g}", lam=float(lam))
            env = CollisionPenalty(
                FitnessReward(make_eval_env(c, env_kwargs), unreached_penalty=unreached_penalty),
                collision_penalty,
            )
            rets, reached, collided = [], [], []
            try:
                for s in seeds:
                    env.reset(seed=s)
                    ret, col = 0.0, False
                    while True:
                        _, r, term, trunc, info = env.step(None)
                        ret += r
                        col |= bool(info["collided"])
                        if term or trunc:
                            break
                    rets.append(ret)
                    reached.append(bool(info["reached"]))
                    collided.append(col)
                    bar.update(1)
            finally:
                env.close()
            rows.append(
                {
                    "lam": float(lam),
                    "mean_return": float(np.mean(rets)),
                    "success": float(np.mean(reached)),
                    "collision": float(np.mean(collided)),
                }
            )
    best = max(range(len(rows)), key=lambda i: (rows[i]["mean_return"], -i))
    return rows[best]["lam"], rows
