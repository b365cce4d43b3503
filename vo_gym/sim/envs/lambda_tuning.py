"""``vo_gym/LambdaTuning-v0``: one-step episodes in which the action is lam and the reward is minus F.

The env a tuner or a policy talks to when it chooses the robot size factor for a robot: each episode
draws (or takes) a robot configuration and a scenario, the agent answers with one lam, the whole path
is rolled out with the core planner (:func:`vo_gym.core.planner.rollout`) and the episode ends with the
reward ``-F``. A policy trained on it amortises the tuning: it predicts lam for configurations it has
never seen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from vo_gym.core.algorithm2 import DEFAULT_FAILURE_PENALTY, acceptable, penalised_fitness
from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.generators import random_scenario
from vo_gym.core.planner import RolloutResult, rollout
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = [
    "LambdaTuningEnv",
    "scenario_features",
    "OBSERVATION_NAMES",
]

#: Observation entries (see :class:`LambdaTuningEnv`): name, raw unit, (raw low, raw high) mapped to [0, 1].
_OBS: tuple[tuple[str, str, float, float], ...] = (
    ("diameter", "m", 0.0, 1.0),
    ("step", "m", 0.0, 0.5),
    ("margin", "m", 0.0, 0.5),
    ("step_over_radius", "-", 0.0, 2.0),
    ("margin_over_radius", "-", 0.0, 4.0),
    ("start_goal_distance", "m", 0.0, 10.0),
    ("n_obstacles", "-", 0.0, 32.0),
    ("line_safe", "m", -1.0, 3.0),
    ("line_position", "-", 0.0, 1.0),
    ("line_obstacle_radius", "m", 0.0, 1.0),
    ("goal_safe", "m", -1.0, 3.0),
    ("obstacles_near_line", "-", 0.0, 32.0),
    ("rho0", "m", 0.0, 5.0),
)
OBSERVATION_NAMES: tuple[str, ...] = tuple(o[0] for o in _OBS)
_LOW = np.array([o[2] for o in _OBS])
_SPAN = np.array([o[3] - o[2] for o in _OBS])

_RANDOM_RANGES = {"diameter": (0.2, 0.8), "step": (0.05, 0.4), "margin": (0.0, 0.4)}


def scenario_features(
    scenario: Scenario, robot: RobotConfig, field: FieldConfig | None = None
) -> dict[str, float]:
    """The raw (unnormalised) observation of a robot on a scenario, by name (see the env's table)."""
    fc = field or scenario.field_config
    R, m = robot.radius, robot.margin
    a, b = scenario.start, scenario.goal
    seg = b - a
    length = float(np.hypot(*seg))
    feats = {
        "diameter": robot.diameter,
        "step": robot.step,
        "margin": m,
        "step_over_radius": robot.step / R,
        "margin_over_radius": m / R,
        "start_goal_distance": length,
        "n_obstacles": float(scenario.n_obstacles),
        "line_safe": math.inf,
        "line_position": 0.0,
        "line_obstacle_radius": 0.0,
        "goal_safe": math.inf,
        "obstacles_near_line": 0.0,
        "rho0": fc.rho0,
    }
    if scenario.n_obstacles:
        c, r = scenario.centers, scenario.radii
        t = np.clip(((c - a) @ seg) / (length * length), 0.0, 1.0)
        closest = a + t[:, None] * seg
        surf = np.hypot(*(c - closest).T) - r  # distance of the straight line to each surface
        k = int(np.argmin(surf))
        feats["line_safe"] = float(surf[k] - R - m)
        feats["line_position"] = float(t[k])
        feats["line_obstacle_radius"] = float(r[k])
        feats["goal_safe"] = float((np.hypot(*(c - b).T) - r).min() - R - m)
        feats["obstacles_near_line"] = float(np.count_nonzero(surf <= fc.rho0))
    return feats


def _range(name: str, value: Any) -> tuple[float, float] | float:
    """A fixed value, or a (low, high) pair drawn from uniformly per episode."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(f"{name} must be a number or a (low, high) pair, got {value!r}")
        lo = check_real(f"{name} low", value[0], nonnegative=True)
        hi = check_real(f"{name} high", value[1], nonnegative=True)
        if lo > hi:
            raise ValueError(f"{name} range must have low <= high, got {value!r}")
        if name != "margin" and lo <= 0:
            raise ValueError(f"{name} range must be > 0, got {value!r}")
        return (lo, hi)
    return check_real(name, value, nonnegative=(name == "margin"), positive=(name != "margin"))


class LambdaTuningEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    One-step episodes of the paper's tuning problem (Shehata and Schlattmann, *Virtual obstacle
    parameter optimization for mobile robot path planning*). At reset the env fixes a robot
    configuration (diameter, step, margin) and a scenario, either given or drawn at random per
    episode. The agent answers with the robot size factor lam; the whole path of the constant-step
    planner with the virtual obstacle (docs/model.md) is rolled out with :func:`vo_gym.core.planner.rollout`,
    and the episode ends with the reward ``-F``, minus the paper's fitness of that path (3.8). A
    policy trained over random configurations predicts lam for robots it has never seen; tuners
    (GA, CMA-ES, TPE) can use the same interface, and :meth:`evaluate` scores many lam at once.

    ## Action Space

    A `Box(0.0, 1.0, (1,), float32)`: lam. Values outside [0, 1] are clipped to it; a NaN or infinite
    action raises a `ValueError`. For agents that want actions in [-1, 1] (stable-baselines3), wrap
    the env in `gymnasium.wrappers.RescaleAction(env, np.float32(-1), np.float32(1))`, which maps [-1, 1] onto [0, 1]
    without changing what lam means.

    ## Observation Space

    A `Box(0.0, 1.0, (13,), float32)`. Each entry is a raw quantity mapped linearly from the range
    below onto [0, 1] (``(x - low) / (high - low)``) and clipped to [0, 1] outside it. "line" is the
    straight segment from start to goal; its "obstacle" is the one whose surface comes closest to it;
    ``safe`` is the paper's (3.5), ``distance - R_r - margin``.

    | Num | Observation             | Raw unit | Raw range mapped to [0, 1] | Without obstacles |
    |-----|-------------------------|----------|----------------------------|-------------------|
    | 0   | diameter                | m        | 0 to 1                     |                   |
    | 1   | step                    | m        | 0 to 0.5                   |                   |
    | 2   | margin                  | m        | 0 to 0.5                   |                   |
    | 3   | step / radius           | -        | 0 to 2                     |                   |
    | 4   | margin / radius         | -        | 0 to 4                     |                   |
    | 5   | start-goal distance     | m        | 0 to 10                    |                   |
    | 6   | number of obstacles     | -        | 0 to 32                    | 0                 |
    | 7   | safe of the line        | m        | -1 to 3                    | 1 (clipped)       |
    | 8   | obstacle's place on line| -        | 0 (start) to 1 (goal)      | 0                 |
    | 9   | obstacle's radius       | m        | 0 to 1                     | 0                 |
    | 10  | safe at the goal        | m        | -1 to 3                    | 1 (clipped)       |
    | 11  | obstacles within rho0 of the line | - | 0 to 32                | 0                 |
    | 12  | rho0 (influence distance)| m       | 0 to 5                     |                   |

    The observation does not change during the (one-step) episode; :func:`scenario_features` gives the
    raw values.

    ## Rewards

    ``-F`` of the path (equation 3.8, ``w1 * alphapath + w2 * d``) when the path reaches the goal
    without overlapping an obstacle (exactly, unless F exceeds ``failure_penalty``; the reward is
    then ``-failure_penalty``). A failure is a path that does not reach the goal (``F = +inf``,
    docs/model.md) or, unless ``collision_blind``, one that overlaps an obstacle on the way
    (``collided``); its reward is ``-failure_penalty * (1 + min(max(r / D, c / R_r), 1))``, ``r`` the
    distance from the path's last point to the goal, ``D`` the start-goal distance, ``c`` the depth
    of the collision and ``R_r`` the robot's radius: between ``-2 * failure_penalty`` and
    ``-failure_penalty`` (default 1000; paths that arrive have F below about 100 on the paper's
    cases), less negative when the robot ended nearer the goal or collided less deeply
    (:func:`penalised_fitness`, the same score the tuners of :mod:`vo_gym.agents` minimise).
    ``collision_blind=True`` is the paper's collision-blind reward: ``-F`` for every path that arrives. The reward is always finite, in ``[-2 * failure_penalty, 0]``; ``info``
    carries the true F.

    ## Starting State

    Per episode, each of ``diameter``, ``step``, ``margin`` is its fixed value or drawn uniformly from
    its ``(low, high)`` range; with ``step_le_radius`` (the paper's assumption 4), a drawn step is drawn
    from ``(low, min(high, radius))`` instead (the radius itself when ``low`` exceeds it). The scenario is the given one, ``"random"`` (``n_obstacles`` random circles
    from :func:`vo_gym.core.generators.random_scenario`, drawn from the env's generator) or drawn from a list
    of scenarios. Everything random comes from ``self.np_random``: ``reset(seed=s)`` is deterministic.

    ## Episode End

    Every episode ends after its one step: ``terminated=True``, ``truncated=False``. A further
    ``step`` without a ``reset`` is refused (``gymnasium.error.ResetNeeded``), and so is a ``step``
    after a ``reset`` that raised; :meth:`evaluate` scores many lam on the current configuration.

    ## Info

    ``fitness`` (the paper's F, ``inf`` when not reached), ``alphapath``, ``d``, ``min_safe``,
    ``min_clearance`` (metres), ``reached``, ``collided``, ``stuck``, ``steps``, ``length`` (metres),
    ``lam`` (after clipping), ``penalised`` (the reward is not ``-F``), ``remaining`` (metres from the
    path's end to the goal), ``diameter``,
    ``step``, ``margin``, ``scenario`` (its name), and ``path`` (``(n, 2)`` metres) when
    ``record_path`` or a render mode is set. ``reset`` returns the configuration and scenario name.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import vo_gym
    >>> env = gym.make("vo_gym/LambdaTuning-v0")                       # the paper's test case
    >>> env = gym.make("vo_gym/LambdaTuning-v0", randomize=True, scenario="random")
    >>> obs, info = env.reset(seed=0, options={"diameter": 0.4, "step": 0.2, "margin": 0.4})
    ```

    | Parameter         | Type                          | Default      | Description |
    |-------------------|-------------------------------|--------------|-------------|
    | `scenario`        | str, Scenario or list of them | `"paper-a3"` | a name, a .toml/.json file, a Scenario, `"random"`, or a list to draw from |
    | `diameter`        | float or (low, high)          | 0.3          | robot diameter, metres |
    | `step`            | float or (low, high)          | 0.1          | step size, metres |
    | `margin`          | float or (low, high)          | 0.113        | safety margin, metres |
    | `randomize`       | bool                          | `False`      | draw diameter in (0.2, 0.8), step in (0.05, 0.4), margin in (0, 0.4) for every value not given |
    | `step_le_radius`  | bool                          | `True`       | draw a random step at most the radius |
    | `n_obstacles`     | int                           | 10           | obstacles of `"random"` scenarios |
    | `failure_penalty` | float                         | 1000         | F charged when the goal is not reached |
    | `collision_blind` | bool                          | `False`      | the paper's reward: a path through an obstacle counts with its F |
    | `fitness`, `field`, `planner` | FitnessConfig, FieldConfig, PlannerConfig | defaults | the paper's weights, gains (default the scenario's own) and the step budget |
    | `record_path`     | bool                          | `False`      | put the path in `info` |
    | `render_mode`     | None or `"rgb_array"`         | `None`       | `"rgb_array"` draws the last path (matplotlib) |

    `reset(options=...)` accepts `diameter`, `step`, `margin` (numbers) and `scenario` for one episode.

    ## Version History

    * v0: Initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        scenario: str | Scenario | Sequence[str | Scenario] = "paper-a3",
        diameter: float | tuple[float, float] | None = None,
        step: float | tuple[float, float] | None = None,
        margin: float | tuple[float, float] | None = None,
        *,
        randomize: bool = False,
        step_le_radius: bool = True,
        n_obstacles: int = 10,
        failure_penalty: float = DEFAULT_FAILURE_PENALTY,
        collision_blind: bool = False,
        fitness: FitnessConfig | None = None,
        field: FieldConfig | None = None,
        planner: PlannerConfig | None = None,
        record_path: bool = False,
        render_mode: str | None = None,
    ) -> None:
        fixed = {"diameter": 0.3, "step": 0.1, "margin": 0.113}
        given = {"diameter": diameter, "step": step, "margin": margin}
        self._spec: dict[str, tuple[float, float] | float] = {}
        for k, v in given.items():
            if v is None:
                v = _RANDOM_RANGES[k] if randomize else fixed[k]
            self._spec[k] = _range(k, v)
        self._scenario_spec = self._check_scenario_spec(scenario)
        self.n_obstacles = int(check_real("n_obstacles", n_obstacles, nonnegative=True, integer=True))
        self.failure_penalty = check_real("failure_penalty", failure_penalty, positive=True)
        if not isinstance(collision_blind, (bool, np.bool_)):
            raise ValueError(f"collision_blind must be True or False, got {collision_blind!r}")
        self.collisions = "allow" if collision_blind else "fail"
        self.step_le_radius = bool(step_le_radius)
        for name, val, cls in (
            ("fitness", fitness, FitnessConfig),
            ("field", field, FieldConfig),
            ("planner", planner, PlannerConfig),
        ):
            if val is not None and not isinstance(val, cls):
                raise ValueError(f"{name} must be a {cls.__name__} or None, got {val!r}")
        self.fitness = fitness or FitnessConfig()
        self.field = field
        self.planner = planner or PlannerConfig()
        self.record_path = bool(record_path)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        # a fixed configuration is validated (and warned about) once, here
        self._fixed_robot: RobotConfig | None = None
        if not any(isinstance(v, tuple) for v in self._spec.values()):
            self._fixed_robot = RobotConfig(**self._spec)  # type: ignore[arg-type]
        self.action_space = spaces.Box(np.zeros(1, np.float32), np.ones(1, np.float32), dtype=np.float32)
        n = len(_OBS)
        self.observation_space = spaces.Box(np.zeros(n, np.float32), np.ones(n, np.float32), dtype=np.float32)
        self.robot: RobotConfig | None = None
        self.scenario: Scenario | None = None
        self._obs: np.ndarray | None = None
        self._last: RolloutResult | None = None

    # -- configuration -----------------------------------------------------------------------------
    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The default keyword arguments (the paper's test case and first robot)."""
        return {
            "scenario": "paper-a3",
            "diameter": 0.3,
            "step": 0.1,
            "margin": 0.113,
            "randomize": False,
            "step_le_radius": True,
            "n_obstacles": 10,
            "failure_penalty": DEFAULT_FAILURE_PENALTY,
            "collision_blind": False,
            "record_path": False,
            "render_mode": None,
        }

    @staticmethod
    def _check_scenario_spec(spec: Any) -> list[Scenario | str]:
        items = list(spec) if isinstance(spec, (list, tuple)) else [spec]
        if not items:
            raise ValueError(
                "scenario must be a name, a Scenario, 'random' or a non-empty list of them, got []"
            )
        return [s if s == "random" else get_scenario(s) for s in items]

    def _draw(self, name: str, radius: float | None = None) -> float:
        v = self._spec[name]
        if isinstance(v, tuple):
            lo, hi = v
            if name == "step" and self.step_le_radius and radius is not None:
                hi = min(hi, radius)
                lo = min(lo, hi)
            return float(self.np_random.uniform(lo, hi))
        return float(v)

    def _draw_scenario(self, spec: Any = None) -> Scenario:
        if spec is None:
            items = self._scenario_spec
            spec = items[0] if len(items) == 1 else items[int(self.np_random.integers(len(items)))]
        if isinstance(spec, str) and spec == "random":
            return random_scenario(self.np_random, self.n_obstacles)
        return get_scenario(spec)

    # -- Gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._obs = None  # a reset that raises leaves no episode to step
        self._last = None
        options = dict(options or {})
        unknown = sorted(set(options) - {"diameter", "step", "margin", "scenario"})
        if unknown:
            raise ValueError(
                f"reset options: unknown key(s) {unknown}; expected some of diameter, step, margin, scenario"
            )
        if self._fixed_robot is not None and not ({"diameter", "step", "margin"} & set(options)):
            robot = self._fixed_robot
        else:
            d = options["diameter"] if "diameter" in options else self._draw("diameter")
            d = check_real("diameter", d, positive=True)
            s = options["step"] if "step" in options else self._draw("step", 0.5 * d)
            m = options["margin"] if "margin" in options else self._draw("margin")
            robot = RobotConfig(diameter=d, step=s, margin=m)
        self.robot = robot
        self.scenario = self._draw_scenario(options.get("scenario"))
        feats = scenario_features(self.scenario, robot, self.field)
        raw = np.array([feats[n] for n in OBSERVATION_NAMES], dtype=np.float64)
        obs = np.clip((np.minimum(raw, 1e9) - _LOW) / _SPAN, 0.0, 1.0)
        self._obs = obs.astype(np.float32)
        self._last = None
        return self._obs.copy(), self._config_info()

    def _config_info(self) -> dict[str, Any]:
        assert self.robot is not None and self.scenario is not None
        return {
            "diameter": self.robot.diameter,
            "step": self.robot.step,
            "margin": self.robot.margin,
            "scenario": self.scenario.name,
        }

    def _check_action(self, action: Any) -> float:
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"action must be lam, a number or an array of shape (1,), got {action!r}"
            ) from exc
        if a.shape != (1,):
            raise ValueError(f"action must be lam, of shape (1,), got shape {np.shape(action)}")
        if not math.isfinite(a[0]):
            raise ValueError(f"action must be a finite lam in [0, 1], got {a[0]!r}")
        return float(np.clip(a[0], 0.0, 1.0))

    def step(self, action: Any):
        if self._obs is None:
            raise ResetNeeded("call reset() before step()")
        if self._last is not None:
            raise ResetNeeded(
                "the episode has ended (LambdaTuning-v0 episodes are one step): call reset() before step(), "
                "or evaluate() to score several lam on one configuration"
            )
        lam = self._check_action(action)
        record = self.record_path or self.render_mode is not None
        res = self._rollout(np.array([lam]), True)  # the points are needed for a failure's reward
        self._last = res
        reward = float(self._rewards(res)[0])
        info = self._config_info()
        info.update(res.summary(0))
        info["lam"] = info.pop("lambda")
        info["stuck"] = bool(res.stuck[0])
        info["penalised"] = bool(not acceptable(res, self.collisions)[0] or res.fitness[0] > self.failure_penalty)
        info["remaining"] = float(np.hypot(*(res.path(0)[-1] - self.scenario.goal)))
        if record:
            info["path"] = res.path(0).copy()
        return self._obs.copy(), reward, True, False, info

    def _rollout(self, lam: np.ndarray, record: bool) -> RolloutResult:
        assert self.robot is not None and self.scenario is not None
        return rollout(
            self.scenario,
            self.robot,
            lam,
            field=self.field,
            fitness=self.fitness,
            planner=self.planner,
            record_paths=record,
        )

    def _rewards(self, res: RolloutResult) -> np.ndarray:
        return -penalised_fitness(res, self.failure_penalty, self.collisions)

    def evaluate(self, lams: Sequence[float] | np.ndarray) -> tuple[np.ndarray, RolloutResult]:
        """Rewards of many lam on the current configuration at once (one batched rollout).

        Returns ``(rewards, rollout)``: rewards of shape ``(B,)`` as :meth:`step` would give them
        (lam clipped to [0, 1]) and the :class:`~vo_gym.core.planner.RolloutResult` with the terms.
        """
        if self._obs is None:
            raise ResetNeeded("call reset() before evaluate()")
        arr = np.asarray(lams, dtype=np.float64).reshape(-1)
        if arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(f"lams must be a non-empty array of finite numbers, got {lams!r}")
        res = self._rollout(np.clip(arr, 0.0, 1.0), True)
        return self._rewards(res), res

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self.scenario is None:
            raise ResetNeeded("call reset() before render()")
        from vo_gym.sim.plotting import draw_scenario, require_matplotlib

        plt = require_matplotlib()
        fig, ax = plt.subplots(figsize=(5, 4), dpi=80)
        try:
            draw_scenario(ax, self.scenario, self.robot)
            if self._last is not None:
                p = self._last.path(0)
                ax.plot(p[:, 0], p[:, 1], ".-", color="tab:orange", ms=3, lw=1)
                ax.set_title(f"lam = {self._last.lam[0]:.3f}, F = {self._last.fitness[0]:.4g}")
            fig.canvas.draw()
            frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        finally:
            plt.close(fig)
        return frame.astype(np.uint8)

    def close(self) -> None:
        self._last = None
