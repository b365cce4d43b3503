"""``vo_gym/SceneLambda-v0``: λ chosen once per episode, from what the robot sees at its start.

The paper fixes a robot's λ offline, once for all scenes. This env asks whether a policy that sees the
scene can do better: each episode is one scene of ``VirtualObstacle-v0`` (a random or moving scene, a
BARN world, any scenario or set of them); the observation is what a real robot has at its start, its
configuration and its **first laser scan** (the lidar of :mod:`vo_gym.sim.sensing` at the start pose, as
``VirtualObstacle-v0`` gives it at reset) with the goal's distance and bearing; the agent answers with
one λ; the whole path is made with that λ, and the episode ends with the reward minus the path's
collision-aware failure score (:func:`vo_gym.core.algorithm2.failure_score`, the finite F of every
tuner).

Where the paths come from:

- **static scenes** (no moving obstacle): the core planner, :func:`vo_gym.core.planner.rollout_batch`
  (exact geometry, docs/model.md), every row of a step in one call, along the global path with
  ``guide="global-path"``;
- **moving scenes**: the pymunk world, ``VirtualObstacle-v0``'s native vector env with each robot's λ
  fixed for its episode (``moving_sensing``: the laser by default, so that the robot drives on the sensor
  whose first scan it was given, or exact sensing), every row stepped together until each has ended.

A scene is identified by a **scene seed** ``k``: it is the scene ``VirtualObstacle-v0`` plays after
``reset(seed=k)`` with the same configuration (drawn by
:meth:`vo_gym.sim.envs.config.VirtualObstacleConfig.draw_scenario` from the generator of ``k``). So the
held-out seeds of the adaptive evaluation are the same scenes here, and the moving paths are made by
resetting the pymunk env with the episodes' scene seeds. After ``reset(seed=s)`` the episode plays scene
``s``; every later reset draws its scene seed from the env's generator (seeded ``s``) in
:data:`SCENE_SEEDS`, a range far above every evaluation seed of :mod:`vo_gym.agents.rl.seeds`.

:class:`SceneLambdaVectorEnv` (the ``vector_entry_point``) behaves as N single envs seeded ``seed + i``;
:class:`SceneBatch` holds any list of scenes (seeds or given scenarios) with their first observations and
scores any λ on them at once (the evaluation's oracle grid, the tuner's predictions).

The configuration, :class:`SceneLambdaConfig`, lives here beside the envs: it builds the
:class:`~vo_gym.sim.envs.config.VirtualObstacleConfig` of the scenes (and validates through it) rather
than adding to that module.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding

from vo_gym.core.algorithm2 import acceptable, failure_score, penalised_fitness
from vo_gym.core.config import RobotConfig, check_real
from vo_gym.core.paper import DEFAULT_ROBOT
from vo_gym.core.planner import rollout_batch
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.envs.config import (
    EpisodeScoring,
    FrozenMapping,
    VirtualObstacleConfig,
    _set,
    check_reset_options,
    make_config,
)
from vo_gym.sim.envs.native import OneStepVectorEnv, lam_action, lam_grid
from vo_gym.sim.guide import DEFAULT_LOOKAHEAD, DEFAULT_SEARCH, path_for

__all__ = [
    "SceneLambdaConfig",
    "SceneLambdaEnv",
    "SceneLambdaVectorEnv",
    "SceneBatch",
    "SceneOutcome",
    "SCENE_SEEDS",
    "ROBOT_SCALE",
    "observe_scenes",
]

#: The scene seeds a reset draws (after the first of a seeded env): ``[2**32, 2**33)``, far above the
#: training, validation and held-out seeds of :mod:`vo_gym.agents.rl.seeds`, which they never meet.
SCENE_SEEDS: tuple[int, int] = (2**32, 2**33)

#: The robot's values in the observation are ``diameter / 1``, ``step / 0.5``, ``margin / 0.5`` (metres),
#: clipped to [0, 1]: LambdaTuning-v0's scale.
ROBOT_SCALE: tuple[float, float, float] = (1.0, 0.5, 0.5)

#: Moving robots stepped in one pymunk vector env at most (its path buffers grow with the longest path).
MOVING_CHUNK = 1024

_MOVING_SENSING = ("lidar", "exact")
#: The fields of SceneLambdaConfig that are VirtualObstacle-v0's, given to :attr:`SceneLambdaConfig.world`
#: as they are and read back from it, checked.
_WORLD_FIELDS = (
    "scenario", "diameter", "step", "margin", "n_obstacles", "field", "fitness", "planner", "lidar_range",
    "max_goal_distance", "guide", "lookahead", "lookahead_search",
)  # fmt: skip
_TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class SceneLambdaConfig(EpisodeScoring):
    """The configuration of ``vo_gym/SceneLambda-v0`` (:class:`SceneLambdaEnv` and its native vector env).

    The fields are the env's keyword arguments (see :class:`SceneLambdaEnv`); the scene's and the robot's
    are ``VirtualObstacle-v0``'s (:attr:`world`, the
    :class:`~vo_gym.sim.envs.config.VirtualObstacleConfig` that draws the scenes, senses the first scan and
    makes the moving paths), checked there. ``MAX_ROWS`` caps the (scene, λ) rows of one
    :meth:`SceneBatch.evaluate` call.
    """

    #: the (scene, λ) rows of one evaluation: time and memory (raise it to go beyond)
    MAX_ROWS: ClassVar[int] = 200_000

    scenario: Any = "random"
    diameter: float = DEFAULT_ROBOT.diameter
    step: float = DEFAULT_ROBOT.step
    margin: float = DEFAULT_ROBOT.margin
    n_obstacles: int = 10
    scenario_options: Mapping[str, Any] | None = None
    guide: str = "direct"
    lookahead: float = DEFAULT_LOOKAHEAD
    lookahead_search: float = DEFAULT_SEARCH
    lidar_beams: int = 90
    lidar_range: float | None = None
    max_goal_distance: float = 10.0
    moving_sensing: str = "lidar"

    # derived in __post_init__
    #: VirtualObstacle-v0's configuration of the scenes (its ``sensing`` is ``moving_sensing``; λ the action)
    world: VirtualObstacleConfig = dataclasses.field(init=False, repr=False, compare=False)
    #: the robot (diameter, step, margin)
    robot: RobotConfig = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        beams = check_real("lidar_beams", self.lidar_beams, positive=True, integer=True)
        if self.moving_sensing not in _MOVING_SENSING:
            raise ValueError(f"moving_sensing must be 'lidar' or 'exact', got {self.moving_sensing!r}")
        self._check_scoring()
        world = VirtualObstacleConfig(
            **{name: getattr(self, name) for name in _WORLD_FIELDS},
            scenario_options=self.scenario_options,
            sensing=self.moving_sensing,
            lidar_beams=int(beams),
        )
        _set(self, "world", world)
        _set(self, "robot", world.robot)
        for name in (*_WORLD_FIELDS, "lidar_beams"):
            _set(self, name, getattr(world, name))
        if self.scenario_options is not None:
            _set(self, "scenario_options", FrozenMapping(self.scenario_options))

    # -- spaces ----------------------------------------------------------------------------------------
    def observation_space(self) -> spaces.Box:
        """The robot (3), the first scan in the goal's frame (``lidar_beams``), the goal's distance and the
        bearing's rest (see :class:`SceneLambdaEnv`): ``Box`` of ``lidar_beams + 5`` float32."""
        n = 3 + self.lidar_beams + 2
        low = np.zeros(n, dtype=np.float32)
        low[-1] = -1.0
        return spaces.Box(low, np.ones(n, dtype=np.float32), dtype=np.float32)

    def action_space(self) -> spaces.Box:
        """λ: ``Box(0, 1, (1,), float32)``."""
        return spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)


