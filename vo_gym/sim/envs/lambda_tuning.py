"""``vo_gym/LambdaTuning-v0``: one-step episodes in which the action is lam and the reward is minus F.

The env a tuner or a policy talks to when it chooses the robot size factor for a robot: each episode
draws (or takes) a robot configuration and a scenario, the agent answers with one lam, the whole path
is rolled out with the core planner (:func:`vo_gym.core.planner.rollout`) and the episode ends with the
reward ``-F``. A policy trained on it amortises the tuning: it predicts lam for configurations it has
never seen.

:class:`LambdaTuningVectorEnv` (the ``vector_entry_point``) runs N of these envs with one batched
rollout per step, as Gymnasium's ``cartpole.py`` keeps ``CartPoleVectorEnv`` beside ``CartPoleEnv``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding

from vo_gym.core.algorithm2 import acceptable, penalised_fitness
from vo_gym.core.config import FieldConfig, RobotConfig
from vo_gym.core.planner import BatchResult, RolloutResult, rollout, rollout_batch
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.envs.config import LambdaTuningConfig, make_config
from vo_gym.sim.envs.native import OneStepVectorEnv, lam_action

__all__ = [
    "LambdaTuningEnv",
    "LambdaTuningVectorEnv",
    "LambdaTuningConfig",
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


def _distinct(items: Sequence[Any]) -> tuple[list[Any], np.ndarray]:
    """The distinct objects of ``items`` (by identity) and each item's index into them."""
    if items and all(v is items[0] for v in items):  # the common case: one configuration for every env
        return [items[0]], np.zeros(len(items), dtype=np.intp)
    seen: dict[int, int] = {}
    out: list[Any] = []
    inv = np.empty(len(items), dtype=np.intp)
    for i, v in enumerate(items):
        k = seen.get(id(v))
        if k is None:
            k = seen[id(v)] = len(out)
            out.append(v)
        inv[i] = k
    return out, inv


