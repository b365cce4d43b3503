"""BARN, the Benchmark for Autonomous Robot Navigation: its 300 worlds as scenarios, and its protocol.

BARN's worlds are fields of static cylinders of radius 0.075 m on a 0.15 m lattice (181 to 365 of them
a world), shipped in ``vo_gym/data/barn/barn_worlds.npz`` (MIT licence; ``vo_gym/data/README.md``
gives the source) and read once, on first use. :func:`barn_world` gives world ``i`` as a
:class:`~vo_gym.core.scenarios.Scenario`, also reachable as ``get_scenario("barn:17")``;
``scenario_set("barn-test")`` and ``scenario_set("barn-train")`` give BARN's test and training worlds.

The protocol, as BARN's ``run.py`` and ``report_test.py`` run it: the robot starts at
:data:`BARN_START` facing +y and must come within :data:`BARN_SUCCESS_RADIUS` of :data:`BARN_GOAL`
without a collision within :data:`BARN_TIME_LIMIT`; a run is scored with :func:`barn_score` against
the optimal length :func:`optimal_length` of the world's reference path. BARN's robot is a Clearpath
Jackal; as a disc, :data:`JACKAL_DIAMETER` (its body's width) is vo-gym's default.

The arena: every world has a wall of touching cylinders on its left (x = -4.425), its right
(x = -0.075) and behind the start (y = 0.075), from y = 0.075 to 9.525; the obstacle field lies
between y = 5 and 9.6, and beyond y = 9.6 the world is open up to the goal at y = 13 (BARN's Gazebo
world has no walls but its cylinders). So the scenarios have no ``bounds``: the cylinders are the
walls, and nothing stops a robot in the open beyond them.

Neighbouring cylinders of the lattice touch, so a wall or a block of cylinders is one obstacle, as a
connected region of occupied cells is on a map (docs/model.md, "Obstacles on a grid"): the scenarios'
``groups`` are the connected components of touching cylinders (:func:`touching_groups`), and the
field pushes once per component, from its nearest cylinder.

:func:`read_barn_world` reads one of BARN's own ``.world`` files (Gazebo SDF), from which the shipped
archive can be regenerated.
"""

from __future__ import annotations

import functools
import math
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.core.io import check_input_file
from vo_gym.core.scenarios import Scenario

__all__ = [
    "BARN_WORLDS",
    "BARN_TEST_WORLDS",
    "BARN_TRAIN_WORLDS",
    "BARN_START",
    "BARN_GOAL",
    "BARN_SUCCESS_RADIUS",
    "BARN_TIME_LIMIT",
    "BARN_OPTIMAL_SPEED",
    "BARN_CYLINDER_RADIUS",
    "BARN_CELL",
    "JACKAL_DIAMETER",
    "JACKAL_DIAMETER_INSCRIBED",
    "JACKAL_DIAMETER_CIRCUMSCRIBED",
    "barn_world",
    "barn_scenario",
    "touching_groups",
    "TOUCH_TOLERANCE",
    "reference_path",
    "optimal_length",
    "barn_score",
    "read_barn_world",
    "MAX_WORLD_FILE_BYTES",
    "MAX_WORLD_CYLINDERS",
]

#: The number of BARN worlds (indices 0 to 299).
BARN_WORLDS: int = 300
#: BARN's 50 test worlds: 0, 6, 12, ..., 294.
BARN_TEST_WORLDS: tuple[int, ...] = tuple(range(0, BARN_WORLDS, 6))
#: The other 250 worlds, for training and tuning.
BARN_TRAIN_WORLDS: tuple[int, ...] = tuple(i for i in range(BARN_WORLDS) if i % 6)
#: Where the robot starts (metres; facing +y).
BARN_START: tuple[float, float] = (-2.25, 3.0)
#: The goal, 10 m ahead of the start.
BARN_GOAL: tuple[float, float] = (-2.25, 13.0)
#: A run succeeds when the robot comes within this distance of the goal (metres), without a collision.
BARN_SUCCESS_RADIUS: float = 1.0
#: A run that has not succeeded after this long (seconds) is a timeout.
BARN_TIME_LIMIT: float = 100.0
#: The speed of BARN's optimal time, ``t_opt = L_opt / 2`` (m/s).
BARN_OPTIMAL_SPEED: float = 2.0
#: Every BARN obstacle is a cylinder of this radius (metres).
BARN_CYLINDER_RADIUS: float = 0.075
#: The cell of BARN's reference paths (metres), twice the cylinder radius.
BARN_CELL: float = 0.15
#: The Jackal as a disc, vo-gym's default: the width of its body (0.508 x 0.430 m).
JACKAL_DIAMETER: float = 0.43
#: The disc inscribed in BARN's costmap footprint (0.42 x 0.33 m).
JACKAL_DIAMETER_INSCRIBED: float = 0.33
#: The disc circumscribing BARN's costmap footprint.
JACKAL_DIAMETER_CIRCUMSCRIBED: float = 0.53

