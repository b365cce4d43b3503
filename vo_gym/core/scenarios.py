"""Scenarios: a start, a goal and circular obstacles, with optional field gains.

The paper's cases are named, immutable objects (``paper-a1``, ``paper-a2``, ``paper-a3``); user
scenarios load from a TOML or JSON file (see :func:`load_scenario` for the format); BARN's worlds are
``barn:0`` to ``barn:299`` (:mod:`vo_gym.core.barn`) and ROS maps ``map:depot``, ... or a map's
``.yaml`` file (:mod:`vo_gym.core.maps`). Arrays held by a :class:`Scenario` are read-only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vo_gym.core.config import FieldConfig, check_real, real_array, shown

if TYPE_CHECKING:
    from vo_gym.core.maps import OccupancyMap

__all__ = [
    "Scenario",
    "PAPER_SCENARIOS",
    "SCENARIO_SETS",
    "get_scenario",
    "load_scenario",
    "scenario_names",
    "scenario_set",
    "MAX_COORDINATE",
    "MAX_CIRCLES",
    "check_circle_count",
]

#: The largest absolute coordinate (metres) of a start, a goal, an obstacle centre or radius, or an
#: arena bound. Scenarios are rooms, not continents; beyond this, distances lose their precision and
#: squared distances overflow. To go beyond it, raise this constant before building the scenario.
MAX_COORDINATE: float = 1e6
#: The most circles of one scenario (a ROS map's boundary cells, BARN's cylinders, ...): the memory of the
#: envs that hold them (a few kilobytes a circle: its pymunk shape, its place in the index) and of the
#: planner's index. Raise it to go beyond (before the scenario is made).
MAX_CIRCLES: int = 200_000


def _point(name: str, value: Any) -> np.ndarray:
    arr = real_array(name, value, what="a pair of numbers [x, y]")
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a pair of numbers [x, y], got {shown(value)}")
    x, y = arr.tolist()
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be finite, got {shown(value)}")
    _check_size_values(name, (x, y))
    return arr


def _check_size(name: str, arr: np.ndarray) -> None:
    if arr.size and float(np.max(np.abs(arr))) > MAX_COORDINATE:
        raise ValueError(
            f"{name} must lie within {MAX_COORDINATE:g} m of the origin "
            f"(vo_gym.core.scenarios.MAX_COORDINATE; raise it to go beyond), got {np.asarray(arr).tolist()!r}"
        )


def _check_size_values(name: str, values: tuple[float, ...]) -> None:
    """:func:`_check_size` of a few finite Python floats, without numpy."""
    if max(map(abs, values)) > MAX_COORDINATE:
        _check_size(name, np.array(values, dtype=np.float64))


def check_circle_count(count: int, what: str = "scenario") -> None:
    """Refuse ``count`` circles beyond :data:`MAX_CIRCLES` (one line)."""
    if count > MAX_CIRCLES:
        raise ValueError(
            f"{what} has {count} circles, more than the cap of {MAX_CIRCLES} "
            "(vo_gym.core.scenarios.MAX_CIRCLES: "
            "the envs hold a pymunk shape per circle); to go beyond, raise vo_gym.core.scenarios.MAX_CIRCLES"
        )


def check_file_obstacles(count: int, source: str = "scenario") -> None:
    """Refuse a scenario file (or its dictionary) of more than :data:`vo_gym.core.generators.MAX_OBSTACLES`
    obstacles, before any of them is read: the cap of the envs and of the generator, one constant."""
    from vo_gym.core import generators

    cap = generators.MAX_OBSTACLES
    if count > cap:
        raise ValueError(
            f"{source}: {count} obstacles exceed the cap of {cap} (vo_gym.core.generators.MAX_OBSTACLES, "
            "the envs' and the generator's); to go beyond, raise vo_gym.core.generators.MAX_OBSTACLES"
        )


def _first_bad_obstacle(centers: np.ndarray, radii: np.ndarray, start: np.ndarray, goal: np.ndarray) -> None:
    """Raise the error of the first obstacle that fails a check of :class:`Scenario` (in the order of the
    checks, obstacle by obstacle): a centre not finite, a radius not finite or negative, a centre or a
    radius too far out, an obstacle that contains the start or the goal."""
    for i in range(len(radii)):
        if not np.all(np.isfinite(centers[i])):
            raise ValueError(f"obstacles[{i}].center must be finite, got {centers[i].tolist()}")
        r = radii[i]
        if not math.isfinite(r) or r < 0:
            raise ValueError(f"obstacles[{i}].radius must be finite and >= 0, got {r!r}")
        _check_size(f"obstacles[{i}].center", centers[i])
        _check_size(f"obstacles[{i}].radius", radii[i : i + 1])
        for label, p in (("start", start), ("goal", goal)):
            dist = float(np.hypot(*(p - centers[i])))
            if dist <= r:
                raise ValueError(
                    f"obstacles[{i}] (center {centers[i].tolist()}, radius {r}) contains the "
                    f"{label} {p.tolist()}: expected the {label} outside every obstacle"
                )


def _check_groups(groups: Any, n: int) -> np.ndarray:
    """``groups`` as a new read-only int64 array of shape (n,), every id >= 0."""
    try:
        arr = np.asarray(groups)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(
            f"groups must be an (n,) array of integer obstacle ids, got {shown(groups)}"
        ) from exc
    if arr.size == 0 and n == 0:
        arr = arr.astype(np.int64)
    if arr.shape != (n,) or arr.dtype.kind not in "iu":
        got = arr.dtype if arr.dtype.kind not in "iu" else arr.shape
        raise ValueError(
            f"groups must be an int array of shape ({n},), one obstacle id per circle, got {got}"
        )
    if n and int(arr.min()) < 0:
        raise ValueError(f"groups must be >= 0, got {int(arr.min())} at index {int(np.argmin(arr))}")
    if n and int(arr.max()) > np.iinfo(np.int64).max:
        raise ValueError(f"groups must fit in int64, got {int(arr.max())} at index {int(np.argmax(arr))}")
    out = np.array(arr, dtype=np.int64, copy=True)
    out.setflags(write=False)
    return out


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Scenario:
    """A start, a goal and circular obstacles (centre, radius >= 0; radius 0 is a point).

    Attributes:
        name: a short identifier.
        start, goal: positions in metres, shape (2,).
        centers: obstacle centres in metres, shape (n, 2).
        radii: obstacle radii in metres, shape (n,), each >= 0.
        gains: the field gains of this scenario (``None``: the defaults of :class:`FieldConfig`).
        velocities: obstacle velocities in metres per second, shape (n, 2); zeros for static ones.
            The core planner ignores them; the pymunk world moves those obstacles.
        bounds: optional arena ``(xmin, ymin, xmax, ymax)`` in metres.
        description: free text.
        groups: optional obstacle ids, an int array of shape (n,) (each >= 0): the circles with one id
            are the parts of one obstacle, which repels once, from its nearest circle (docs/model.md,
            "Obstacles on a grid"). ``None``: every circle is an obstacle of its own.
        occupancy: the occupancy grid the circles were made from (:class:`vo_gym.core.maps.OccupancyMap`,
            0 free and 100 an obstacle, unknown cells already resolved), for a scenario made from a map;
            ``None`` otherwise. Not part of the file format, nor of equality (the circles and groups are).
    """

    name: str
    start: np.ndarray
    goal: np.ndarray
    centers: np.ndarray = dc_field(default_factory=lambda: np.zeros((0, 2)))
    radii: np.ndarray = dc_field(default_factory=lambda: np.zeros(0))
    gains: FieldConfig | None = None
    velocities: np.ndarray | None = None
    bounds: tuple[float, float, float, float] | None = None
    description: str = ""
    groups: np.ndarray | None = None
    occupancy: OccupancyMap | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {shown(self.name)}")
        start = _point("start", self.start)
        goal = _point("goal", self.goal)
        sx, sy = start.tolist()
        gx, gy = goal.tolist()
        if sx == gx and sy == gy:
            raise ValueError(f"goal must differ from start, both are {start.tolist()}")
        try:
            centers = real_array("centers", self.centers, what="an (n, 2) array of numbers").reshape(-1, 2)
            radii = real_array("radii", self.radii, what="an (n,) array of numbers").reshape(-1)
        except ValueError:
            raise ValueError(
                f"centers must be an (n, 2) array and radii an (n,) array, got {shown(self.centers)} "
                f"and {shown(self.radii)}"
            ) from None
        n = centers.shape[0]
        check_circle_count(n, f"scenario {self.name!r}")
        if n != radii.shape[0]:
            raise ValueError(
                f"centers and radii must have the same length, got {n} centres and {radii.shape[0]} radii"
            )
        if n:
            # every check on all the obstacles at once (NaN fails each comparison); the first offender
            # is looked for, obstacle by obstacle, only when one of them fails
            cap = MAX_COORDINATE
            ends = np.array(((sx, sy), (gx, gy)))[:, None, :]
            d = centers - ends  # (2, n, 2): centre minus start, centre minus goal
            if not (
                float(np.abs(centers).max()) <= cap
                and 0.0 <= float(radii.min())
                and float(radii.max()) <= cap
                and bool((np.hypot(d[..., 0], d[..., 1]) > radii).all())
            ):
                _first_bad_obstacle(centers, radii, start, goal)
        if self.velocities is None:
            velocities = np.zeros_like(centers)
        else:
            try:
                velocities = real_array("velocities", self.velocities).reshape(centers.shape)
            except ValueError:
                raise ValueError(
                    f"velocities must have the shape of centers {centers.shape}, got {shown(self.velocities)}"
                ) from None
            if n and not math.isfinite(float(np.abs(velocities).max())):
                raise ValueError(f"velocities must be finite, got {shown(velocities.tolist())}")
        if self.gains is not None and not isinstance(self.gains, FieldConfig):
            raise ValueError(f"gains must be a FieldConfig or None, got {shown(self.gains)}")
        bounds = self.bounds
        if bounds is not None:
            # four finite floats (what check_real gives) need no conversion
            if not (
                type(bounds) is tuple
                and len(bounds) == 4
                and all([type(b) is float and math.isfinite(b) for b in bounds])
            ):
                try:
                    bounds = tuple(check_real(f"bounds[{k}]", b) for k, b in enumerate(bounds))
                except TypeError as exc:
                    raise ValueError(
                        f"bounds must be (xmin, ymin, xmax, ymax), got {shown(self.bounds)}"
                    ) from exc
            if len(bounds) == 4:
                _check_size_values("bounds", bounds)
            if len(bounds) != 4 or not (bounds[0] < bounds[2] and bounds[1] < bounds[3]):
                raise ValueError(
                    f"bounds must be (xmin, ymin, xmax, ymax) with xmin < xmax and ymin < ymax, "
                    f"got {shown(self.bounds)}"
                )
        object.__setattr__(self, "start", _readonly(start))
        object.__setattr__(self, "goal", _readonly(goal))
        object.__setattr__(self, "centers", _readonly(centers))
        object.__setattr__(self, "radii", _readonly(radii))
        object.__setattr__(self, "velocities", _readonly(velocities))
        object.__setattr__(self, "bounds", bounds)
        if self.groups is not None:
            object.__setattr__(self, "groups", _check_groups(self.groups, n))
        if self.occupancy is not None:
            from vo_gym.core.maps import OccupancyMap

            if not isinstance(self.occupancy, OccupancyMap):
                raise ValueError(
                    f"occupancy must be an OccupancyMap or None, got {type(self.occupancy).__name__}"
                )

    @classmethod
    def _unchecked(
        cls,
        name: str,
        start: np.ndarray,
        goal: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        velocities: np.ndarray,
        bounds: tuple[float, float, float, float] | None,
        description: str,
    ) -> Scenario:
        """A scenario whose maker guarantees every check of ``__post_init__`` on what it passes: new float64
        arrays of the right shapes, held by no one else (made read-only here), ``bounds`` a tuple of floats,
        no gains. Not checked again: for :func:`vo_gym.core.generators.random_scenario`, which proves the
        checks on what it draws (and builds the scenario the usual way when it cannot)."""
        self = object.__new__(cls)
        put = object.__setattr__
        for key, arr in (
            ("start", start),
            ("goal", goal),
            ("centers", centers),
            ("radii", radii),
            ("velocities", velocities),
        ):
            arr.setflags(write=False)
            put(self, key, arr)
        put(self, "name", name)
        put(self, "gains", None)
        put(self, "bounds", bounds)
        put(self, "description", description)
        put(self, "groups", None)
        put(self, "occupancy", None)
        return self

    # -- derived ------------------------------------------------------------------------------
    @property
    def n_obstacles(self) -> int:
        return int(self.radii.shape[0])

    @property
    def field_config(self) -> FieldConfig:
        """The scenario's gains, or the defaults."""
        return self.gains if self.gains is not None else FieldConfig()

    @property
    def distance(self) -> float:
        """Straight-line distance from start to goal in metres."""
        return float(np.hypot(*(self.goal - self.start)))

    @property
    def is_static(self) -> bool:
        return not bool(np.any(self.velocities))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    def to_dict(self) -> dict[str, Any]:
        """A plain dictionary in the file format of :func:`load_scenario`."""
        out: dict[str, Any] = {
            "name": self.name,
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "obstacles": [
                {"center": c.tolist(), "radius": float(r)} | ({"velocity": v.tolist()} if np.any(v) else {})
                for c, r, v in zip(self.centers, self.radii, self.velocities)
            ],
        }
        if self.groups is not None:
            out["groups"] = self.groups.tolist()
        if self.gains is not None:
            out["field"] = self.gains.to_dict()
        if self.bounds is not None:
            out["bounds"] = list(self.bounds)
        if self.description:
            out["description"] = self.description
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "scenario") -> Scenario:
        """Build a scenario from the file format of :func:`load_scenario`."""
        if not isinstance(data, Mapping):
            raise ValueError(f"{source}: expected a table with start, goal and obstacles, got {shown(data)}")
        known = {"name", "start", "goal", "obstacles", "groups", "field", "bounds", "description"}
        unknown = sorted(str(k) for k in set(data) - known)
        if unknown:
            raise ValueError(f"{source}: unknown key(s) {shown(unknown)}; expected some of {sorted(known)}")
        for key in ("start", "goal"):
            if key not in data:
                raise ValueError(f"{source}: missing key {key!r} (a pair of numbers [x, y])")
        for key in ("name", "description"):
            if key in data and not isinstance(data[key], str):
                raise ValueError(f"{source}: {key} must be a string, got {shown(data[key])}")
        bounds = data.get("bounds")
        if bounds is not None and (
            not isinstance(bounds, (list, tuple))
            or len(bounds) != 4
            or any(isinstance(b, bool) or not isinstance(b, (int, float)) for b in bounds)
        ):
            raise ValueError(
                f"{source}: bounds must be a list of four numbers [xmin, ymin, xmax, ymax], "
                f"got {shown(bounds)}"
            )
        groups = data.get("groups")
        if groups is not None and (
            not isinstance(groups, list)
            or any(isinstance(g, bool) or not isinstance(g, int) or not 0 <= g < 2**63 for g in groups)
        ):
            raise ValueError(
                f"{source}: groups must be a list of integers in [0, 2**63) (one obstacle id per circle), "
                f"got {shown(groups)}"
            )
        obstacles = data.get("obstacles", [])
        if not isinstance(obstacles, list):
            raise ValueError(f"{source}: obstacles must be a list of tables, got {shown(obstacles)}")
        check_file_obstacles(len(obstacles), source)
        centers, radii, velocities = [], [], []
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Mapping) or "center" not in ob:
                raise ValueError(
                    f"{source}: obstacles[{i}] must be a table with 'center' and optional 'radius', "
                    f"got {shown(ob)}"
                )
            extra = sorted(set(ob) - {"center", "radius", "velocity"})
            if extra:
                raise ValueError(f"{source}: obstacles[{i}] has unknown key(s) {extra}")
            centers.append(_point(f"{source}: obstacles[{i}].center", ob["center"]))
            radii.append(check_real(f"{source}: obstacles[{i}].radius", ob.get("radius", 0.0)))
            velocities.append(_point(f"{source}: obstacles[{i}].velocity", ob.get("velocity", [0, 0])))
        try:
            return cls(
                name=data.get("name", Path(source).stem or "scenario"),
                start=_point(f"{source}: start", data["start"]),
                goal=_point(f"{source}: goal", data["goal"]),
                centers=np.array(centers).reshape(-1, 2),
                radii=np.array(radii, dtype=np.float64),
                velocities=np.array(velocities).reshape(-1, 2),
                gains=FieldConfig.from_dict(data["field"], where=f"{source}: field")
                if "field" in data
                else None,
                bounds=tuple(bounds) if bounds is not None else None,
                description=data.get("description", ""),
                groups=np.array(groups, dtype=np.int64) if groups is not None else None,
            )
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if msg.startswith(source) else f"{source}: {msg}") from None

    def with_obstacles(self, centers: Iterable, radii: Iterable) -> Scenario:
        """A copy with other obstacles (static; each circle its own obstacle, no occupancy grid)."""
        return Scenario(
            name=self.name,
            start=self.start,
            goal=self.goal,
            centers=np.asarray(centers),
            radii=np.asarray(radii),
            gains=self.gains,
            bounds=self.bounds,
            description=self.description,
        )