# -- the scenes and their first observations -----------------------------------------------------------


class _Worlds:
    """VirtualObstacle-v0's native vector envs of a configuration, kept by size (a few at a time): the
    source of the scenes, their first scans and the moving paths."""

    KEPT = 6

    def __init__(self, world: VirtualObstacleConfig) -> None:
        self.world = world
        self._envs: OrderedDict[int, Any] = OrderedDict()

    def env(self, n: int) -> Any:
        from vo_gym.sim.envs.vector import VirtualObstacleVectorEnv

        env = self._envs.get(n)
        if env is None:
            env = VirtualObstacleVectorEnv(n, config=self.world)
            self._envs[n] = env
            while len(self._envs) > self.KEPT:
                self._envs.popitem(last=False)
        else:
            self._envs.move_to_end(n)
        return env

    def reset(self, seeds: Sequence[int], options: Mapping[str, Any] | None) -> tuple[np.ndarray, list]:
        """VirtualObstacle-v0's first observations ``(B, lidar_beams + 4)`` and scenarios of the scenes
        ``seeds`` (each ``reset(seed=k, options=options)``)."""
        env = self.env(len(seeds))
        obs, _ = env.reset(seed=[int(k) for k in seeds], options=None if options is None else dict(options))
        return obs, env.scenarios


