"""Amortised tuning: a policy trained on ``vo_gym/LambdaTuning-v0`` predicts λ for robots it never saw.

:class:`AmortisedTuner` wraps a trained SB3 policy. :meth:`AmortisedTuner.predict` turns a batch of
robot configurations (diameter, step, margin) on a scenario into observations, exactly as the env
makes them, and answers with λ for all of them in one forward pass. Behind the tuner interface of
:mod:`vo_gym.agents.tuning.base` it spends a single evaluation (the predicted λ) on an objective.

:func:`evaluate_amortised` measures it on held-out configurations (drawn by the training env's own
random configuration rule from a seed that training does not use) against the per-configuration
optimum of the tuning harness (:func:`vo_gym.core.algorithm2.algorithm2` on a dense grid, 0.001 by default):

- regret in F: ``F(λ_predicted) - F(λ*)``, where a path that does not reach the goal or runs through an
  obstacle counts as the harness' finite failure score (:func:`vo_gym.core.algorithm2.penalised_fitness`,
  collision-aware by default, as the optimum ``λ*`` is),
- success: the share of configurations whose λ reaches the goal without a collision,
- regret in λ: ``|λ_predicted - λ*|``,

and the same for baselines: a uniformly random λ (its *expected* regret, exactly: the mean over the dense
grid, and ``(λ*² + (1 - λ*)²) / 2`` in λ), a single static λ tuned on *training* configurations (the best one
λ for all robots), and the paper's λ (:data:`vo_gym.core.paper.PAPER_LAMBDA`, 0.48).
"""

from __future__ import annotations

import copy
import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from vo_gym.agents.rl.config import DEFAULTS
from vo_gym.agents.rl.policy_files import load_run
from vo_gym.agents.rl.seeds import AMORTISED_HELD_OUT_SEED
from vo_gym.agents.rl.training import make_env
from vo_gym.agents.stats import mean_ci
from vo_gym.agents.tuning.base import Recorder, Tuner
from vo_gym.agents.tuning.objective import Objective
from vo_gym.core.algorithm2 import DEFAULT_FAILURE_PENALTY, acceptable, lambda_grid, penalised_fitness
from vo_gym.core.config import RobotConfig
from vo_gym.core.paper import PAPER_LAMBDA
from vo_gym.core.planner import rollout

__all__ = [
    "AmortisedTuner",
    "ConfigResult",
    "held_out_configs",
    "grid_fitness",
    "evaluate_amortised",
    "summarise_regret",
    "format_regret_table",
]

ENV_ID = "vo_gym/LambdaTuning-v0"


def _to_lambda(env: gym.Env, actions: np.ndarray) -> np.ndarray:
    """Map agent actions through the env's action wrappers (outermost first) to λ, clipped to [0, 1]."""
    out = []
    for a in np.asarray(actions, dtype=np.float64).reshape(len(actions), -1):
        e: Any = env
        x = a.astype(np.float32)
        while isinstance(e, gym.Wrapper):
            if isinstance(e, gym.ActionWrapper):
                x = e.action(x)
            e = e.env
        out.append(float(np.asarray(x, dtype=np.float64).reshape(-1)[0]))
    return np.clip(np.array(out), 0.0, 1.0)


def checked_model(model: Any, config: Mapping[str, Any], env_id: str) -> tuple[Any, dict[str, Any]]:
    """``(model, a copy of config)``: a trained SB3 model whose run configuration names ``env_id``;
    one-line ``ValueError`` otherwise."""
    if model is None or not hasattr(model, "policy"):
        raise ValueError(f"model must be a trained SB3 model, got {model!r}")
    trained_on = str(config.get("env_id", "")).split(":")[-1]
    if trained_on != env_id:
        raise ValueError(
            f"the model must be trained on {env_id!r}, its configuration says env_id={trained_on!r}"
        )
    return model, copy.deepcopy(dict(config))