#: BARN's reference-path cell ``(a, b)`` is the point ``(BARN_CELL * a + x0, BARN_CELL * b + y0)``
#: (BARN's ``path_coord_to_gazebo_coord``: ``x0 = -r - 30 * 2r``, ``y0 = r + 5`` with ``r = 0.075``).
_PATH_ORIGIN = (-BARN_CYLINDER_RADIUS - 30 * BARN_CELL, BARN_CYLINDER_RADIUS + 5.0)

#: Two cylinders whose centres lie at most ``r_i + r_j`` plus this apart touch (metres; BARN's lattice puts
#: neighbours exactly ``2 r`` apart, up to the rounding of its files).
TOUCH_TOLERANCE: float = 1e-6

#: The largest ``.world`` file :func:`read_barn_world` reads (bytes; BARN's are 0.3 to 0.8 MB).
MAX_WORLD_FILE_BYTES: int = 32 * 1024 * 1024
#: The most ``unit_cylinder_*`` models :func:`read_barn_world` accepts in one file (BARN's: at most 365).
MAX_WORLD_CYLINDERS: int = 20_000


# ---------------------------------------------------------------------------------------------------
# the shipped worlds
# ---------------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _archive() -> dict[str, Any]:
    """The shipped archive, read once; its arrays are read-only."""
    ref = resources.files("vo_gym").joinpath("data/barn/barn_worlds.npz")
    with resources.as_file(ref) as path, np.load(path, allow_pickle=False) as z:
        data = {k: np.array(z[k]) for k in ("centers", "offsets", "radius", "path_cells", "path_offsets")}
    for key in ("offsets", "path_offsets"):
        off = data[key]
        if off.shape != (BARN_WORLDS + 1,) or off[0] != 0 or np.any(np.diff(off) < 0):
            raise ValueError(f"the shipped BARN archive is damaged: {key} has shape {off.shape}")
    if data["offsets"][-1] != len(data["centers"]) or data["path_offsets"][-1] != len(data["path_cells"]):
        raise ValueError("the shipped BARN archive is damaged: offsets do not match the arrays")
    for arr in data.values():
        arr.setflags(write=False)
    return data


def _check_index(i: Any) -> int:
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < BARN_WORLDS:
        raise ValueError(f"BARN world index must be an integer in 0..{BARN_WORLDS - 1}, got {i!r}")
    return int(i)


@functools.cache
def _world(i: int) -> Scenario:
    data = _archive()
    lo, hi = data["offsets"][i], data["offsets"][i + 1]
    centers = data["centers"][lo:hi]
    radii = np.full(len(centers), float(data["radius"]))
    split = "test" if i in BARN_TEST_WORLDS else "training"
    return Scenario(
        name=f"barn:{i}",
        start=np.array(BARN_START),
        goal=np.array(BARN_GOAL),
        centers=centers,
        radii=radii,
        groups=touching_groups(centers, radii),
        description=(
            f"BARN world {i} ({split} set): {len(centers)} cylinders of radius {float(data['radius'])} m; "
            "from the BARN Challenge (MIT licence, (c) 2022 Zifan Xu)"
        ),
    )