def _robot_entries(robot: RobotConfig) -> np.ndarray:
    raw = np.array([robot.diameter, robot.step, robot.margin]) / np.array(ROBOT_SCALE)
    return np.clip(raw, 0.0, 1.0).astype(np.float32)


def goal_frame(
    scan: np.ndarray, scenarios: Sequence[Scenario]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The scans ``(B, n)`` (beam ``j`` at the world angle ``2 pi j / n``) turned to the goal's frame: each
    row rolled so that its first beam is the one whose axis is nearest the goal's direction from the start.
    Returns ``(rolled, shift, rest, distance)``: the rolled scans, each row's shift (``rolled[:, j] =
    scan[:, (j + shift) % n]``), the goal's bearing from the first beam's axis (radians, within half a
    beam) and the start-goal distance (metres)."""
    B, n = scan.shape
    start = np.array([sc.start for sc in scenarios], dtype=np.float64).reshape(B, 2)
    goal = np.array([sc.goal for sc in scenarios], dtype=np.float64).reshape(B, 2)
    dx, dy = goal[:, 0] - start[:, 0], goal[:, 1] - start[:, 1]
    theta = np.arctan2(dy, dx)
    width = _TWO_PI / n
    k = np.rint(theta / width)
    rest = theta - k * width
    shift = k.astype(np.int64) % n
    idx = (shift[:, None] + np.arange(n)[None, :]) % n
    rolled = np.take_along_axis(scan, idx, axis=1)
    return rolled, shift, rest, np.hypot(dx, dy)


def observe_scenes(config: SceneLambdaConfig, raw: np.ndarray, scenarios: Sequence[Scenario]) -> np.ndarray:
    """The observations ``(B, lidar_beams + 5)`` of scenes from VirtualObstacle-v0's first observations
    ``raw`` (``(B, lidar_beams + 4)``, whose first ``lidar_beams`` entries are the scan over the lidar's
    range) and the scenes' scenarios (see :class:`SceneLambdaEnv` for the entries)."""
    n = config.lidar_beams
    B = len(scenarios)
    out = np.empty((B, 3 + n + 2), dtype=np.float32)
    out[:, :3] = _robot_entries(config.robot)
    rolled, _, rest, dist = goal_frame(np.asarray(raw)[:, :n], scenarios)
    out[:, 3 : 3 + n] = rolled
    out[:, 3 + n] = np.minimum(dist, config.max_goal_distance) / config.max_goal_distance
    out[:, 4 + n] = np.clip(rest / (math.pi / n), -1.0, 1.0)
    return out


def _check_options(options: Any) -> dict[str, Any] | None:
    check_reset_options(options)
    return dict(options) if options else None


def _check_seed(seed: Any, what: str = "scene seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{what} must be a whole number >= 0, got {seed!r}")
    return int(seed)


# -- outcomes ------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SceneOutcome:
    """The paths of (scene, λ) rows: arrays of one shape (``(B,)`` or ``(B, K)``).

    Attributes:
        lam: λ of the row (clipped to [0, 1]).
        score: the path's failure score (:func:`vo_gym.core.algorithm2.failure_score`); the reward is
            ``-score``.
        fitness: the paper's F (``inf`` when the goal is not reached).
        reached, collided, stuck: the path reached the goal, overlapped (static) or touched (moving) an
            obstacle or a wall, ended on a zero force.
        success: reached, and (collision-aware) without a collision.
        steps: the path's steps; remaining: metres from its end to the goal; min_clearance: the smallest
            distance between the robot's and an obstacle's surfaces along it (metres).
        moving: the row's path was made in the pymunk world (moving obstacles).
        paths: a tuple of ``(x, y)`` points per row (flattened, row-major), when asked for.
    """

    lam: np.ndarray
    score: np.ndarray
    fitness: np.ndarray
    reached: np.ndarray
    collided: np.ndarray
    stuck: np.ndarray
    success: np.ndarray
    steps: np.ndarray
    remaining: np.ndarray
    min_clearance: np.ndarray
    moving: np.ndarray
    paths: tuple | None = None

    _ARRAYS: ClassVar[tuple[str, ...]] = (
        "lam", "score", "fitness", "reached", "collided", "stuck", "success", "steps", "remaining",
        "min_clearance", "moving",
    )  # fmt: skip

    def reshape(self, *shape: int) -> SceneOutcome:
        return dataclasses.replace(self, **{k: getattr(self, k).reshape(*shape) for k in self._ARRAYS})

    @property
    def penalised(self) -> np.ndarray:
        """The reward is not ``-F``: a failure, or an F above the failure penalty."""
        return ~self.success | (self.score != self.fitness)


