"""The tuning objective: controller parameters -> the paper's fitness over a set of scenarios.

An :class:`Objective` fixes everything a tuner must not change (the scenarios, the robot, the fitness
weights, the planner's budget, the mode: straight to the goal or along a global path) and names the
parameters it may change, each with its bounds (:class:`Param`). :meth:`Objective.evaluate` scores a whole
batch of candidates (a tuner's generation) on every scenario in one call of the batched core planner
(:func:`vo_gym.core.planner.rollout_batch`: one row per candidate and scenario, each row with its own lam,
gains and lookahead), so that a set of hundreds of worlds (``barn-train``) costs one call per generation,
never one per world. Batches beyond :data:`MAX_ROWS_PER_CALL` rows run in several calls.

Scenario sets. ``scenarios`` takes what :func:`vo_gym.core.scenarios.scenario_set` takes: names
(``paper-a3``, ``barn:17``, ``map:depot``), the sets ``barn-train`` and ``barn-test``, files, scenarios;
:func:`build_scenarios` adds random scenarios and seeded start-goal pairs on maps (``pairs``).

Along a global path. With ``guide="plan"`` every scenario is rolled out along its global path
(:func:`vo_gym.core.global_path.plan_global_path` for the robot's radius and margin, planned once per
scenario and robot), the field's goal a point ``lookahead`` metres ahead on it (docs/model.md, "Along a
global path"); ``lookahead`` may then be a tuned parameter.

Failure and aggregation. A path that does not reach the goal has ``F = +inf`` (docs/model.md). Tuners
need finite values, so each scenario's score is :func:`vo_gym.core.algorithm2.penalised_fitness`
(the same score as the ``LambdaTuning-v0`` env's reward): ``F`` when reached (capped at ``penalty``,
default :data:`DEFAULT_PENALTY`), and ``penalty * (1 + min(r / D, 1))`` when not, ``r`` the final
distance to the goal and ``D`` the start-goal distance, so that a failure is worse than any arrival
but a near miss is better than a far one. The candidate's ``score`` is the ``mean`` or the ``worst``
(maximum) of these over the scenarios. With every scenario reached (and F below the penalty), the
score is exactly the mean (or worst) paper fitness. The raw aggregate, which is ``+inf`` as soon as
one scenario fails, is kept beside it as ``fitness``, and ``success`` says on which fraction of the
scenarios the path succeeded.

Collisions. By default (``collisions="fail"``) a path that overlaps an obstacle (the planner's
``collided``) is a failure too, scored as above with its collision depth (see
:func:`~vo_gym.core.algorithm2.penalised_fitness`), so that no tuner returns a lam whose path runs
through an obstacle. ``collisions="allow"`` is the paper's collision-blind objective: F alone. The
paper's F (``fitness``) is the same either way.

Also here: :func:`lambda_report`, the measurements behind ``vo-gym check-lambda``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import warnings
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.core.algorithm2 import (
    DEFAULT_FAILURE_PENALTY,
    acceptable,
    check_collisions,
    lambda_grid,
    penalised_fitness,
)
from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.generators import random_scenarios
from vo_gym.core.paper import TEST_SCENARIO
from vo_gym.core.planner import DEFAULT_LOOKAHEAD, DEFAULT_SEARCH, BatchResult, rollout_batch
from vo_gym.core.scenarios import MAX_SET_SIZE, SCENARIO_SETS, Scenario, get_scenario, scenario_set

__all__ = [
    "Param",
    "PARAMETERS",
    "DEFAULT_PENALTY",
    "AGGREGATES",
    "GUIDES",
    "MAX_ROWS_PER_CALL",
    "MAX_PAIRS",
    "describe_scenario",
    "parse_params",
    "parse_bounds",
    "make_robot",
    "build_scenarios",
    "Objective",
    "Evaluations",
    "lambda_report",
    "check_start_clear",
]

#: Score of a scenario on which the goal is not reached (the same default as ``LambdaTuning-v0``).
DEFAULT_PENALTY: float = DEFAULT_FAILURE_PENALTY

#: How scores over several scenarios are combined.
AGGREGATES = ("mean", "worst")

#: The modes of an objective: ``None``, straight to the goal (the paper's), or ``"plan"``, along each
#: scenario's global path.
GUIDES = (None, "plan")

#: The most rows (candidates x scenarios) of one planner call of :meth:`Objective.evaluate`; a larger
#: batch runs in several calls of at most this many rows (whole candidates each).
MAX_ROWS_PER_CALL: int = 65_536

#: The most start-goal pairs :func:`build_scenarios` draws on one map.
MAX_PAIRS: int = 10_000


@dataclass(frozen=True)
class Param:
    """A tunable controller parameter with its search bounds.

    Attributes:
        name: ``lam`` (the robot size factor), ``eta`` (repulsive gain), ``rho0`` (influence
            distance, metres) or ``lookahead`` (the distance of the field's goal ahead on the global
            path, metres; for an objective along a global path only).
        low, high: the bounds, ``low < high``.
        log: search on a logarithmic scale (needs ``low > 0``).
        x0: the starting point (CMA-ES) and the value of a one-point grid axis; inside the bounds.
    """

    name: str
    low: float
    high: float
    log: bool = False
    x0: float | None = None

    def __post_init__(self) -> None:
        if self.name not in _SPECS:
            raise ValueError(f"unknown parameter {self.name!r}; expected one of {', '.join(_SPECS)}")
        lo = check_real(f"{self.name} low bound", self.low)
        hi = check_real(f"{self.name} high bound", self.high)
        if not lo < hi:
            raise ValueError(f"bounds of {self.name} must have low < high, got low={lo} and high={hi}")
        spec_lo = _SPECS[self.name]["min"]
        if lo < spec_lo or (lo == spec_lo and _SPECS[self.name]["open"]):
            what = ">" if _SPECS[self.name]["open"] else ">="
            raise ValueError(f"the low bound of {self.name} must be {what} {spec_lo}, got {lo}")
        if self.log and lo <= 0:
            raise ValueError(f"a log-scale parameter needs low > 0, got {self.name} low={lo}")
        x0 = _SPECS[self.name]["x0"] if self.x0 is None else check_real(f"{self.name} x0", self.x0)
        x0 = min(max(x0, lo), hi)
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)
        object.__setattr__(self, "x0", float(x0))

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Map values in ``[low, high]`` to ``[0, 1]`` (logarithmically when ``log``)."""
        x = np.asarray(x, dtype=np.float64)
        if self.log:
            return (np.log(x) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (x - self.low) / (self.high - self.low)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map ``[0, 1]`` back to ``[low, high]`` (values outside are clipped)."""
        u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
        if self.log:
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "low": self.low, "high": self.high, "log": self.log, "x0": self.x0}


# What may be tuned. zeta is not offered: the step direction depends on the field only through
# eta / zeta (F = zeta (q_g - q_r) + eta (sum f_i + f_vo / lam^3) up to the positive factor that the
# normalisation removes), so tuning eta covers it.
_SPECS: dict[str, dict[str, Any]] = {
    "lam": {"low": 0.0, "high": 1.0, "log": False, "x0": 0.5, "min": 0.0, "open": False},
    "eta": {"low": 0.1, "high": 10.0, "log": True, "x0": 1.0, "min": 0.0, "open": True},
    "rho0": {"low": 0.5, "high": 4.0, "log": False, "x0": 2.0, "min": 0.0, "open": True},
    "lookahead": {"low": 0.1, "high": 2.0, "log": False, "x0": DEFAULT_LOOKAHEAD, "min": 0.0, "open": True},
}

#: The tunable parameters with their default bounds: lam in [0, 1] (the paper's range), eta in
#: [0.1, 10] on a log scale, rho0 in [0.5, 4] m, lookahead in [0.1, 2] m (along a global path).
PARAMETERS: dict[str, Param] = {
    k: Param(k, v["low"], v["high"], v["log"], v["x0"]) for k, v in _SPECS.items()
}


def parse_bounds(items: Iterable[str] | None) -> dict[str, tuple[float, float]]:
    """Parse ``NAME=LOW:HIGH`` strings (``--bounds lam=0:1.5``) into ``{name: (low, high)}``."""
    out: dict[str, tuple[float, float]] = {}
    for item in items or ():
        name, sep, rng = str(item).partition("=")
        lo, sep2, hi = rng.partition(":")
        name = name.strip()
        if not sep or not sep2 or not name:
            raise ValueError(f"--bounds expects NAME=LOW:HIGH (e.g. lam=0:1), got {item!r}")
        if name not in _SPECS:
            raise ValueError(f"--bounds: unknown parameter {name!r}; expected one of {', '.join(_SPECS)}")
        try:
            out[name] = (float(lo), float(hi))
        except ValueError:
            raise ValueError(f"--bounds {item!r}: LOW and HIGH must be numbers") from None
    return out


def parse_params(
    spec: str | Sequence[str] | Sequence[Param] | None = "lam",
    bounds: dict[str, tuple[float, float]] | None = None,
) -> tuple[Param, ...]:
    """The parameters to tune, from ``"lam,eta,rho0,lookahead"`` (or a list of names or :class:`Param`).

    ``lam`` must be among them; names may not repeat; ``bounds`` overrides default bounds.
    """
    bounds = dict(bounds or {})
    if spec is None:
        spec = "lam"
    if isinstance(spec, str):
        names: list[Any] = [s.strip() for s in spec.split(",")]
    else:
        names = list(spec)
    if not names or any(n == "" for n in names):
        raise ValueError(
            f"params must be a comma-separated list of {', '.join(_SPECS)} (e.g. lam,eta,rho0), got {spec!r}"
        )
    params: list[Param] = []
    for n in names:
        if isinstance(n, Param):
            params.append(n)
            continue
        if n not in _SPECS:
            raise ValueError(
                f"unknown parameter {n!r} in params {spec!r}; expected some of {', '.join(_SPECS)}"
            )
        base = PARAMETERS[n]
        lo, hi = bounds.pop(n, (base.low, base.high))
        params.append(Param(n, lo, hi, base.log, base.x0))
    got = [p.name for p in params]
    if len(set(got)) != len(got):
        raise ValueError(f"params must not repeat a name, got {got}")
    if "lam" not in got:
        raise ValueError(f"params must include lam (the robot size factor), got {got}")
    if bounds:
        raise ValueError(f"--bounds given for {sorted(bounds)}, which are not among the tuned params {got}")
    # lam first: the order of columns in every candidate array
    params.sort(key=lambda p: list(_SPECS).index(p.name))
    return tuple(params)


def make_robot(diameter: float, step: float, margin: float, *, warn: bool = True) -> RobotConfig:
    """A :class:`RobotConfig`; its :class:`StepSizeWarning` is re-issued (``warn``) or silenced."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = RobotConfig(diameter=diameter, step=step, margin=margin)
    if warn:
        for w in caught:
            warnings.warn(str(w.message), w.category, stacklevel=2)
    return robot


def _is_map(spec: Any) -> bool:
    """Whether ``spec`` names a map (``map:NAME`` or a map_server ``.yaml`` file)."""
    if isinstance(spec, str) and spec.startswith("map:"):
        return True
    return isinstance(spec, (str, Path)) and Path(spec).suffix.lower() in (".yaml", ".yml")


def _map_of(spec: str | Path) -> str | Path:
    return spec[len("map:") :] if isinstance(spec, str) and spec.startswith("map:") else spec


def build_scenarios(
    scenarios: Sequence[str | Scenario] | str | Scenario | None = None,
    *,
    n_random: int = 0,
    seed: int = 0,
    n_obstacles: int = 10,
    pairs: int | None = None,
    pair_seed: int = 0,
    min_clearance: float = 0.3,
    start: Any = None,
    goal: Any = None,
) -> tuple[Scenario, ...]:
    """The scenario set of an objective: named/file scenarios, scenario sets, and ``n_random`` random ones.

    ``scenarios``: names, files or scenarios (:func:`vo_gym.core.scenarios.get_scenario`) and the sets
    ``barn-train`` and ``barn-test`` (:func:`~vo_gym.core.scenarios.scenario_set`), in order. A map
    (``map:depot`` or a map_server ``.yaml`` file) gives, with ``pairs = N``, N scenarios: the start-goal
    pairs drawn from the seeds ``pair_seed, ..., pair_seed + N - 1`` (:func:`vo_gym.core.maps.map_scenario`
    with ``min_clearance``; named ``map:depot#<seed>``), and with ``start`` and ``goal`` (metres) the
    scenario between them; otherwise the pair of seed 0. Random scenarios come from
    :func:`vo_gym.core.generators.random_scenarios` (``seed``, ``n_obstacles`` circles of radius 0.1 to
    0.4 m in a 6 m square). Without any, the set is ``paper-a3``.
    """
    if scenarios is None:
        names: list[str | Scenario] = []
    elif isinstance(scenarios, (str, Path, Scenario)):
        names = [scenarios]  # type: ignore[list-item]
    else:
        names = list(scenarios)
    maps = [s for s in names if not isinstance(s, Scenario) and _is_map(s)]
    if pairs is not None:
        n_pairs = int(check_real("pairs", pairs, positive=True, integer=True))
        if n_pairs > MAX_PAIRS:
            raise ValueError(
                f"pairs must be at most MAX_PAIRS = {MAX_PAIRS} start-goal pairs a map, got {pairs}"
            )
        pair_seed = int(check_real("pair_seed", pair_seed, nonnegative=True, integer=True))
        if start is not None or goal is not None:
            raise ValueError("pairs draws the starts and goals: give pairs, or a start and a goal, not both")
    if (pairs is not None or start is not None or goal is not None) and not maps:
        what = "pairs" if pairs is not None else "start and goal"
        raise ValueError(
            f"{what} apply to a map scenario (map:NAME or a map_server .yaml file), got the scenarios "
            f"{[str(s) if not isinstance(s, Scenario) else s.name for s in names]}"
        )
    if (start is None) != (goal is None):
        raise ValueError(f"start and goal must be given together, got start={start!r} and goal={goal!r}")
    out: list[Scenario] = []
    for s in names:
        if isinstance(s, str) and s in SCENARIO_SETS:
            out.extend(scenario_set(s))
        elif not isinstance(s, Scenario) and _is_map(s) and (pairs is not None or start is not None):
            from vo_gym.core.maps import map_scenario

            if pairs is None:
                out.append(map_scenario(_map_of(s), start, goal))
                continue
            for k in range(pair_seed, pair_seed + n_pairs):
                sc = map_scenario(_map_of(s), seed=k, min_clearance=min_clearance)
                out.append(dataclasses.replace(sc, name=f"{sc.name}#{k}"))
        else:
            out.append(get_scenario(s))
    k = int(check_real("n_random", n_random, nonnegative=True, integer=True))
    if k:
        out.extend(random_scenarios(int(check_real("seed", seed, integer=True)), k, n_obstacles))
    if not out:
        out = [get_scenario(TEST_SCENARIO)]
    if len(out) > MAX_SET_SIZE:
        raise ValueError(
            f"the scenario set holds {len(out)} scenarios, more than MAX_SET_SIZE = {MAX_SET_SIZE}"
        )
    return tuple(out)


def check_start_clear(scenario: Scenario, robot: RobotConfig) -> None:
    """Refuse a robot that overlaps an obstacle at its start (as the env's reset does)."""
    if not scenario.n_obstacles:
        return
    gap = np.hypot(*(scenario.centers - scenario.start).T) - scenario.radii - robot.radius
    k = int(np.argmin(gap))
    if gap[k] < 0:
        raise ValueError(
            f"scenario {scenario.name!r}: the robot (radius {robot.radius:g} m) at the start "
            f"{scenario.start.tolist()} overlaps obstacle {k} (center {scenario.centers[k].tolist()}, radius "
            f"{float(scenario.radii[k]):g} m): expected a start at least the robot's radius from every "
            "obstacle"
        )


#: A scenario with more circles than this is described by its name, size and digest
#: (:func:`describe_scenario`).
DESCRIBE_CIRCLES: int = 64


_DIGESTS: dict[int, tuple[Any, dict[str, Any]]] = {}


def _digest(sc: Scenario) -> dict[str, Any]:
    """The digest of a large scenario, cached on the scenario object (scenarios are immutable)."""
    key = id(sc)
    entry = _DIGESTS.get(key)
    if entry is None or entry[0]() is not sc:
        text = json.dumps(sc.to_dict(), sort_keys=True)
        d = {"name": sc.name, "obstacles": sc.n_obstacles, "sha1": hashlib.sha1(text.encode()).hexdigest()}
        entry = _DIGESTS[key] = (weakref.ref(sc, lambda _r, key=key: _DIGESTS.pop(key, None)), d)
    return entry[1]


def describe_scenario(sc: Scenario) -> dict[str, Any]:
    """A JSON-able identity of ``sc``: its file format (:meth:`Scenario.to_dict`), or, for a scenario of
    more than :data:`DESCRIBE_CIRCLES` circles (a BARN world, a map), its name, number of circles and
    the SHA-1 of that file format (so that a study's settings stay small)."""
    return sc.to_dict() if sc.n_obstacles <= DESCRIBE_CIRCLES else dict(_digest(sc))


@dataclass(frozen=True)
class Evaluations:
    """Scores of a batch of ``B`` candidates (arrays of shape ``(B,)`` unless stated).

    Attributes:
        X: the candidates, ``(B, P)``, columns in the objective's parameter order (clipped to bounds).
        score: what tuners minimise: the aggregate of per-scenario ``F`` with failures counted as the
            penalty (finite).
        fitness: the aggregate of the raw ``F`` (``+inf`` when any scenario failed).
        alphapath, d: aggregated the same way as ``score`` (for ``worst``: those of the worst scenario).
        min_safe: the smallest ``safe`` over all scenarios' paths, metres.
        success: fraction of the scenarios on which the path succeeded: reached the goal, and
            (``collisions="fail"``) without a collision.
        reached: fraction of the scenarios on which the goal was reached (collisions or not).
        collision: fraction of the scenarios on which the robot collided.
        per_scenario: the ``(S, B)`` matrices ``fitness, score, alphapath, d, min_safe, reached,
            collided, ok`` (``ok``: the path succeeded).
    """

    X: np.ndarray
    score: np.ndarray
    fitness: np.ndarray
    alphapath: np.ndarray
    d: np.ndarray
    min_safe: np.ndarray
    success: np.ndarray
    collision: np.ndarray
    reached: np.ndarray
    per_scenario: dict[str, np.ndarray] = dc_field(repr=False)

    def __len__(self) -> int:
        return int(self.score.shape[0])


@dataclass(frozen=True, eq=False)
class Objective:
    """Minimise the paper's fitness over ``scenarios`` for ``robot`` by changing ``params``.

    Attributes:
        scenarios: the scenario set (at least one).
        robot: diameter, step and margin.
        params: the tuned parameters (``lam`` first), see :func:`parse_params`.
        fitness: the fitness weights (w, w1, w2, S, band).
        planner: the planner's step budget and numerical floor.
        field: gains that replace each scenario's own (``None``: each scenario's own gains); tuned
            parameters override them.
        aggregate: ``mean`` or ``worst`` over the scenarios.
        penalty: the failure penalty (finite, > 0): a scenario whose goal is not reached scores
            between ``penalty`` and ``2 * penalty``.
        collisions: ``"fail"`` (default: a colliding path is a failure) or ``"allow"`` (the paper's
            collision-blind F).
        guide: ``None`` (default: straight to the goal, the paper's mode) or ``"plan"`` (along each
            scenario's global path; see the module docstring).
        lookahead: the lookahead distance along the global path (metres; unless tuned).
        search: the window in which the robot's projection onto the path is searched (metres).
    """

    scenarios: tuple[Scenario, ...]
    robot: RobotConfig
    params: tuple[Param, ...] = (PARAMETERS["lam"],)
    fitness: FitnessConfig = dc_field(default_factory=FitnessConfig)
    planner: PlannerConfig = dc_field(default_factory=PlannerConfig)
    field: FieldConfig | None = None
    aggregate: str = "mean"
    penalty: float = DEFAULT_PENALTY
    collisions: str = "fail"
    guide: str | None = None
    lookahead: float = DEFAULT_LOOKAHEAD
    search: float = DEFAULT_SEARCH

    def __post_init__(self) -> None:
        scs = self.scenarios
        if isinstance(scs, (list, tuple)) and not scs:
            raise ValueError("scenarios must hold at least one scenario, got none")
        scs = tuple(scenario_set(scs))
        object.__setattr__(self, "scenarios", scs)
        if not isinstance(self.robot, RobotConfig):
            raise ValueError(f"robot must be a RobotConfig, got {self.robot!r}")
        object.__setattr__(self, "params", parse_params(self.params))
        if not isinstance(self.fitness, FitnessConfig):
            raise ValueError(f"fitness must be a FitnessConfig, got {self.fitness!r}")
        if not isinstance(self.planner, PlannerConfig):
            raise ValueError(f"planner must be a PlannerConfig, got {self.planner!r}")
        if self.field is not None and not isinstance(self.field, FieldConfig):
            raise ValueError(f"field must be a FieldConfig or None, got {self.field!r}")
        if self.aggregate not in AGGREGATES:
            raise ValueError(f"aggregate must be one of {', '.join(AGGREGATES)}, got {self.aggregate!r}")
        object.__setattr__(self, "penalty", check_real("penalty", self.penalty, positive=True))
        check_collisions(self.collisions)
        if self.guide not in GUIDES:
            raise ValueError(
                f"guide must be None (straight to the goal) or 'plan' (along a global path), "
                f"got {self.guide!r}"
            )
        object.__setattr__(self, "lookahead", check_real("lookahead", self.lookahead, positive=True))
        object.__setattr__(self, "search", check_real("search", self.search, nonnegative=True))
        if "lookahead" in self.names and self.guide is None:
            raise ValueError(
                "the lookahead is a parameter of the mode along a global path: tune it with guide='plan' "
                "(--guide global-path)"
            )
        for sc in scs:
            check_start_clear(sc, self.robot)

    @property
    def mode(self) -> str:
        """``direct`` (straight to the goal) or ``global-path``."""
        return "direct" if self.guide is None else "global-path"

    # -- parameters ------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def dim(self) -> int:
        return len(self.params)

    @property
    def lows(self) -> np.ndarray:
        return np.array([p.low for p in self.params])

    @property
    def highs(self) -> np.ndarray:
        return np.array([p.high for p in self.params])

    def to_unit(self, X: np.ndarray) -> np.ndarray:
        """Candidates ``(B, P)`` to the unit cube (log-scale parameters logarithmically)."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        return np.stack([p.to_unit(X[:, j]) for j, p in enumerate(self.params)], axis=1)

    def from_unit(self, U: np.ndarray) -> np.ndarray:
        """Points of the unit cube ``(B, P)`` to candidates (clipped to the bounds)."""
        U = np.atleast_2d(np.asarray(U, dtype=np.float64))
        return np.stack([p.from_unit(U[:, j]) for j, p in enumerate(self.params)], axis=1)

    def as_array(self, params: dict[str, float]) -> np.ndarray:
        """``{name: value}`` as a candidate row ``(P,)``; every tuned name must be present."""
        missing = [n for n in self.names if n not in params]
        if missing:
            raise ValueError(f"candidate {params!r} lacks the parameter(s) {missing}")
        return np.array([float(params[n]) for n in self.names])

    def check_candidates(self, X: np.ndarray) -> np.ndarray:
        """``X`` as a finite ``(B, P)`` float array clipped to the bounds (raises on NaN/inf/shape)."""
        try:
            X = np.asarray(X, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"candidates must be numbers, got {X!r}") from exc
        if X.ndim == 1 and self.dim == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[1] != self.dim or X.shape[0] == 0:
            raise ValueError(
                f"candidates must have shape (B, {self.dim}) for params {list(self.names)}, got {X.shape}"
            )
        if not np.all(np.isfinite(X)):
            raise ValueError(f"candidates must be finite, got {X[~np.isfinite(X).all(1)][0].tolist()}")
        return np.clip(X, self.lows, self.highs)

    # -- evaluation ------------------------------------------------------------------------------
    def _changes(self, X: np.ndarray) -> tuple[list[dict[str, float]], np.ndarray] | None:
        """Distinct gains changes (``eta``, ``rho0``) of the candidates and each candidate's index into
        them (None: no tuned gain)."""
        cols = [j for j, n in enumerate(self.names) if n in ("eta", "rho0")]
        if not cols:
            return None
        keys, inverse = np.unique(X[:, cols], axis=0, return_inverse=True)
        return [
            {self.names[c]: float(v) for c, v in zip(cols, row)}
            for row in keys  # type: ignore[misc]
        ], inverse.reshape(-1)

    def _field_for(self, sc: Scenario, changes: dict[str, float] | None) -> FieldConfig:
        base = self.field if self.field is not None else sc.field_config
        return base.replace(**changes) if changes else base

    def rollouts(self, X: np.ndarray, *, record_paths: bool = False) -> BatchResult:
        """The core rollout behind :meth:`evaluate`, one :func:`~vo_gym.core.planner.rollout_batch` call:
        candidate ``b`` on scenario ``s`` is row ``s * B + b`` (``B = len(X)``)."""
        X = self.check_candidates(X)
        B = len(X)
        scs = self.scenarios
        changes = self._changes(X)
        if changes is None:
            field: Any = self.field  # None: each scenario's own gains
        else:
            distinct, inverse = changes
            field = []
            for sc in scs:
                per = [self._field_for(sc, c) for c in distinct]
                field.extend(per[k] for k in inverse.tolist())
        if "lookahead" in self.names:
            look: Any = np.tile(X[:, self.names.index("lookahead")], len(scs))
        else:
            look = self.lookahead
        return rollout_batch(
            [sc for sc in scs for _ in range(B)],
            self.robot,
            np.tile(X[:, 0], len(scs)),
            field=field,
            fitness=self.fitness,
            planner=self.planner,
            record_paths=record_paths,
            guide=self.guide,
            lookahead=look,
            search=self.search,
        )

    def evaluate(self, X: np.ndarray) -> Evaluations:
        """Score the candidates ``X`` of shape ``(B, P)`` (see the module docstring): one planner call for
        every candidate on every scenario (several of at most :data:`MAX_ROWS_PER_CALL` rows for a larger
        batch)."""
        X = self.check_candidates(X)
        B, S = len(X), len(self.scenarios)
        mats = {k: np.empty((S, B)) for k in ("fitness", "score", "alphapath", "d", "min_safe")}
        for k in ("reached", "collided", "ok"):
            mats[k] = np.zeros((S, B), dtype=bool)
        per_call = max(1, MAX_ROWS_PER_CALL // S)
        for lo in range(0, B, per_call):
            hi = min(B, lo + per_call)
            res = self.rollouts(X[lo:hi], record_paths=False)
            shape = (S, hi - lo)
            mats["fitness"][:, lo:hi] = res.fitness.reshape(shape)
            mats["score"][:, lo:hi] = penalised_fitness(res, self.penalty, self.collisions).reshape(shape)
            mats["ok"][:, lo:hi] = acceptable(res, self.collisions).reshape(shape)
            for k in ("alphapath", "d", "min_safe", "reached", "collided"):
                mats[k][:, lo:hi] = getattr(res, k).reshape(shape)
        return self._aggregate(X, mats)

    def _aggregate(self, X: np.ndarray, m: dict[str, np.ndarray]) -> Evaluations:
        reached = m["reached"]
        pen = m["score"]
        if self.aggregate == "mean":
            score = pen.mean(axis=0)
            fit = np.where(reached.all(axis=0), m["fitness"].mean(axis=0), np.inf)
            alpha = m["alphapath"].mean(axis=0)
            d = m["d"].mean(axis=0)
        else:
            worst = np.argmax(pen, axis=0)
            cols = np.arange(pen.shape[1])
            score = pen[worst, cols]
            fit = np.where(reached.all(axis=0), m["fitness"].max(axis=0), np.inf)
            alpha = m["alphapath"][worst, cols]
            d = m["d"][worst, cols]
        return Evaluations(
            X=X,
            score=score,
            fitness=fit,
            alphapath=alpha,
            d=d,
            min_safe=m["min_safe"].min(axis=0),
            success=m["ok"].mean(axis=0),
            collision=m["collided"].mean(axis=0),
            reached=reached.mean(axis=0),
            per_scenario=m,
        )

    def details(self, x: np.ndarray | dict[str, float]) -> list[dict[str, Any]]:
        """Per-scenario summaries (``RolloutResult.summary``) of one candidate, with the path."""
        if isinstance(x, dict):
            x = self.as_array(x)
        X = self.check_candidates(np.asarray(x, dtype=np.float64).reshape(1, -1))
        res = self.rollouts(X, record_paths=True)
        out = []
        for s, sc in enumerate(self.scenarios):
            row: dict[str, Any] = {"scenario": sc.name, **res.summary(s)}
            row["path"] = res.path(s)
            out.append(row)
        return out

    # -- identity --------------------------------------------------------------------------------
    def describe(self) -> dict[str, Any]:
        """A JSON-able description, used to recognise a study or a table made for this objective (the
        scenarios as :func:`describe_scenario` gives them; the mode when it is along a global path)."""
        out = {
            "scenarios": [describe_scenario(sc) for sc in self.scenarios],
            "robot": self.robot.to_dict(),
            "params": [p.to_dict() for p in self.params],
            "fitness": self.fitness.to_dict(),
            "planner": self.planner.to_dict(),
            "field": None if self.field is None else self.field.to_dict(),
            "aggregate": self.aggregate,
            "penalty": self.penalty,
            "collisions": self.collisions,
        }
        if self.guide is not None:
            out.update(guide=self.guide, lookahead=self.lookahead, search=self.search)
        return out

    def fingerprint(self) -> str:
        """A short hash of :meth:`describe`."""
        text = json.dumps(self.describe(), sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:12]

    @property
    def scenario_label(self) -> str:
        """``paper-a3``, or ``paper-a3+4 more`` for a set."""
        first = self.scenarios[0].name
        return first if len(self.scenarios) == 1 else f"{first}+{len(self.scenarios) - 1} more"

    def with_robot(self, robot: RobotConfig) -> Objective:
        """The same objective for another robot."""
        return Objective(
            self.scenarios,
            robot,
            self.params,
            self.fitness,
            self.planner,
            self.field,
            self.aggregate,
            self.penalty,
            self.collisions,
            self.guide,
            self.lookahead,
            self.search,
        )


def lambda_report(
    lams: Sequence[float] | np.ndarray,
    robot: RobotConfig,
    scenarios: Sequence[Scenario],
    *,
    fitness: FitnessConfig | None = None,
    planner: PlannerConfig | None = None,
    oracle_resolution: float | None = None,
    collisions: str = "fail",
    field: FieldConfig | None = None,
    guide: str | None = None,
    lookahead: float = DEFAULT_LOOKAHEAD,
) -> list[dict[str, Any]]:
    """How well each lam of ``lams`` does on ``scenarios`` (the measurements of ``check-lambda``).

    Per lam: ``success_rate`` (goal reached, and with ``collisions="fail"``, the default, without a
    collision), ``reached_rate`` (goal reached), ``collision_rate`` (robot overlapped an obstacle),
    ``margin_violation_rate`` (``min_safe < 0``: the robot entered the safety margin) and the mean
    depth of those violations (metres), ``mean_fitness`` and ``median_fitness`` over the successful
    paths, ``length_ratio`` (path length over the straight start-goal distance, mean over the
    successful paths). With ``oracle_resolution``, each scenario is also tuned on a grid of that
    resolution (Algorithm 2, with the same rule for collisions) and ``oracle_mean_fitness`` (mean of
    the per-scenario optima over the scenarios where this lam succeeded) and ``mean_regret`` (mean of
    F(lam) - F(oracle)) are added.

    Every lam on every scenario is one batched planner call (:func:`vo_gym.core.planner.rollout_batch`),
    and the oracle's grid another. ``field`` replaces the scenarios' gains; ``guide="plan"`` and
    ``lookahead`` roll out along each scenario's global path (as :class:`Objective`).
    """
    check_collisions(collisions)
    if guide not in GUIDES:
        raise ValueError(f"guide must be None or 'plan', got {guide!r}")
    lam_arr = np.asarray(lams, dtype=np.float64).reshape(-1)
    scs = list(scenarios)
    if not scs:
        raise ValueError("scenarios must hold at least one scenario, got none")
    for sc in scs:
        check_start_clear(sc, robot)
    S, L = len(scs), len(lam_arr)

    def batch(values: np.ndarray) -> BatchResult:
        G = len(values)
        return rollout_batch(
            [sc for sc in scs for _ in range(G)], robot, np.tile(values, S), field=field, fitness=fitness,
            planner=planner, record_paths=False, guide=guide, lookahead=lookahead,
        )  # fmt: skip

    res = batch(lam_arr)
    F = res.fitness.reshape(S, L)
    reached = res.reached.reshape(S, L)
    collided = res.collided.reshape(S, L)
    min_safe = res.min_safe.reshape(S, L)
    ok = acceptable(res, collisions).reshape(S, L)
    ratio = res.length.reshape(S, L) / np.array([sc.distance for sc in scs])[:, None]
    oracle = np.full(S, np.nan)
    if oracle_resolution:
        grid = lambda_grid(oracle_resolution)
        g = batch(grid)
        good = acceptable(g, collisions).reshape(S, grid.size)
        Fg = np.where(good, g.fitness.reshape(S, grid.size), np.inf).min(axis=1)
        oracle = np.where(good.any(axis=1), Fg, np.nan)
    rows = []
    for j, lam in enumerate(lam_arr):
        good = ok[:, j]
        viol = min_safe[:, j] < 0
        row: dict[str, Any] = {
            "lambda": float(lam),
            "scenarios": S,
            "success_rate": float(good.mean()),
            "reached_rate": float(reached[:, j].mean()),
            "collision_rate": float(collided[:, j].mean()),
            "margin_violation_rate": float(viol.mean()),
            "mean_violation_depth": float(-min_safe[viol, j].mean()) if viol.any() else 0.0,
            "mean_fitness": float(F[good, j].mean()) if good.any() else None,
            "median_fitness": float(np.median(F[good, j])) if good.any() else None,
            "length_ratio": float(ratio[good, j].mean()) if good.any() else None,
        }
        if oracle_resolution:
            both = good & np.isfinite(oracle)
            row["oracle_mean_fitness"] = float(oracle[both].mean()) if both.any() else None
            row["mean_regret"] = float((F[both, j] - oracle[both]).mean()) if both.any() else None
        rows.append(row)
    return rows