def touching_groups(centers: np.ndarray, radii: np.ndarray, tolerance: float = TOUCH_TOLERANCE) -> np.ndarray:
    """The obstacle id of each circle: the connected components of touching circles (docs/model.md,
    "Obstacles on a grid"). Two circles touch when their centres are at most ``r_i + r_j + tolerance``
    apart; a component is numbered by its first circle (0, 1, ... in the order of the circles).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    n = len(radii)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(centers).query_pairs(2 * float(radii.max()) + tolerance, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(*(centers[i] - centers[j]).T)
    touch = d <= radii[i] + radii[j] + tolerance
    graph = coo_matrix((np.ones(int(touch.sum())), (i[touch], j[touch])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    # number the components in the order of their first circle
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[inverse]


def barn_world(i: int) -> Scenario:
    """BARN's world ``i`` (0..299): start :data:`BARN_START`, goal :data:`BARN_GOAL`, its cylinders, no
    ``bounds`` (see the module's docstring). Touching cylinders form one obstacle (``groups``: see
    :func:`touching_groups`). The same object on every call."""
    return _world(_check_index(i))


_NAME = re.compile(r"barn:([0-9]{1,6})")


def barn_scenario(name: str) -> Scenario:
    """The world of a scenario name ``barn:<i>`` (what :func:`vo_gym.core.scenarios.get_scenario` calls)."""
    m = _NAME.fullmatch(name) if isinstance(name, str) else None
    if m is None:
        raise ValueError(f"scenario {name!r}: expected barn:<index> with index 0..{BARN_WORLDS - 1}")
    return barn_world(int(m.group(1)))


def reference_path(i: int) -> np.ndarray:
    """BARN's reference path of world ``i`` in metres, shape (n, 2), from the obstacle field's entry to its
    exit (start and goal not included). A new array."""
    i = _check_index(i)
    data = _archive()
    cells = data["path_cells"][data["path_offsets"][i] : data["path_offsets"][i + 1]]
    return cells * BARN_CELL + np.array(_PATH_ORIGIN)


def optimal_length(i: int) -> float:
    """BARN's optimal length ``L_opt`` of world ``i`` (metres): start, the reference path's points, goal,
    joined by straight lines and summed (10.05 to 13.74 m over the 300 worlds).

    BARN calls it optimal, but its reference path is the path its world generator carved, a walk on a
    0.15 m grid that can wander across the field: a shortest path is often much shorter (on world 0,
    10.4 m against ``L_opt`` = 13.59 m; :mod:`vo_gym.core.global_path`).
    """
    pts = np.vstack((BARN_START, reference_path(i), BARN_GOAL))
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def barn_score(success: Any, time_s: Any, L_opt: Any) -> Any:
    """BARN's score of a run: ``success * t_opt / clip(t, 2 t_opt, 8 t_opt)`` with ``t_opt = L_opt / 2``.

    At most 0.5 (a success within twice the optimal time), 0 for a failure. ``success`` (bool),
    ``time_s`` (seconds, finite, >= 0) and ``L_opt`` (metres, > 0) broadcast; a float for scalars.
    """
    s = np.asarray(success)
    if s.dtype != np.bool_:
        raise ValueError(f"success must be a bool or an array of bools, got {success!r}")
    try:
        t = np.asarray(time_s, dtype=np.float64)
        length = np.asarray(L_opt, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"time_s and L_opt must be numbers, got {time_s!r} and {L_opt!r}") from None
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError(f"time_s must be finite and >= 0 (seconds), got {time_s!r}")
    if not np.all(np.isfinite(length)) or np.any(length <= 0):
        raise ValueError(f"L_opt must be finite and > 0 (metres), got {L_opt!r}")
    t_opt = length / BARN_OPTIMAL_SPEED
    score = s * t_opt / np.clip(t, 2 * t_opt, 8 * t_opt)
    return float(score) if score.ndim == 0 else score


# ---------------------------------------------------------------------------------------------------
# BARN's own files
# ---------------------------------------------------------------------------------------------------


def _pose(text: str | None, where: str) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of an SDF ``<pose>`` (``x y z roll pitch yaw``); an empty pose is the identity."""
    if text is None or not text.strip():
        return 0.0, 0.0, 0.0
    parts = text.split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        values = []
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise ValueError(
            f"{where}: expected a pose of six finite numbers 'x y z roll pitch yaw', got {text.strip()!r}"
        )
    x, y, _, roll, pitch, yaw = values
    if roll or pitch:
        raise ValueError(
            f"{where}: a tilted cylinder (roll {roll}, pitch {pitch}) is not a circle on the ground"
        )
    return x, y, yaw