def _empty(B: int) -> dict[str, np.ndarray]:
    return {
        "lam": np.zeros(B), "score": np.zeros(B), "fitness": np.full(B, np.inf),
        "reached": np.zeros(B, bool), "collided": np.zeros(B, bool), "stuck": np.zeros(B, bool),
        "success": np.zeros(B, bool), "steps": np.zeros(B, np.int64), "remaining": np.zeros(B),
        "min_clearance": np.full(B, np.inf), "moving": np.zeros(B, bool),
    }  # fmt: skip


def _roll_static(
    cfg: SceneLambdaConfig, rows: np.ndarray, scs: list, lam: np.ndarray, record: bool, out, paths
):
    robot = cfg.robot
    guide = [path_for(sc, robot) for sc in scs] if cfg.guide == "global-path" else None
    res = rollout_batch(
        scs, robot, lam, field=cfg.field, fitness=cfg.fitness, planner=cfg.planner, record_paths=record,
        guide=guide, lookahead=cfg.lookahead, search=cfg.lookahead_search,
    )  # fmt: skip
    out["score"][rows] = penalised_fitness(res, cfg.failure_penalty, cfg.collisions)
    out["success"][rows] = acceptable(res, cfg.collisions)
    out["fitness"][rows] = res.fitness
    out["reached"][rows], out["collided"][rows], out["stuck"][rows] = res.reached, res.collided, res.stuck
    out["steps"][rows] = res.steps
    out["remaining"][rows] = np.hypot(res.end[:, 0] - res.goal[:, 0], res.end[:, 1] - res.goal[:, 1])
    out["min_clearance"][rows] = res.min_clearance
    if record:
        for j, i in enumerate(rows.tolist()):
            paths[i] = tuple(map(tuple, res.path(j).tolist()))


def _roll_moving(
    cfg: SceneLambdaConfig, worlds: _Worlds, rows: np.ndarray, seeds, scs, options, lam, record, out, paths
):
    """The pymunk world's paths of the moving rows (one group of reset options), stepped together."""
    n = rows.size
    _, got = worlds.reset(seeds, options)
    for sc, want in zip(got, scs):
        if sc is not want and sc != want:  # the scene seed reproduces the scene: a broken promise otherwise
            raise RuntimeError(f"scene {want.name!r} was not reproduced by its scene seed")
    env = worlds.env(n)
    actions = lam.reshape(n, 1).astype(np.float64)
    ended = np.zeros(n, dtype=bool)
    reached, collided, stuck = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    fitness, steps = np.full(n, np.inf), np.zeros(n, np.int64)
    remaining, min_safe = np.zeros(n), np.full(n, np.inf)
    while not ended.all():
        _, _, term, trunc, info = env.step(actions)
        new = (term | trunc) & ~ended
        if new.any():
            reached[new], collided[new], stuck[new] = (
                info["reached"][new],
                info["collided"][new],
                info["stuck"][new],
            )
            fitness[new], steps[new] = info["fitness"][new], info["steps"][new]
            remaining[new], min_safe[new] = info["distance_to_goal"][new], info["min_safe"][new]
            if record:
                for j in np.flatnonzero(new).tolist():
                    paths[int(rows[j])] = tuple(info["path"][j])
            ended |= new
    robot = cfg.robot
    clearance = min_safe + robot.margin
    dist = np.array([sc.distance for sc in scs])
    out["score"][rows] = failure_score(
        fitness,
        reached,
        collided,
        remaining,
        dist,
        clearance,
        robot.radius,
        cfg.failure_penalty,
        cfg.collisions,
    )
    out["success"][rows] = reached if cfg.collisions == "allow" else reached & ~collided
    out["fitness"][rows] = fitness
    out["reached"][rows], out["collided"][rows], out["stuck"][rows] = reached, collided, stuck
    out["steps"][rows], out["remaining"][rows], out["min_clearance"][rows] = steps, remaining, clearance