def _paper(name: str, start: list, goal: list, obstacle: list, description: str) -> Scenario:
    """One of the paper's scenarios: a single point obstacle at ``obstacle`` (metres)."""
    return Scenario(
        name=name,
        start=np.array(start),
        goal=np.array(goal),
        centers=np.array([obstacle]),
        radii=np.array([0.0]),
        description=description,
    )


PAPER_SCENARIOS: dict[str, Scenario] = {
    sc.name: sc
    for sc in (
        _paper(
            "paper-a1",
            [0.0, 0.0],
            [3.0, 0.0],
            [3.5, 0.0],
            "Figure A1, the GNRON line: goal (3, 0) with an obstacle behind it at (3.5, 0). Without "
            "the virtual obstacle the field has a local minimum at (2.5, 0). The start (0, 0) is our "
            "choice; the paper draws the line only.",
        ),
        _paper(
            "paper-a2",
            [0.5, 1.0],
            [2.0, 1.0],
            [1.5, 1.05],
            "Figure A2: robot (0.5, 1), obstacle (1.5, 1), goal (2, 1). The three are collinear in "
            "the paper, where a robot on the line would meet the point obstacle head on; we offset "
            "the obstacle by 0.05 m in y (as the paper itself does, by 0.1 m, in its test case) so "
            "that the path goes around it.",
        ),
        _paper(
            "paper-a3",
            [-2.0, 0.0],
            [0.5, 0.0],
            [0.0, 0.1],
            "Figure A3, the paper's test case: start (-2, 0), point obstacle (0, 0.1), goal (0.5, 0).",
        ),
    )
}