def _compose(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """The pose ``b`` (in frame ``a``) in the world frame."""
    x, y, yaw = a
    c, s = math.cos(yaw), math.sin(yaw)
    return x + c * b[0] - s * b[1], y + s * b[0] + c * b[1], yaw + b[2]


def read_barn_world(path: str | Path) -> Scenario:
    """Read one BARN ``.world`` file (Gazebo SDF) as a scenario with BARN's start and goal.

    Every model of the world named ``unit_cylinder_*`` is an obstacle: a circle at its pose (the model's
    pose, then its link's and its collision's, composed; a pose in the world's saved ``<state>``
    overrides the model's, as Gazebo applies it on loading) with the radius of its collision's
    ``<cylinder>``. Other models (the ground plane) are ignored. The file is parsed with the standard
    library's XML parser after refusing any ``<!DOCTYPE`` or ``<!ENTITY`` (so no entity is ever
    expanded), and is bounded: at most :data:`MAX_WORLD_FILE_BYTES` bytes and
    :data:`MAX_WORLD_CYLINDERS` cylinders. The scenario is named after the file's stem.
    """
    import xml.etree.ElementTree as ET

    p = Path(path)
    where = f"BARN world file {str(p)!r}"
    check_input_file(p, where, "a .world file")
    try:
        size = p.stat().st_size
        if size > MAX_WORLD_FILE_BYTES:
            raise ValueError(
                f"{where} is {size} bytes, more than MAX_WORLD_FILE_BYTES = {MAX_WORLD_FILE_BYTES}"
            )
        with p.open("rb") as fh:
            raw = fh.read(MAX_WORLD_FILE_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"cannot read {where}: {exc.strerror or exc}") from None
    if len(raw) > MAX_WORLD_FILE_BYTES:
        raise ValueError(f"{where} is more than MAX_WORLD_FILE_BYTES = {MAX_WORLD_FILE_BYTES} bytes")
    # UTF-8 without NUL bytes, so that no other encoding (UTF-16, declared in the file) can hide a DTD
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where} is not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    nul = raw.find(b"\0")
    if nul >= 0:
        raise ValueError(f"{where} is not UTF-8 text: it holds a NUL byte at byte {nul}")
    for forbidden in (b"<!DOCTYPE", b"<!ENTITY"):
        if forbidden in raw:
            raise ValueError(
                f"{where} holds {forbidden.decode()}: document type declarations and entities are refused"
            )
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise ValueError(f"{where} is malformed XML: {exc}") from None
    world = root.find("world") if root.tag == "sdf" else None
    if world is None:
        raise ValueError(f"{where}: expected an SDF file, <sdf> holding a <world>, got the root <{root.tag}>")
    state_poses = {
        m.get("name"): m.findtext("pose")
        for state in world.findall("state")
        for m in state.findall("model")
        if m.find("pose") is not None
    }
    centers, radii = [], []
    for model in world.findall("model"):
        name = model.get("name") or ""
        if not name.startswith("unit_cylinder"):
            continue
        if len(centers) >= MAX_WORLD_CYLINDERS:
            raise ValueError(f"{where} holds more than MAX_WORLD_CYLINDERS = {MAX_WORLD_CYLINDERS} cylinders")
        at = f"{where}: model {name!r}"
        pose = _pose(state_poses.get(name, model.findtext("pose")), at)
        link = model.find("link")
        collision = link.find("collision") if link is not None else None
        radius_text = collision.findtext("geometry/cylinder/radius") if collision is not None else None
        if radius_text is None:
            raise ValueError(f"{at}: expected link/collision/geometry/cylinder/radius")
        try:
            r = float(radius_text)
        except ValueError:
            r = math.nan
        if not (math.isfinite(r) and r >= 0):
            raise ValueError(
                f"{at}: the cylinder's radius must be a finite number >= 0, got {radius_text.strip()!r}"
            )
        pose = _compose(pose, _pose(link.findtext("pose"), f"{at}, its link"))
        pose = _compose(pose, _pose(collision.findtext("pose"), f"{at}, its collision"))
        centers.append(pose[:2])
        radii.append(r)
    if not centers:
        raise ValueError(f"{where} holds no unit_cylinder_* model")
    try:
        return Scenario(
            name=p.stem or "barn-world",
            start=np.array(BARN_START),
            goal=np.array(BARN_GOAL),
            centers=np.array(centers),
            radii=np.array(radii),
            groups=touching_groups(np.array(centers), np.array(radii)),
            description=f"BARN world read from {p.name} ({len(centers)} cylinders)",
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