def roll_scenes(
    cfg: SceneLambdaConfig,
    worlds: _Worlds,
    scenarios: Sequence[Scenario],
    seeds: Sequence[int],
    options: Sequence[Mapping[str, Any] | None],
    lam: np.ndarray,
    record: bool = False,
) -> SceneOutcome:
    """The paths of rows ``(scenarios[i], lam[i])``: the static ones in one core-planner call, the moving
    ones in the pymunk world (reset with ``seeds[i]`` and ``options[i]``, which reproduce the scene),
    grouped by their reset options and stepped together."""
    B = len(scenarios)
    if B > cfg.MAX_ROWS:
        raise ValueError(
            f"{B:,} (scene, lam) rows in one call, more than SceneLambdaConfig.MAX_ROWS = {cfg.MAX_ROWS:,}: "
            "evaluate fewer at a time, or raise the cap"
        )
    lam = np.clip(np.asarray(lam, dtype=np.float64).reshape(B), 0.0, 1.0)
    out = _empty(B)
    out["lam"][:] = lam
    paths: list[Any] = [None] * B if record else []
    moving = np.array([not sc.is_static for sc in scenarios], dtype=bool)
    out["moving"][:] = moving
    static = np.flatnonzero(~moving)
    if static.size:
        _roll_static(cfg, static, [scenarios[i] for i in static], lam[static], record, out, paths)
    if moving.any():
        groups: dict[int, list[int]] = {}
        for i in np.flatnonzero(moving).tolist():
            groups.setdefault(id(options[i]), []).append(i)
        for ids in groups.values():
            for c in range(0, len(ids), MOVING_CHUNK):
                rows = np.array(ids[c : c + MOVING_CHUNK], dtype=np.intp)
                _roll_moving(
                    cfg, worlds, rows, [seeds[i] for i in rows], [scenarios[i] for i in rows],
                    options[int(rows[0])], lam[rows], record, out, paths,
                )  # fmt: skip
    return SceneOutcome(**out, paths=tuple(paths) if record else None)


class SceneBatch:
    """Scenes of a configuration with their first observations; :meth:`evaluate` scores any λ on them.

    Use :meth:`from_seeds` (scene seeds: the scenes of ``VirtualObstacle-v0``'s ``reset(seed=k)``, with
    reset ``options`` for all) or :meth:`from_scenarios` (given scenarios: names such as ``barn:17``, files,
    ``Scenario`` objects). ``obs`` are the observations an env gives at the reset of each scene.
    """

    def __init__(
        self,
        config: SceneLambdaConfig,
        seeds: Sequence[int],
        options: Sequence[Mapping[str, Any] | None],
        *,
        worlds: _Worlds | None = None,
    ) -> None:
        self.config = config
        self._worlds = worlds or _Worlds(config.world)
        self.seeds = [_check_seed(k) for k in seeds]
        if not self.seeds:
            raise ValueError("a scene batch needs at least one scene, got none")
        self.options = list(options)
        obs = np.empty((len(self.seeds), config.observation_space().shape[0]), dtype=np.float32)
        scs: list[Scenario | None] = [None] * len(self.seeds)
        groups: dict[int, list[int]] = {}
        for i, opt in enumerate(self.options):
            groups.setdefault(id(opt), []).append(i)
        for ids in groups.values():
            raw, got = self._worlds.reset([self.seeds[i] for i in ids], self.options[ids[0]])
            obs[ids] = observe_scenes(config, raw, got)
            for i, sc in zip(ids, got):
                scs[i] = sc
        self.obs = obs
        self.scenarios: list[Scenario] = scs  # type: ignore[assignment]

    @classmethod
    def from_seeds(
        cls, config: SceneLambdaConfig, seeds: Sequence[int], options: Mapping[str, Any] | None = None
    ) -> SceneBatch:
        opts = _check_options(options)
        return cls(config, list(seeds), [opts] * len(seeds))

    @classmethod
    def from_scenarios(cls, config: SceneLambdaConfig, scenarios: Sequence[Any]) -> SceneBatch:
        items = list(scenarios)
        if not items:
            raise ValueError("scenarios must hold at least one scenario, got none")
        return cls(config, [0] * len(items), [{"scenario": s} for s in items])

    def __len__(self) -> int:
        return len(self.seeds)

    def evaluate(self, lams: Any, *, record_paths: bool = False) -> SceneOutcome:
        """The paths of λ on every scene: ``lams`` of shape ``(B,)`` (one per scene) or ``(B, K)`` (K per
        scene, the outcome's shape); clipped to [0, 1]."""
        arr, rows = lam_grid(lams, len(self))
        res = roll_scenes(
            self.config, self._worlds, [self.scenarios[i] for i in rows], [self.seeds[i] for i in rows],
            [self.options[i] for i in rows], arr.reshape(-1), record_paths,
        )  # fmt: skip
        return res if arr.ndim == 1 else res.reshape(*arr.shape)