def _padded_obstacles(scenarios: Sequence[Scenario]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Obstacle-major ``cx, cy, r`` of shape ``(n, B)``, padded to the longest list, and which entries are
    real."""
    B = len(scenarios)
    n = max(sc.n_obstacles for sc in scenarios)
    cx, cy, r = np.zeros((n, B)), np.zeros((n, B)), np.zeros((n, B))
    real = np.zeros((n, B), dtype=bool)
    for j, sc in enumerate(scenarios):
        k = sc.n_obstacles
        if k:
            cx[:k, j], cy[:k, j] = sc.centers[:, 0], sc.centers[:, 1]
            r[:k, j] = sc.radii
            real[:k, j] = True
    return cx, cy, r, real


def _raw_features(
    scenarios: Sequence[Scenario],
    diameter: np.ndarray,
    step: np.ndarray,
    margin: np.ndarray,
    rho0: np.ndarray,
) -> np.ndarray:
    """The raw observations of row ``i`` (robot ``diameter[i], step[i], margin[i]`` on ``scenarios[i]``),
    ``(B, 13)``.

    Element-wise arithmetic only, so that a row's values do not depend on the other rows: the single
    env computes its observation with a batch of one.
    """
    B = len(scenarios)
    uniq, of = _distinct(scenarios)
    R = 0.5 * diameter
    ends = np.array([(*sc.start, *sc.goal) for sc in uniq], dtype=np.float64)[of]
    ax, ay, bx, by = ends.T
    sx, sy = bx - ax, by - ay
    length = np.hypot(sx, sy)
    raw = np.empty((B, len(_OBS)))
    raw[:, 0], raw[:, 1], raw[:, 2] = diameter, step, margin
    raw[:, 3] = step / R
    raw[:, 4] = margin / R
    raw[:, 5] = length
    raw[:, 6] = np.array([float(sc.n_obstacles) for sc in uniq])[of]
    raw[:, 7:12] = (np.inf, 0.0, 0.0, np.inf, 0.0)
    raw[:, 12] = rho0
    cx, cy, r, real = (a[:, of] for a in _padded_obstacles(uniq))
    some = real.any(axis=0)
    if some.any():
        t = np.clip(((cx - ax) * sx + (cy - ay) * sy) / (length * length), 0.0, 1.0)
        surf = (
            np.hypot(cx - (ax + t * sx), cy - (ay + t * sy)) - r
        )  # distance of the straight line to each surface
        surf = np.where(real, surf, np.inf)
        k = np.argmin(surf, axis=0)[some]
        cols = np.flatnonzero(some)
        goal_surf = np.where(real, np.hypot(cx - bx, cy - by) - r, np.inf)
        raw[cols, 7] = surf[k, cols] - R[cols] - margin[cols]
        raw[cols, 8] = t[k, cols]
        raw[cols, 9] = r[k, cols]
        raw[cols, 10] = goal_surf.min(axis=0)[cols] - R[cols] - margin[cols]
        raw[cols, 11] = np.count_nonzero(surf <= rho0, axis=0)[cols]
    return raw


def _normalise(raw: np.ndarray) -> np.ndarray:
    """Raw observations mapped onto [0, 1] (see the env's table), float32."""
    return np.clip((np.minimum(raw, 1e9) - _LOW) / _SPAN, 0.0, 1.0).astype(np.float32)


def scenario_features(
    scenario: Scenario, robot: RobotConfig, field: FieldConfig | None = None
) -> dict[str, float]:
    """The raw (unnormalised) observation of a robot on a scenario, by name (see the env's table)."""
    fc = field or scenario.field_config
    raw = _raw_features(
        [scenario],
        np.array([robot.diameter]),
        np.array([robot.step]),
        np.array([robot.margin]),
        np.array([fc.rho0]),
    )[0]
    return {name: float(v) for name, v in zip(OBSERVATION_NAMES, raw)}


def _spaces() -> tuple[spaces.Box, spaces.Box]:
    """The action space (lam) and the observation space of both envs."""
    n = len(_OBS)
    action = spaces.Box(np.zeros(1, np.float32), np.ones(1, np.float32), dtype=np.float32)
    return action, spaces.Box(np.zeros(n, np.float32), np.ones(n, np.float32), dtype=np.float32)


def observe(
    field: FieldConfig | None, scenarios: Sequence[Scenario], robots: Sequence[RobotConfig]
) -> np.ndarray:
    """The observations of robot ``i`` on scenario ``i``, ``(B, 13)`` float32: what both envs observe.

    ``field``: the env's gains, None for each scenario's own."""
    u_robots, r_of = _distinct(robots)
    u_scs, s_of = _distinct(scenarios)
    raw = _raw_features(
        scenarios,
        np.array([r.diameter for r in u_robots])[r_of],
        np.array([r.step for r in u_robots])[r_of],
        np.array([r.margin for r in u_robots])[r_of],
        np.array([(field or sc.field_config).rho0 for sc in u_scs])[s_of],
    )
    return _normalise(raw)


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
    the env in `gymnasium.wrappers.RescaleAction(env, np.float32(-1), np.float32(1))`, which maps [-1, 1]
    onto [0, 1] without changing what lam means.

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
    ``collision_blind=True`` is the paper's collision-blind reward: ``-F`` for every path that arrives.
    The reward is always finite, in ``[-2 * failure_penalty, 0]``; ``info`` carries the true F.

    ## Starting State

    Per episode, each of ``diameter``, ``step``, ``margin`` is its fixed value or drawn uniformly from
    its ``(low, high)`` range; with ``step_le_radius`` (the paper's assumption 4), a drawn step is drawn
    from ``(low, min(high, radius))`` instead (the radius itself when ``low`` exceeds it). The scenario is
    the given one, ``"random"`` (``n_obstacles`` random circles from
    :func:`vo_gym.core.generators.random_scenario`, drawn from the env's generator, with start and goal
    at least ``max(0.25, radius)`` metres from the walls, as VirtualObstacle-v0 draws them, so that the
    robot fits at both) or drawn from a list of scenarios. Everything random comes from
    ``self.np_random``: ``reset(seed=s)`` is deterministic.

    ## Episode End

    Every episode ends after its one step: ``terminated=True``, ``truncated=False``. A further
    ``step`` without a ``reset`` is refused (``gymnasium.error.ResetNeeded``), and so is a ``step``
    after a ``reset`` that raised; :meth:`evaluate` scores many lam on the current configuration.

    ## Info

    ``fitness`` (the paper's F, ``inf`` when not reached), ``alphapath``, ``d``, ``min_safe``,
    ``min_clearance`` (metres), ``reached``, ``collided``, ``stuck``, ``steps``, ``length`` (metres),
    ``lam`` (after clipping), ``penalised`` (the reward is not ``-F``), ``remaining`` (metres from the
    path's end to the goal), ``diameter``,
    ``step``, ``margin``, ``scenario`` (its name), and ``path`` (a tuple of ``(x, y)`` points, metres,
    start and end included, so that Gymnasium's vector envs can stack the infos of paths of different
    lengths) when ``record_path`` or a render mode is set. ``reset`` returns the configuration and
    scenario name.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import vo_gym
    >>> env = gym.make("vo_gym/LambdaTuning-v0")                       # the paper's test case
    >>> env = gym.make("vo_gym/LambdaTuning-v0", randomize=True, scenario="random")
    >>> obs, info = env.reset(seed=0, options={"diameter": 0.4, "step": 0.2, "margin": 0.4})
    ```

    - `scenario` (str, Scenario or a list of them; `"paper-a3"`): a name, a .toml/.json file, a
      Scenario, `"random"`, or a list to draw from.
    - `diameter`, `step`, `margin` (a float or a (low, high) pair; 0.3, 0.1, 0.113): the robot, metres.
    - `randomize` (bool; `False`): draw diameter in (0.2, 0.8), step in (0.05, 0.4), margin in (0, 0.4)
      for every value not given.
    - `step_le_radius` (bool; `True`): draw a random step at most the radius.
    - `n_obstacles` (int; 10): obstacles of `"random"` scenarios.
    - `failure_penalty` (float; 1000): F charged when the goal is not reached.
    - `collision_blind` (bool; `False`): the paper's reward, a path through an obstacle counts with its F.
    - `fitness`, `field`, `planner` (FitnessConfig, FieldConfig, PlannerConfig, or a dict of its fields; the
      defaults): the paper's weights, the gains (default the scenario's own) and the step budget.
    - `record_path` (bool; `False`): put the path in `info`.
    - `render_mode` (None or `"rgb_array"`; `None`): `"rgb_array"` draws the last path (matplotlib).

    `reset(options=...)` accepts `diameter`, `step`, `margin` (numbers) and `scenario` for one episode.

    The parameters (`render_mode` apart) are the fields of
    :class:`~vo_gym.sim.envs.config.LambdaTuningConfig`, checked once when it is built: the env starts
    from `default_config()`, updated by `config` (a `LambdaTuningConfig` or a dict of its fields) and
    then by the keyword arguments (`env.config`), as `VirtualObstacle-v0` does (docs/env.md).

    ## Vector env

    ```python
    >>> envs = gym.make_vec("vo_gym/LambdaTuning-v0", num_envs=1024, vectorization_mode="vector_entry_point",
    ...                     randomize=True)
    ```

    returns a :class:`LambdaTuningVectorEnv`: 1024 of these envs (the same keyword arguments, seeded
    ``seed + i``) whose episodes one batched rollout evaluates at each step
    (:func:`vo_gym.core.planner.rollout_batch`, a robot and a scenario per row); it gives what
    ``vectorization_mode="sync"`` gives (the tests compare them), many times faster (docs/env.md).
    ``autoreset_mode="SameStep"`` rolls out at every step, and
    :meth:`LambdaTuningVectorEnv.evaluate` scores several lam per configuration at once.

    ## Version History

    * v0: Initial version (random scenarios keep a robot radius off the walls; ``info["path"]`` is a
      tuple of points).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        scenario: str | Scenario | Sequence[str | Scenario] | None = None,
        diameter: float | tuple[float, float] | None = None,
        step: float | tuple[float, float] | None = None,
        margin: float | tuple[float, float] | None = None,
        *,
        config: LambdaTuningConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        # -- configuration
        given = {"scenario": scenario, "diameter": diameter, "step": step, "margin": margin}
        kwargs.update({k: v for k, v in given.items() if v is not None})
        self.config = make_config(
            LambdaTuningConfig, self.default_config(), config, kwargs, type(self).__name__
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode

        # -- spaces
        self.action_space, self.observation_space = _spaces()

        # -- the episode (set by reset)
        self.robot: RobotConfig | None = None
        self.scenario: Scenario | None = None
        self._obs: np.ndarray | None = None
        self._last: RolloutResult | None = None

    @classmethod
    def default_config(cls) -> LambdaTuningConfig:
        """The whole configuration an env starts from: the paper's test case and first robot."""
        return LambdaTuningConfig()

    @property
    def _scenario_spec(self) -> tuple[Scenario | str, ...]:
        # read by agents/rl/amortised.py; the configuration's scenarios
        return self.config.scenarios

    # -- Gymnasium API -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._obs = None  # a reset that raises leaves no episode to step
        self._last = None
        self.robot, self.scenario = self.config.draw_episode(self.np_random, options)
        self._obs = observe(self.config.field, [self.scenario], [self.robot])[0]
        return self._obs.copy(), self._config_info()

    def _config_info(self) -> dict[str, Any]:
        assert self.robot is not None and self.scenario is not None
        return {
            "diameter": self.robot.diameter,
            "step": self.robot.step,
            "margin": self.robot.margin,
            "scenario": self.scenario.name,
        }

    def step(self, action: Any):
        if self._obs is None:
            raise ResetNeeded("call reset() before step()")
        if self._last is not None:
            raise ResetNeeded(
                "the episode has ended (LambdaTuning-v0 episodes are one step): call reset() before step(), "
                "or evaluate() to score several lam on one configuration"
            )
        lam = lam_action(action)
        cfg = self.config
        record = cfg.record_path or self.render_mode is not None
        res = self._rollout(np.array([lam]), record)
        self._last = res
        reward = float(self._rewards(res)[0])
        info = self._config_info()
        info.update(res.summary(0))
        info.pop("mode")  # always "direct" here (the env does not follow a global path)
        info["lam"] = info.pop("lambda")
        info["stuck"] = bool(res.stuck[0])
        ok = acceptable(res, cfg.collisions)[0]
        info["penalised"] = bool(not ok or res.fitness[0] > cfg.failure_penalty)
        info["remaining"] = float(np.hypot(*(res.end[0] - self.scenario.goal)))
        if record:  # a tuple of (x, y) points: vector envs stack the infos of paths of different lengths
            info["path"] = tuple(map(tuple, res.path(0).tolist()))
        return self._obs.copy(), reward, True, False, info

    def _rollout(self, lam: np.ndarray, record: bool) -> RolloutResult:
        assert self.robot is not None and self.scenario is not None
        return rollout(self.scenario, self.robot, lam, record_paths=record, **self.config.planning())

    def _rewards(self, res: RolloutResult) -> np.ndarray:
        return -penalised_fitness(res, self.config.failure_penalty, self.config.collisions)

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


#: The info entries of a step, their types as the single env gives them (Gymnasium's vector envs stack
#: them into arrays of these dtypes).
_STEP_INFO: tuple[tuple[str, type], ...] = (
    ("fitness", float), ("alphapath", float), ("d", float), ("min_safe", float), ("min_clearance", float),
    ("reached", bool), ("collided", bool), ("steps", int), ("length", float), ("lam", float), ("stuck", bool),
    ("penalised", bool), ("remaining", float),
)  # fmt: skip


class LambdaTuningVectorEnv(OneStepVectorEnv):
    """``num_envs`` LambdaTuning envs whose episodes are rolled out together: one batched rollout per step.

    ``gym.make_vec("vo_gym/LambdaTuning-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)``
    returns it. It behaves as N :class:`LambdaTuningEnv` made with the same ``kwargs`` and seeded
    ``seed + i`` in a ``gymnasium.vector.SyncVectorEnv``: the same batched spaces, observations,
    rewards, terminations, infos (with Gymnasium's ``_key`` masks; ``path``, with ``record_path``, a
    tuple of points per env) and autoreset. Each env draws its episodes from its own generator, in
    the single env's order; a step rolls out the N (robot, scenario, lam) rows at once with
    :func:`vo_gym.core.planner.rollout_batch`, whose rows equal the single env's rollouts bit for bit.

    With Gymnasium's default next-step autoreset (``metadata["autoreset_mode"]``), a step after the
    one-step episodes end starts new ones (its actions ignored, rewards 0), so half of the steps
    roll out; ``autoreset_mode="SameStep"`` rolls out at every step (the new episodes' observations
    returned at once, the ended ones' in ``info["final_obs"]`` and ``info["final_info"]``, as the sync env
    gives them). :meth:`evaluate` scores several lam on every env's current configuration in one
    rollout, without ending the episodes. ``render_mode`` is refused: use
    ``gym.make_vec(..., vectorization_mode="sync")`` for rendering.

    Args:
        num_envs: the number of envs (>= 1).
        autoreset_mode: ``"NextStep"`` (default, Gymnasium's) or ``"SameStep"``.
        max_episode_steps: gymnasium's ``TimeLimit`` as ``vectorization_mode="sync"`` applies it
            (``gym.make_vec`` passes it to a ``vector_entry_point``): 1 truncates every (one-step) episode,
            more changes nothing.
        config, **kwargs: the configuration, as :class:`LambdaTuningEnv` takes it
            (:class:`~vo_gym.sim.envs.config.LambdaTuningConfig`).
    """

    def _setup(self) -> None:
        action_space, observation_space = _spaces()
        self._start(observation_space, action_space)
        N = self.num_envs
        self._seeds: list[int | None] = [None] * N  # the seed of a generator not made yet
        self._robots: list[RobotConfig | None] = [None] * N

    def evaluate(
        self, lams: Sequence[float] | np.ndarray, *, record_paths: bool = True
    ) -> tuple[np.ndarray, BatchResult]:
        """Rewards of several lam on each env's current configuration, in one batched rollout.

        ``lams``: shape ``(num_envs,)`` (one lam per env) or ``(num_envs, K)`` (K per env); clipped to [0, 1].
        ``record_paths=False`` keeps only the scores (faster, and the memory bounded for large K).
        Returns ``(rewards, rollout)``: rewards of shape ``(num_envs, K)`` as :meth:`step` would give them
        and the :class:`~vo_gym.core.planner.BatchResult` of the ``num_envs * K`` rows (env ``i``'s lam ``k``
        is row ``i * K + k``). The episodes go on: nothing is reset or ended.
        """
        arr, rows = self._evaluation(lams)
        res = self._rollout(rows, np.clip(arr.reshape(-1), 0.0, 1.0), bool(record_paths))
        return self._rewards(res).reshape(self.num_envs, -1), res

    @classmethod
    def default_config(cls) -> LambdaTuningConfig:
        """The configuration the env starts from, as :meth:`LambdaTuningEnv.default_config`."""
        return LambdaTuningConfig()

    @property
    def robots(self) -> list[RobotConfig | None]:
        """Each env's robot in its current episode."""
        return list(self._robots)

    # -- internals ---------------------------------------------------------------------------------
    def _reset_rows(
        self, ids: np.ndarray, seeds: Sequence[int | None], options: dict[str, Any] | None
    ) -> None:
        """New episodes for the envs ``ids``, each drawn from its own generator as the single env draws them.

        A generator is made from its seed when it is first drawn from (the same state as made at once).
        """
        cfg = self.config
        for i, seed in zip(ids.tolist(), seeds):
            if seed is not None:
                self._rngs[i], self._seeds[i] = None, int(seed)
        if cfg.draws_nothing(options):  # every env gets the same episode
            robot, sc = cfg.draw_episode(None, options)
            for i in ids.tolist():
                self._robots[i], self._scenarios[i] = robot, sc
        else:
            for i in ids.tolist():
                if self._rngs[i] is None:
                    self._rngs[i], _ = seeding.np_random(self._seeds[i])
                    self._seeds[i] = None
                self._robots[i], self._scenarios[i] = cfg.draw_episode(self._rngs[i], options)
        if ids.size:
            scs, robots = [self._scenarios[i] for i in ids], [self._robots[i] for i in ids]
            self._obs[ids] = observe(cfg.field, scs, robots)

    def _rollout(self, rows: np.ndarray, lam: np.ndarray, record: bool) -> BatchResult:
        scenarios, robots = [self._scenarios[i] for i in rows], [self._robots[i] for i in rows]
        return rollout_batch(scenarios, robots, lam, record_paths=record, **self.config.planning())

    def _rewards(self, res: BatchResult) -> np.ndarray:
        return -penalised_fitness(res, self.config.failure_penalty, self.config.collisions)

    def _play(self, ids: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """Roll out the episodes of the envs ``ids``: their rewards and the step's infos."""
        cfg = self.config
        res = self._rollout(ids, lam, cfg.record_path)
        ok = acceptable(res, cfg.collisions)
        values: dict[str, Any] = {
            "fitness": res.fitness, "alphapath": res.alphapath, "d": res.d, "min_safe": res.min_safe,
            "min_clearance": res.min_clearance, "reached": res.reached, "collided": res.collided,
            "steps": res.steps, "length": res.length, "lam": res.lam, "stuck": res.stuck,
            "penalised": ~ok | (res.fitness > cfg.failure_penalty),
            "remaining": np.hypot(res.end[:, 0] - res.goal[:, 0], res.end[:, 1] - res.goal[:, 1]),
        }  # fmt: skip
        if cfg.record_path:
            values["path"] = [tuple(map(tuple, res.path(j).tolist())) for j in range(len(res))]
        return self._rewards(res), self._infos(values, ids)

    def _infos(self, values: dict[str, Any], ids: np.ndarray) -> dict[str, Any]:
        """The infos of the episodes that ended at ``ids`` (the single env's, stacked with their masks)."""
        N = self.num_envs
        mask = np.zeros(N, dtype=bool)
        mask[ids] = True
        infos = self._reset_infos(ids)
        for key, kind in _STEP_INFO:
            arr = np.zeros(N, dtype=kind)
            arr[ids] = values[key]
            infos[key], infos["_" + key] = arr, mask.copy()
        if "path" in values:
            path = np.full(N, None, dtype=object)
            for j, i in enumerate(ids.tolist()):
                path[i] = values["path"][j]
            infos["path"], infos["_path"] = path, mask.copy()
        return infos

    def _reset_infos(self, ids: np.ndarray) -> dict[str, Any]:
        """The reset infos (each env's configuration and scenario name) of the envs ``ids``."""
        N = self.num_envs
        mask = np.zeros(N, dtype=bool)
        mask[ids] = True
        infos: dict[str, Any] = {}
        u_robots, r_of = _distinct([self._robots[i] for i in ids.tolist()])
        for key in ("diameter", "step", "margin"):
            arr = np.zeros(N)
            arr[ids] = np.array([getattr(r, key) for r in u_robots])[r_of]
            infos[key], infos["_" + key] = arr, mask.copy()
        names = np.full(N, None, dtype=object)
        names[ids] = [self._scenarios[i].name for i in ids.tolist()]
        infos["scenario"], infos["_scenario"] = names, mask.copy()
        return infos