class AmortisedTuner(Tuner):
    """λ for a robot configuration from a policy trained on ``LambdaTuning-v0``: one forward pass.

    Args:
        model: the SB3 model (its ``policy.predict`` takes a batch of observations).
        config: the run configuration it was trained with (``env_kwargs`` and ``wrappers`` make the
            observations and map the actions to λ as in training).
    """

    name = "amortised"

    def __init__(
        self, model: Any, config: Mapping[str, Any], *, seed: int | None = None, progress: bool = False
    ):
        super().__init__(seed=seed, progress=progress)
        self.model, self.config = checked_model(model, config, ENV_ID)
        self._env = make_env(ENV_ID, self.config.get("env_kwargs", {}), self.config.get("wrappers", []))

    @classmethod
    def from_run(
        cls, run: str | Path, which: str = "final", *, trust_pickle: bool = False, **kwargs: Any
    ) -> AmortisedTuner:
        """The tuner of a ``vo-gym train`` run directory (or a policy file inside one), loaded from its
        ``policy.safetensors`` and ``config.yml`` without unpickling anything
        (:func:`vo_gym.agents.rl.policy_files.load_run`; ``trust_pickle`` allows a run with SB3 zips only)."""
        model, cfg = load_run(run, which, trust_pickle=trust_pickle)
        return cls(model, cfg, **kwargs)

    @property
    def env(self) -> Any:
        """The ``LambdaTuning-v0`` env (unwrapped) that makes the observations."""
        return self._env.unwrapped

    def default_budget(self, n_params: int) -> int:
        return 1

    def observations(self, robots: Sequence[RobotConfig], scenario: Any = None) -> np.ndarray:
        """The env's observations ``(B, 13)`` of ``robots`` on ``scenario`` (default: the training one;
        it must be a fixed scenario, not ``random``)."""
        env = self.env
        robots = list(robots)
        if not robots:
            raise ValueError("robots must hold at least one RobotConfig, got none")
        opts: dict[str, Any] = {}
        if scenario is not None:
            opts["scenario"] = scenario
        elif any(s == "random" for s in env._scenario_spec):
            raise ValueError("the model was trained on random scenarios: pass the scenario to predict for")
        obs = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # step > radius is warned about where the robot is made
            for r in robots:
                if not isinstance(r, RobotConfig):
                    raise ValueError(f"robots must be RobotConfig objects, got {r!r}")
                o, _ = env.reset(options={"diameter": r.diameter, "step": r.step, "margin": r.margin, **opts})
                obs.append(o)
        return np.stack(obs)

    def predict(self, robots: Sequence[RobotConfig], scenario: Any = None) -> np.ndarray:
        """λ for every robot, shape ``(B,)``, from one deterministic forward pass of the policy."""
        obs = self.observations(robots, scenario)
        actions, _ = self.model.policy.predict(obs, deterministic=True)
        lam = _to_lambda(self._env, actions)
        if not np.all(np.isfinite(lam)):  # pragma: no cover - a broken model
            raise ValueError(f"the policy predicted non-finite λ {lam.tolist()}")
        return lam

    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        if objective.names != ("lam",):
            raise ValueError(
                f"the amortised tuner predicts lam only, the objective tunes {list(objective.names)}"
            )
        per = np.array([self.predict([objective.robot], sc)[0] for sc in objective.scenarios])
        lam = float(per.mean())
        recorder.evaluate(np.array([[lam]]))
        return {"predicted_per_scenario": per.tolist()}

    def close(self) -> None:
        self._env.close()


# -- held-out evaluation ------------------------------------------------------------------------------