# -- the envs -------------------------------------------------------------------------------------------


class SceneLambdaEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    One decision per episode: λ for a scene, from what the robot sees at its start. At reset the env takes
    a scene of ``VirtualObstacle-v0`` (``scenario``: ``random``, ``moving``, ``barn-train``, ``barn:17``, a
    file, a list; see docs/env.md) and observes the robot's configuration and its first laser scan there.
    The agent answers with λ; the whole path is made with it (static scenes: the core planner; moving
    ones: the pymunk world, see the module's docstring) and the episode ends with ``-score``, minus the
    path's collision-aware failure score.

    ## Action Space

    ``Box(0, 1, (1,), float32)``: λ, clipped to [0, 1]; NaN or infinity raises ``ValueError``. RL runs use
    ``vo_gym.sim.wrappers.RescaleLambda`` (actions in [-1, 1]).

    ## Observation Space

    ``Box`` of ``lidar_beams + 5`` float32 (95 by default):

    | index | observation | range |
    | --- | --- | --- |
    | 0, 1, 2 | diameter / 1 m, step / 0.5 m, margin / 0.5 m | [0, 1] (clipped) |
    | 3 .. 2 + n | the first scan in the goal's frame (below), ranges / ``lidar_range`` | [0, 1] (1: none) |
    | 3 + n | start-goal distance / ``max_goal_distance`` | [0, 1] (clipped) |
    | 4 + n | the goal's bearing from that beam's axis, over half a beam (``pi / n``) | [-1, 1] |

    Entry ``3 + j`` is the lidar's beam ``(j + shift) % n`` (``n = lidar_beams``, beam ``k`` at the world
    angle ``2 pi k / n``), ``shift`` the beam whose axis is nearest the goal's direction from the start. The
    scan is ``VirtualObstacle-v0``'s own first observation (its lidar at the start, walls included),
    the same numbers turned so that the goal lies ahead: a scene turned by whole beams observes the same.
    Nothing else of the scene is observed (no obstacle beyond the laser's range, no map). The goal's
    distance and direction are what any navigation task gives the robot.

    ## Rewards

    ``-failure_score`` of the path: ``-F`` for a path that reaches the goal without a collision (unless F
    exceeds ``failure_penalty``), and for a failure ``-failure_penalty * (1 + min(max(r / D, c / R_r), 1))``
    (:func:`vo_gym.core.algorithm2.failure_score`, LambdaTuning-v0's reward); ``collision_blind=True``
    counts a colliding path that arrives with its F. Always finite, in ``[-2 * failure_penalty, 0]``.

    ## Starting State and Seeding

    ``reset(seed=s)`` plays scene ``s`` (``VirtualObstacle-v0``'s scene after ``reset(seed=s)``); each later
    reset draws its scene seed from the env's generator, in :data:`SCENE_SEEDS`. ``reset(options=
    {"scenario": ...})`` plays that scenario (or set) for one episode.

    ## Episode End

    Every episode ends after its one step (``terminated=True``). A further step needs a reset
    (``ResetNeeded``); :meth:`evaluate` scores many λ on the current scene.

    ## Info

    At reset: ``scene_seed``, ``scenario`` (its name), ``moving``. After the step, also ``lam``,
    ``fitness`` (F, ``inf`` when not reached), ``reached``, ``collided``, ``stuck``, ``success``, ``steps``,
    ``remaining``, ``min_clearance``, ``penalised`` and, with ``record_path``, ``path`` (a tuple of
    ``(x, y)``).

    ## Arguments

    The fields of :class:`SceneLambdaConfig` (``gym.make(id, **kwargs)`` or ``config=``): ``scenario``
    (``"random"``), ``diameter``, ``step``, ``margin`` (the paper's first robot), ``n_obstacles``,
    ``scenario_options``, ``guide`` / ``lookahead`` / ``lookahead_search`` (the global-path mode, on static
    scenes), ``lidar_beams`` (90), ``lidar_range``, ``max_goal_distance`` (10 m), ``moving_sensing``
    (``"lidar"`` or ``"exact"``), ``failure_penalty`` (1000), ``collision_blind``, ``fitness``, ``field``,
    ``planner``, ``record_path``. ``render_mode`` must be None.

    ## Version History

    * v0: Initial version.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        *,
        config: SceneLambdaConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError(
                f"render_mode must be None (SceneLambda-v0 does not render), got {render_mode!r}"
            )
        self.render_mode = None
        self.config = make_config(
            SceneLambdaConfig, self.default_config(), config, kwargs, type(self).__name__
        )
        self.observation_space = self.config.observation_space()
        self.action_space = self.config.action_space()
        self._worlds = _Worlds(self.config.world)
        self._batch: SceneBatch | None = None
        self._done = True
        self.outcome: SceneOutcome | None = None

    @classmethod
    def default_config(cls) -> SceneLambdaConfig:
        """The configuration an env starts from: random scenes, the paper's first robot."""
        return SceneLambdaConfig()

    @property
    def robot(self) -> RobotConfig:
        return self.config.robot

    @property
    def scenario(self) -> Scenario | None:
        """The current episode's scenario."""
        return None if self._batch is None else self._batch.scenarios[0]

    @property
    def scene_seed(self) -> int | None:
        return None if self._batch is None else self._batch.seeds[0]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._batch, self._done, self.outcome = None, True, None
        super().reset(seed=seed)
        opts = _check_options(options)
        k = int(seed) if seed is not None else int(self.np_random.integers(*SCENE_SEEDS))
        self._batch = SceneBatch(self.config, [k], [opts], worlds=self._worlds)
        self._done = False
        return self._batch.obs[0].copy(), self._reset_info()

    def _reset_info(self) -> dict[str, Any]:
        b = self._batch
        assert b is not None
        return {
            "scene_seed": b.seeds[0],
            "scenario": b.scenarios[0].name,
            "moving": not b.scenarios[0].is_static,
        }

    def step(self, action: Any):
        if self._batch is None:
            raise ResetNeeded("call reset() before step()")
        if self._done:
            raise ResetNeeded(
                "the episode has ended (SceneLambda-v0 episodes are one step): call reset() before step(), "
                "or evaluate() to score several lam on one scene"
            )
        lam = lam_action(action)
        res = self._batch.evaluate(np.array([lam]), record_paths=self.config.record_path)
        self._done, self.outcome = True, res
        info = {**self._reset_info(), **_step_info(res, 0)}
        if self.config.record_path:
            info["path"] = res.paths[0]
        return self._batch.obs[0].copy(), float(-res.score[0]), True, False, info

    def evaluate(self, lams: Any, *, record_paths: bool = False) -> tuple[np.ndarray, SceneOutcome]:
        """Rewards ``(K,)`` of many λ on the current scene at once, and their :class:`SceneOutcome`; the
        episode goes on."""
        if self._batch is None:
            raise ResetNeeded("call reset() before evaluate()")
        arr = np.asarray(lams, dtype=np.float64).reshape(1, -1)
        res = self._batch.evaluate(arr, record_paths=record_paths).reshape(-1)
        return -res.score, res


#: The info entries of a step (besides the reset's), their types as the single env gives them.
_STEP_INFO: tuple[tuple[str, type], ...] = (
    ("lam", float), ("fitness", float), ("reached", bool), ("collided", bool), ("stuck", bool),
    ("success", bool), ("steps", int), ("remaining", float), ("min_clearance", float), ("penalised", bool),
)  # fmt: skip


def _step_info(res: SceneOutcome, j: int) -> dict[str, Any]:
    pen = res.penalised
    values = {k: getattr(res, k) for k, _ in _STEP_INFO if k != "penalised"}
    out = {k: kind(values[k][j]) for k, kind in _STEP_INFO if k != "penalised"}
    out["penalised"] = bool(pen[j])
    return out


class SceneLambdaVectorEnv(OneStepVectorEnv):
    """``num_envs`` SceneLambda envs whose episodes are rolled out together.

    ``gym.make_vec("vo_gym/SceneLambda-v0", num_envs=N, vectorization_mode="vector_entry_point", **kwargs)``
    returns it. It behaves as N :class:`SceneLambdaEnv` made with the same ``kwargs`` and seeded ``seed + i``
    in a ``gymnasium.vector.SyncVectorEnv`` (the same spaces, observations, rewards, infos with their
    ``_key`` masks, autoreset; tested): the scenes of a reset are sensed in one reset of VirtualObstacle-v0's
    native vector env, and a step makes every path at once (the static scenes' in one core-planner call, the
    moving ones' in one pymunk vector env). ``autoreset_mode="SameStep"`` (what the SB3 adapter uses) rolls
    out at every step; :meth:`evaluate` scores several λ on every env's scene without ending the episodes.
    """

    def _setup(self) -> None:
        self._start(self.config.observation_space(), self.config.action_space())
        N = self.num_envs
        self._worlds = _Worlds(self.config.world)
        self._seeds: list[int] = [0] * N  # each env's scene seed
        self._options: list[dict[str, Any] | None] = [None] * N

    @classmethod
    def default_config(cls) -> SceneLambdaConfig:
        return SceneLambdaConfig()

    @property
    def scene_seeds(self) -> list[int]:
        return list(self._seeds)

    def _reset_options(self, options: dict[str, Any], seeds: Sequence[int | None]) -> dict[str, Any] | None:
        opts = _check_options(options)
        for s in seeds:
            if s is not None:
                _check_seed(s, "seed")
        return opts

    def _reset_rows(self, ids: np.ndarray, seeds: Sequence[int | None], opts: dict[str, Any] | None) -> None:
        """New episodes for the envs ``ids``: each one's scene seed (its seed, or drawn from its generator),
        their scenes sensed in one reset of the pymunk vector env."""
        if ids.size == 0:
            return
        ks = []
        for i, s in zip(ids.tolist(), seeds):
            if s is not None:
                self._rngs[i], _ = seeding.np_random(int(s))
                ks.append(int(s))
            else:
                if self._rngs[i] is None:
                    self._rngs[i], _ = seeding.np_random()
                ks.append(int(self._rngs[i].integers(*SCENE_SEEDS)))
        batch = SceneBatch(self.config, ks, [opts] * len(ks), worlds=self._worlds)
        self._obs[ids] = batch.obs
        for j, i in enumerate(ids.tolist()):
            self._seeds[i], self._options[i], self._scenarios[i] = ks[j], opts, batch.scenarios[j]

    def evaluate(self, lams: Any, *, record_paths: bool = False) -> tuple[np.ndarray, SceneOutcome]:
        """Rewards of several λ on each env's current scene, ``lams`` of shape ``(num_envs,)`` or
        ``(num_envs, K)``, and their :class:`SceneOutcome` (of the same shape); nothing is reset or ended."""
        arr, rows = self._evaluation(lams)
        res = self._roll(rows, arr.reshape(-1), record_paths)
        return -res.score.reshape(arr.shape), res.reshape(*arr.shape)

    # -- internals ---------------------------------------------------------------------------------
    def _roll(self, rows: np.ndarray, lam: np.ndarray, record: bool) -> SceneOutcome:
        return roll_scenes(
            self.config, self._worlds, [self._scenarios[i] for i in rows], [self._seeds[i] for i in rows],
            [self._options[i] for i in rows], lam, record,
        )  # fmt: skip

    def _play(self, ids: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        res = self._roll(ids, lam, self.config.record_path)
        return -res.score, self._step_infos(res, ids)

    def _reset_infos(self, ids: np.ndarray) -> dict[str, Any]:
        N = self.num_envs
        mask = np.zeros(N, dtype=bool)
        mask[ids] = True
        seed = np.zeros(N, dtype=np.int64)
        seed[ids] = [self._seeds[i] for i in ids.tolist()]
        names = np.full(N, None, dtype=object)
        names[ids] = [self._scenarios[i].name for i in ids.tolist()]
        moving = np.zeros(N, dtype=bool)
        moving[ids] = [not self._scenarios[i].is_static for i in ids.tolist()]
        return {
            "scene_seed": seed, "_scene_seed": mask.copy(), "scenario": names, "_scenario": mask.copy(),
            "moving": moving, "_moving": mask.copy(),
        }  # fmt: skip

    def _step_infos(self, res: SceneOutcome, ids: np.ndarray) -> dict[str, Any]:
        N = self.num_envs
        mask = np.zeros(N, dtype=bool)
        mask[ids] = True
        infos = self._reset_infos(ids)
        pen = res.penalised
        for key, kind in _STEP_INFO:
            arr = np.zeros(N, dtype=kind)
            arr[ids] = pen if key == "penalised" else getattr(res, key)
            infos[key], infos["_" + key] = arr, mask.copy()
        if res.paths is not None:
            path = np.full(N, None, dtype=object)
            for j, i in enumerate(ids.tolist()):
                path[i] = res.paths[j]
            infos["path"], infos["_path"] = path, mask.copy()
        return infos