def scenario_names() -> list[str]:
    """Names accepted by :func:`get_scenario`."""
    return sorted(PAPER_SCENARIOS)


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario from a ``.toml`` or ``.json`` file.

    The format (TOML shown; JSON has the same keys)::

        name = "corridor"            # optional
        start = [-2.0, 0.0]
        goal = [0.5, 0.0]
        [[obstacles]]
        center = [0.0, 0.1]
        radius = 0.0                 # optional, default 0 (a point)
        velocity = [0.0, 0.0]        # optional, for the pymunk world's moving obstacles
        [field]                      # optional gains
        zeta = 1.0
        eta = 1.0
        rho0 = 2.0
    """
    from vo_gym.core import datafiles

    p = Path(path)
    if p.is_dir():
        raise ValueError(f"scenario file {str(p)!r} is a directory: expected a .toml or .json file")
    if not p.is_file():
        raise ValueError(f"scenario file {str(p)!r} does not exist")
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ValueError(f"scenario file {str(p)!r}: expected a .toml or .json file, got {suffix!r}")
    data = datafiles.load(p, suffix[1:], what="scenario file")
    return Scenario.from_dict(data, source=f"scenario file {str(p)!r}")


def get_scenario(spec: str | Path | Scenario) -> Scenario:
    """A scenario from a name (``paper-a1`` ..., ``barn:17``, ``map:depot``), a file path (``.toml``,
    ``.json``, or a map's ``.yaml``), or a :class:`Scenario` itself.

    ``barn:<i>`` is BARN's world ``i`` (:func:`vo_gym.core.barn.barn_world`); ``map:<name>`` and a
    ``.yaml`` file are a ROS map with a start and a goal drawn from seed 0
    (:func:`vo_gym.core.maps.map_scenario`; call it for other seeds, starts and goals).
    """
    if isinstance(spec, Scenario):
        return spec
    if isinstance(spec, str) and spec in PAPER_SCENARIOS:
        return PAPER_SCENARIOS[spec]
    if isinstance(spec, str) and spec.startswith("barn:"):
        from vo_gym.core.barn import barn_scenario

        return barn_scenario(spec)
    if isinstance(spec, str) and spec.startswith("map:"):
        from vo_gym.core.maps import map_scenario

        return map_scenario(spec[len("map:") :])
    if isinstance(spec, (str, Path)) and Path(spec).suffix.lower() in (".yaml", ".yml"):
        from vo_gym.core.maps import map_scenario

        return map_scenario(Path(spec))
    if isinstance(spec, (str, Path)) and Path(spec).suffix.lower() in (".toml", ".json"):
        return load_scenario(spec)
    if isinstance(spec, (str, Path)) and str(spec) and Path(spec).is_dir():
        raise ValueError(
            f"scenario {str(spec)!r} is a directory: expected a name {scenario_names()} or a .toml/.json file"
        )
    raise ValueError(
        f"scenario must be one of {scenario_names()}, barn:0..barn:299, map:<name>, a .toml/.json/.yaml "
        f"file, or a Scenario; got {shown(spec)}"
    )


#: Named sets of scenarios for :func:`scenario_set`: BARN's 50 test worlds and its 250 training worlds.
SCENARIO_SETS: tuple[str, ...] = ("barn-test", "barn-train")

#: The most scenarios one call of :func:`scenario_set` returns (BARN has 300 worlds).
MAX_SET_SIZE: int = 10_000


def scenario_set(spec: str | Path | Scenario | Iterable[str | Path | Scenario]) -> list[Scenario]:
    """A list of scenarios: a set's name (:data:`SCENARIO_SETS`: ``barn-test``, BARN's worlds 0, 6, ...,
    294; ``barn-train``, the other 250), one scenario (anything :func:`get_scenario` takes), or a list
    of these (flattened, in order; at most :data:`MAX_SET_SIZE` scenarios)."""
    if isinstance(spec, (str, Path, Scenario)):
        items: list[Any] = [spec]
    else:
        try:
            items = list(spec)
        except TypeError:
            raise ValueError(
                f"scenario set must be one of {list(SCENARIO_SETS)}, a scenario or a list of them, "
                f"got {shown(spec)}"
            ) from None
        if not items:
            raise ValueError("scenario set must not be empty")
    out: list[Scenario] = []
    for item in items:
        if isinstance(item, str) and item in SCENARIO_SETS:
            from vo_gym.core import barn

            worlds = barn.BARN_TEST_WORLDS if item == "barn-test" else barn.BARN_TRAIN_WORLDS
            out.extend(barn.barn_world(i) for i in worlds)
        else:
            out.append(get_scenario(item))
        if len(out) > MAX_SET_SIZE:
            raise ValueError(f"scenario set holds more than {MAX_SET_SIZE} scenarios (MAX_SET_SIZE)")
    return out