def held_out_configs(
    config: Mapping[str, Any], n: int, seed: int = AMORTISED_HELD_OUT_SEED
) -> list[tuple[RobotConfig, Any]]:
    """``n`` (robot, scenario) pairs drawn by the training env's own rule (its ``env_kwargs``:
    ranges, ``step_le_radius``, scenario) from ``env.reset(seed=seed)`` and the resets that follow."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"the number of held-out configurations must be a whole number >= 1, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"the held-out seed must be a whole number >= 0, got {seed!r}")
    train_seeds = {
        int(config.get("seed", DEFAULTS["seed"])),
        int(config.get("eval_seed", DEFAULTS["eval_seed"])),
    }
    if int(seed) in train_seeds:
        raise ValueError(
            f"the held-out seed {seed} is a seed of training ({sorted(train_seeds)}); choose another"
        )
    return _draw_configs(config.get("env_kwargs", {}), int(n), int(seed))


def _draw_configs(env_kwargs: Mapping[str, Any], n: int, seed: int) -> list[tuple[RobotConfig, Any]]:
    env = gym.make(ENV_ID, **dict(env_kwargs))
    out = []
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env.reset(seed=seed)
            for _ in range(n):
                base = env.unwrapped
                out.append((base.robot, base.scenario))
                env.reset()
    finally:
        env.close()
    return out


def grid_fitness(
    robot: RobotConfig, scenario: Any, resolution: float = 0.001, penalty: float | None = None
) -> tuple[np.ndarray, np.ndarray, Any]:
    """The harness' dense grid (Algorithm 2's λ values) and the penalised F of each, plus the rollout."""
    grid = lambda_grid(resolution)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = rollout(scenario, robot, grid, record_paths=True)
    return grid, penalised_fitness(res, DEFAULT_FAILURE_PENALTY if penalty is None else penalty), res


@dataclass
class ConfigResult:
    """One held-out configuration: the optimum and what each method chose.

    ``lam``, ``fitness``, ``success``: per method, the λ, its penalised F and whether its path reached the
    goal without running through an obstacle (for ``random λ``: the expected F and the expected λ
    regret, ``success`` the fraction of the grid).
    """

    index: int
    robot: RobotConfig
    scenario: str
    lam_opt: float
    fitness_opt: float
    lam: dict[str, float]
    fitness: dict[str, float]
    regret_lam: dict[str, float]
    success: dict[str, float]
    success_opt: bool = True

    def row(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "index": self.index,
            "diameter": self.robot.diameter,
            "step": self.robot.step,
            "margin": self.robot.margin,
            "scenario": self.scenario,
            "lam_opt": self.lam_opt,
            "fitness_opt": self.fitness_opt,
            "success_opt": self.success_opt,
        }
        for m in self.fitness:
            out[f"lam[{m}]"] = self.lam.get(m)
            out[f"fitness[{m}]"] = self.fitness[m]
            out[f"regret_fitness[{m}]"] = self.fitness[m] - self.fitness_opt
            out[f"regret_lam[{m}]"] = self.regret_lam[m]
            out[f"success[{m}]"] = self.success[m]
        return out


def _static_lambda(pairs: Sequence[tuple[RobotConfig, Any]], resolution: float) -> float:
    """The one λ of the grid with the lowest mean penalised F over ``pairs`` (training configurations)."""
    total = None
    for robot, sc in pairs:
        grid, f, _ = grid_fitness(robot, sc, resolution)
        total = f if total is None else total + f
    return float(grid[int(np.argmin(total))])


def evaluate_amortised(
    tuner: AmortisedTuner,
    n_configs: int = 200,
    *,
    seed: int = AMORTISED_HELD_OUT_SEED,
    resolution: float = 0.001,
    static_configs: int = 200,
    static_seed: int | None = None,
    paper_lam: float | None = PAPER_LAMBDA,
    progress: bool = False,
) -> tuple[list[ConfigResult], dict[str, Any]]:
    """Regret of the amortised tuner and the baselines on ``n_configs`` held-out configurations.

    The single static λ is tuned on ``static_configs`` configurations drawn from ``static_seed``
    (default: the training seed, i.e. training configurations). Returns the per-configuration
    results and ``info`` (the static λ, the resolution, the seeds). ``progress``: a bar of the
    configurations on stderr.
    """
    from tqdm.auto import tqdm

    cfg = tuner.config
    pairs = held_out_configs(cfg, n_configs, seed)
    s_seed = int(cfg.get("seed", 0)) if static_seed is None else int(static_seed)
    static_lam = (
        _static_lambda(_draw_configs(cfg.get("env_kwargs", {}), int(static_configs), s_seed), resolution)
        if static_configs
        else None
    )
    robots = [r for r, _ in pairs]
    fixed_scenario = not any(s == "random" for s in tuner.env._scenario_spec)
    if fixed_scenario:
        predicted = tuner.predict(robots)  # one forward pass for the whole batch
    else:
        predicted = np.concatenate([tuner.predict([r], sc) for r, sc in pairs])
    results = []
    bar = tqdm(pairs, desc="amortised", unit="config", file=sys.stderr, leave=False, disable=not progress)
    for i, ((robot, sc), lam_pred) in enumerate(zip(bar, predicted)):
        grid, f, res = grid_fitness(robot, sc, resolution)
        j = int(np.argmin(f))
        lam_opt, f_opt = float(grid[j]), float(f[j])
        lam: dict[str, float] = {"amortised": float(lam_pred)}
        if static_lam is not None:
            lam["static λ (training configs)"] = static_lam
        if paper_lam is not None:
            lam[f"paper λ = {paper_lam:g}"] = float(paper_lam)
        fitness, regret_lam, success = {}, {}, {}
        chosen = np.array(list(lam.values()))
        _, f_chosen, res_chosen = _evaluate_lams(robot, sc, chosen)
        for k, (name, v) in enumerate(lam.items()):
            fitness[name] = float(f_chosen[k])
            regret_lam[name] = abs(v - lam_opt)
            success[name] = float(acceptable(res_chosen)[k])
        fitness["uniform random λ"] = float(f.mean())
        regret_lam["uniform random λ"] = (lam_opt**2 + (1 - lam_opt) ** 2) / 2
        success["uniform random λ"] = float(acceptable(res).mean())
        results.append(
            ConfigResult(
                i, robot, sc.name, lam_opt, f_opt, lam, fitness, regret_lam, success, bool(acceptable(res)[j])
            )
        )
    info = {
        "static_lambda": static_lam,
        "static_seed": s_seed,
        "static_configs": static_configs,
        "held_out_seed": int(seed),
        "n_configs": int(n_configs),
        "resolution": resolution,
    }
    return results, info


def _evaluate_lams(robot: RobotConfig, scenario: Any, lams: np.ndarray):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = rollout(scenario, robot, np.asarray(lams, dtype=np.float64), record_paths=True)
    return lams, penalised_fitness(res, DEFAULT_FAILURE_PENALTY), res


def summarise_regret(
    results: Sequence[ConfigResult], *, n_boot: int = 2000, seed: int = 0
) -> list[dict[str, Any]]:
    """Per method: mean regret in F and in λ with bootstrap 95 % intervals, the median regret in F,
    the mean F, the median of ``F / F*`` (the optimum's F is > 0 on every path), and the rate at
    which the path reached the goal without running through an obstacle (``success``)."""
    if not results:
        raise ValueError("results must hold at least one ConfigResult, got none")
    methods = list(results[0].fitness)
    rows = []
    f_opt = np.array([r.fitness_opt for r in results])
    for m in methods:
        f = np.array([r.fitness[m] for r in results])
        rf = f - f_opt
        rl = np.array([r.regret_lam[m] for r in results])
        row: dict[str, Any] = {"method": m, "configs": len(results)}
        row["regret_F"], row["regret_F_lo"], row["regret_F_hi"] = mean_ci(rf, n_boot=n_boot, seed=seed)
        row["median_regret_F"] = float(np.median(rf))
        row["regret_lam"], row["regret_lam_lo"], row["regret_lam_hi"] = mean_ci(rl, n_boot=n_boot, seed=seed)
        row["mean_F"] = float(f.mean())
        row["median_ratio"] = float(np.median(f / f_opt))
        row["success"] = float(np.mean([r.success[m] for r in results]))
        rows.append(row)
    rows.append(
        {
            "method": "per-config optimum (dense grid)",
            "configs": len(results),
            "regret_F": 0.0,
            "regret_F_lo": None,
            "regret_F_hi": None,
            "median_regret_F": 0.0,
            "regret_lam": 0.0,
            "regret_lam_lo": None,
            "regret_lam_hi": None,
            "mean_F": float(f_opt.mean()),
            "median_ratio": 1.0,
            "success": float(np.mean([r.success_opt for r in results])),
        }
    )
    for r in rows:
        for k, v in r.items():
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"regret summary: {k} of {r['method']!r} is {v}, expected a finite number")
    return rows


def format_regret_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The regret table in Markdown (means with 95 % intervals)."""

    def ci(r: Mapping[str, Any], k: str, fmt: str) -> str:
        v = r.get(k)
        if v is None:
            return "—"
        if r.get(k + "_lo") is None:
            return fmt.format(v)
        return f"{fmt.format(v)} [{fmt.format(r[k + '_lo'])}, {fmt.format(r[k + '_hi'])}]"

    lines = [
        "| method | configs | success | mean regret in F | median regret in F | mean regret in λ | mean F | "
        "median F / F* |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        ratio = f"{r['median_ratio']:.2f}"
        lines.append(
            f"| {r['method']} | {r['configs']} | {r['success']:.1%} | {ci(r, 'regret_F', '{:.3f}')} | "
            f"{r['median_regret_F']:.3f} | {ci(r, 'regret_lam', '{:.3f}')} | {r['mean_F']:.3f} | {ratio} |"
        )
    return "\n".join(lines)
