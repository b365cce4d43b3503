"""ROS map_server maps: occupancy grids from a YAML file and its image, and scenarios on them.

:func:`load_map` reads a map as ROS's map_server does (nav2's ``map_io``, the same rules as ROS 1's
``map_server``) into an :class:`OccupancyMap`: ``data`` in the ROS ``OccupancyGrid`` convention (int8,
row 0 the bottom row of the map, 0 free, 100 occupied, -1 unknown; 1 to 99 in ``scale`` mode).

The YAML (read with PyYAML's ``safe_load``; unknown keys are ignored, as map_server ignores them):

- ``image``: the image file, relative to the YAML's folder unless absolute; a PGM (P5 or P2, 8 or 16
  bits), PNG or BMP (read with Pillow);
- ``resolution``: metres per cell (> 0);
- ``origin``: ``[x, y, yaw]``, the pose of the lower-left cell's lower-left corner; a non-zero yaw is
  refused (most of ROS ignores it, and vo-gym's scenarios are axis-aligned);
- ``negate`` (0, 1 or a bool), ``occupied_thresh`` and ``free_thresh`` (0 <= free < occupied <= 1): all
  three required, as map_server requires them;
- ``mode``: ``trinary`` (the default), ``scale`` or ``raw``, each as map_server applies it. A pixel's
  shade ``p`` is the mean of its colour channels over their range (in ``trinary`` mode an alpha channel
  joins the mean); its occupancy is ``occ = 1 - p``, or ``p`` with ``negate``. ``trinary``: 100 where
  ``occ > occupied_thresh``, 0 where ``occ < free_thresh``, else -1. ``scale``: the same, but -1 for a
  pixel that is not opaque and, between the thresholds, ``rint(100 (occ - free) / (occupied - free))``.
  ``raw``: ``round(255 p)`` where that is 0 to 100, else -1 (``negate`` does not apply).

Every read is bounded: the YAML at most :data:`MAX_YAML_BYTES`, the image at most :data:`MAX_MAP_CELLS`
cells (checked from its header, before it is decoded). A missing or malformed file, a missing key or a
bad value raises a one-line ``ValueError`` naming the file and the key. A map_server YAML does not give
the image's size, so "an image that does not match its YAML" is an image that does not decode to the
size its own header states (a truncated file), which is refused.

Obstacles on a grid (docs/model.md, "Obstacles on a grid"): an obstacle is a connected region of
occupied cells (8-connectivity); :func:`grid_obstacles` represents it as one circle per boundary cell,
all with the region's id (:attr:`vo_gym.core.scenarios.Scenario.groups`), so that a wall repels once,
whatever the resolution. :func:`map_scenario` makes a scenario of a map with a start and a goal, given
or drawn from a seed; ``get_scenario("map:depot")`` is ``map_scenario("depot")``.

SciPy, Pillow and PyYAML are imported on first use, not with ``import vo_gym``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import field as dc_field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.core.io import check_input_file
from vo_gym.core.scenarios import MAX_COORDINATE, Scenario, check_circle_count

__all__ = [
    "OccupancyMap",
    "load_map",
    "map_scenario",
    "grid_obstacles",
    "SHIPPED_MAPS",
    "MAP_MODES",
    "MAX_MAP_CELLS",
    "MAX_YAML_BYTES",
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
]

#: The ROS OccupancyGrid values.
FREE, OCCUPIED, UNKNOWN = 0, 100, -1
#: The maps shipped in ``vo_gym/data/maps/`` (``map:<name>``).
SHIPPED_MAPS: tuple[str, ...] = ("depot", "warehouse", "tb3_sandbox", "turtlebot3_world")
#: map_server's modes.
MAP_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
#: The most cells a map may have (25 million, e.g. 5000 x 5000: 250 x 250 m at 0.05 m).
MAX_MAP_CELLS: int = 25_000_000
#: The largest map YAML file read (bytes).
MAX_YAML_BYTES: int = 1_000_000
#: The formats read (Pillow's names): PGM (with PBM and PPM), PNG, BMP.
_FORMATS = ("PPM", "PNG", "BMP")


# ---------------------------------------------------------------------------------------------------
# the grid
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """An occupancy grid in the ROS ``OccupancyGrid`` convention.

    Attributes:
        data: int8 array (height, width), row 0 the bottom row of the map (its lowest y), column 0 the
            leftmost; 0 free, 100 occupied, -1 unknown, 1..99 a probability (``scale`` mode). Read-only.
        resolution: the side of a cell, metres.
        origin: ``(x, y, yaw)`` of the lower-left corner of cell (0, 0); ``yaw`` must be 0.
        name: a short name (the YAML's stem, or the shipped map's name).
        source: the YAML file it was read from ("" if none).
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "map"
    source: str = ""
    _cache: dict = dc_field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.dtype != np.int8 or 0 in data.shape:
            raise ValueError(
                f"data must be a non-empty 2-D int8 array, got shape {data.shape} of {data.dtype}"
            )
        if data.size > MAX_MAP_CELLS:
            raise ValueError(
                f"a map may have at most MAX_MAP_CELLS = {MAX_MAP_CELLS} cells, got {data.shape}"
            )
        if data.min() < UNKNOWN or data.max() > OCCUPIED:
            raise ValueError(
                f"data must hold -1 (unknown) or 0..100, got values {int(data.min())}..{int(data.max())}"
            )
        res = self.resolution
        if (
            isinstance(res, bool)
            or not isinstance(res, (int, float, np.floating, np.integer))
            or not (math.isfinite(res) and res > 0)
        ):
            raise ValueError(f"resolution must be a finite number > 0 (metres per cell), got {res!r}")
        try:
            origin = tuple(float(v) for v in self.origin)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"origin must be (x, y, yaw), got {self.origin!r}") from None
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise ValueError(f"origin must be three finite numbers (x, y, yaw), got {self.origin!r}")
        if origin[2] != 0.0:
            raise ValueError(f"origin yaw must be 0 (rotated maps are not supported), got {origin[2]!r}")
        h, w = data.shape
        far = max(abs(origin[0]), abs(origin[1]), abs(origin[0] + w * res), abs(origin[1] + h * res))
        if far > MAX_COORDINATE:
            raise ValueError(
                f"the map reaches {far:g} m from the origin, beyond MAX_COORDINATE = {MAX_COORDINATE:g} m"
            )
        arr = np.array(data, copy=True)
        arr.setflags(write=False)
        object.__setattr__(self, "data", arr)
        object.__setattr__(self, "resolution", float(res))
        object.__setattr__(self, "origin", origin)

    @property
    def height(self) -> int:
        """Rows (cells along y)."""
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        """Columns (cells along x)."""
        return int(self.data.shape[1])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the map, metres."""
        x0, y0, _ = self.origin
        return x0, y0, x0 + self.width * self.resolution, y0 + self.height * self.resolution

    def cell_to_world(self, rows: Any, cols: Any) -> tuple[np.ndarray, np.ndarray]:
        """The centres ``(x, y)`` of cells ``(rows, cols)`` (arrays broadcast), metres."""
        x0, y0, _ = self.origin
        h = self.resolution
        return x0 + (np.asarray(cols) + 0.5) * h, y0 + (np.asarray(rows) + 0.5) * h

    def world_to_cell(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """The cells ``(rows, cols)`` (int64) holding the points ``(x, y)``; outside the map they lie outside
        ``0..height-1`` and ``0..width-1`` (see :meth:`contains`)."""
        x0, y0, _ = self.origin
        h = self.resolution
        rows = np.floor((np.asarray(y, dtype=np.float64) - y0) / h).astype(np.int64)
        cols = np.floor((np.asarray(x, dtype=np.float64) - x0) / h).astype(np.int64)
        return rows, cols

    def contains(self, x: Any, y: Any) -> np.ndarray:
        """Whether the points ``(x, y)`` lie on the map."""
        rows, cols = self.world_to_cell(x, y)
        return (rows >= 0) & (rows < self.height) & (cols >= 0) & (cols < self.width)

    def value_at(self, x: Any, y: Any) -> np.ndarray:
        """The cell values at the points ``(x, y)`` (-1, unknown, outside the map)."""
        rows, cols = self.world_to_cell(x, y)
        inside = (rows >= 0) & (rows < self.height) & (cols >= 0) & (cols < self.width)
        out = np.full(np.shape(inside), UNKNOWN, dtype=np.int8)
        out[inside] = self.data[rows[inside], cols[inside]]
        return out

    def obstacle_mask(self, unknown_occupied: bool = True, lethal: int = OCCUPIED) -> np.ndarray:
        """Cells that are obstacles: a value >= ``lethal`` (100: occupied only, as a costmap's lethal
        threshold), and unknown cells when ``unknown_occupied``. A new bool array (height, width)."""
        mask = self.data >= lethal
        if unknown_occupied:
            mask |= self.data == UNKNOWN
        return mask


def grid_obstacles(
    mask: np.ndarray, resolution: float, origin: tuple[float, float] | tuple[float, float, float] = (0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The obstacles of an obstacle grid as groups of circles (docs/model.md, "Obstacles on a grid").

    An obstacle is a connected region of ``mask`` (8-connectivity, ``scipy.ndimage.label``). It is
    represented by one circle per boundary cell (a cell of the region with a 4-neighbour outside it;
    beyond the grid counts as inside, so the grid's rim is no boundary), centred on the cell and of radius
    ``resolution / sqrt(2)``, the circle through the cell's corners, so that the circles cover the
    boundary without gaps. The nearest point of a region to any point outside it lies in a boundary
    cell, so interior cells are left out. Returns ``centers`` (k, 2), ``radii`` (k,) and ``groups`` (k,),
    the region of each circle (0, 1, ...), cells in row-major order (row 0 at ``origin``'s y).
    """
    from scipy import ndimage

    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be a 2-D array, got shape {mask.shape}")
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    interior = ndimage.binary_erosion(mask, structure=ndimage.generate_binary_structure(2, 1), border_value=1)
    boundary = mask & ~interior
    del interior
    check_circle_count(int(np.count_nonzero(boundary)), "the obstacle grid (a circle per boundary cell)")
    rows, cols = np.nonzero(boundary)
    h = float(resolution)
    centers = np.column_stack((origin[0] + (cols + 0.5) * h, origin[1] + (rows + 0.5) * h))
    return centers, np.full(len(rows), h / math.sqrt(2.0)), (labels[rows, cols] - 1).astype(np.int64)


# ---------------------------------------------------------------------------------------------------
# reading map_server files
# ---------------------------------------------------------------------------------------------------


def _number(where: str, data: Mapping, key: str) -> float:
    """A number of the YAML; like map_server (yaml-cpp), a scalar such as ``5e-2``, which PyYAML's YAML 1.1
    leaves a string, counts as the number it spells."""
    value = data[key]
    if isinstance(value, str) and len(value) <= 64:
        try:
            value = float(value)
        except ValueError:
            pass
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where}: {key} must be a number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:
        raise ValueError(f"{where}: {key} is too large, got an integer of {len(str(value))} digits") from None
    if not math.isfinite(v):
        raise ValueError(f"{where}: {key} must be finite, got {value!r}")
    return v


def _read_yaml(path: Path) -> dict:
    from vo_gym.core import datafiles

    where = f"map file {str(path)!r}"
    check_input_file(path, where, "a map_server .yaml file")
    try:
        raw = datafiles.read_bytes(path, "map file", max_bytes=MAX_YAML_BYTES)
    except ValueError as exc:
        if "larger than" not in str(exc):
            raise
        raise ValueError(
            f"{where} is more than MAX_YAML_BYTES = {MAX_YAML_BYTES} bytes: not a map_server YAML"
        ) from None
    data = datafiles.parse(raw, "yaml", where)
    if not isinstance(data, dict):
        raise ValueError(
            f"{where}: expected a mapping with image, resolution, origin, ..., got {type(data).__name__}"
        )
    return data


def _parameters(path: Path, data: dict) -> dict[str, Any]:
    where = f"map file {str(path)!r}"
    for key in ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"):
        if key not in data:
            raise ValueError(f"{where}: missing key {key!r}")
    image = data["image"]
    if not isinstance(image, str) or not image.strip():
        raise ValueError(f"{where}: image must be a non-empty file name, got {image!r}")
    resolution = _number(where, data, "resolution")
    if resolution <= 0:
        raise ValueError(f"{where}: resolution must be > 0 (metres per cell), got {data['resolution']!r}")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise ValueError(f"{where}: origin must be a list of three numbers [x, y, yaw], got {origin!r}")
    origin3 = tuple(_number(where, {"origin": v}, "origin") for v in origin)
    if origin3[2] != 0.0:
        raise ValueError(f"{where}: origin yaw must be 0 (rotated maps are not supported), got {origin[2]!r}")
    negate = data["negate"]
    if negate not in (0, 1) or not isinstance(negate, (int, bool)):
        raise ValueError(f"{where}: negate must be 0, 1, true or false, got {negate!r}")
    occ = _number(where, data, "occupied_thresh")
    free = _number(where, data, "free_thresh")
    if not 0.0 <= free < occ <= 1.0:
        raise ValueError(
            f"{where}: expected 0 <= free_thresh < occupied_thresh <= 1, got free_thresh "
            f"{data['free_thresh']!r} and occupied_thresh {data['occupied_thresh']!r}"
        )
    mode = data.get("mode", "trinary")
    if mode not in MAP_MODES:
        raise ValueError(f"{where}: mode must be one of {list(MAP_MODES)}, got {mode!r}")
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    return {
        "image": image_path,
        "resolution": resolution,
        "origin": origin3,
        "negate": bool(negate),
        "occupied_thresh": occ,
        "free_thresh": free,
        "mode": mode,
    }


def _read_image(path: Path, where: str) -> tuple[np.ndarray, np.ndarray | None, int]:
    """The image's pixels: its grey or colour channels as integers, shape (h, w, 1) or (h, w, 3), its alpha
    channel (or None) and the channels' full scale (255, or 65535 for 16-bit grey)."""
    from PIL import Image, UnidentifiedImageError

    if path.is_dir() or not path.is_file():
        raise ValueError(f"{where}: its image {str(path)!r} does not exist")
    name = path.name
    try:
        im = Image.open(path, formats=_FORMATS)
    except UnidentifiedImageError:
        raise ValueError(f"{where}: its image {name!r} is not a PGM, PNG or BMP image") from None
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        raise ValueError(f"{where}: its image {name!r} cannot be read: {exc}") from None
    with im:
        w, h = im.size
        if w * h > MAX_MAP_CELLS:
            raise ValueError(
                f"{where}: its image {name!r} is {w} x {h} = {w * h} cells, more than MAX_MAP_CELLS = "
                f"{MAX_MAP_CELLS}"
            )
        if w == 0 or h == 0:
            raise ValueError(f"{where}: its image {name!r} is empty ({w} x {h})")
        try:
            im.load()
            if im.mode == "P":
                im = im.convert("RGBA" if "transparency" in im.info else "RGB")
            elif im.mode == "PA":
                im = im.convert("RGBA")
            elif im.mode == "1":
                im = im.convert("L")
            mode = im.mode
            pixels = np.asarray(im).astype(np.int64)
        except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
            raise ValueError(f"{where}: its image {name!r} cannot be decoded: {exc}") from None
    if mode not in ("L", "LA", "RGB", "RGBA", "I", "I;16", "I;16B", "I;16L"):
        raise ValueError(f"{where}: its image {name!r} has the mode {mode!r}: expected grey or colour pixels")
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    if pixels.shape[:2] != (h, w):
        raise ValueError(
            f"{where}: its image {name!r} decoded to {pixels.shape[1]} x {pixels.shape[0]}, not {w} x {h}"
        )
    full = 65535 if mode.startswith("I") else 255
    if mode in ("LA", "RGBA"):
        return pixels[..., :-1], pixels[..., -1], full
    return pixels, None, full


def _occupancy(channels: np.ndarray, alpha: np.ndarray | None, full: int, p: dict[str, Any]) -> np.ndarray:
    """map_server's rules (nav2 ``map_io``): pixels to OccupancyGrid values, in the image's row order.

    A grey pixel stands for three equal colour channels; in ``trinary`` mode an alpha channel joins the
    mean of the channels (map_server: "to preserve existing behavior").
    """
    mode = p["mode"]
    total = channels.sum(axis=-1) * (3 if channels.shape[-1] == 1 else 1)
    if mode == "trinary" and alpha is not None:
        shade = (total + alpha) / (4.0 * full)
    elif channels.shape[-1] == 1:
        shade = channels[..., 0] / float(full)
    else:
        shade = total / (3.0 * full)
    if mode == "raw":
        value = np.round(shade * 255.0)
        return np.where((value >= FREE) & (value <= OCCUPIED), value, UNKNOWN).astype(np.int8)
    occ = shade if p["negate"] else 1.0 - shade
    hi, lo = p["occupied_thresh"], p["free_thresh"]
    out = np.full(occ.shape, UNKNOWN, dtype=np.int8)
    if mode == "scale":
        out[:] = np.clip(np.rint((occ - lo) / (hi - lo) * 100.0), FREE, OCCUPIED).astype(np.int8)
    out[occ > hi] = OCCUPIED
    out[occ < lo] = FREE
    if mode == "scale" and alpha is not None:
        out[alpha < full] = UNKNOWN
    return out


def load_map(yaml_path: str | Path) -> OccupancyMap:
    """Read a ROS map_server map (its YAML and image) with map_server's semantics (see the module)."""
    path = Path(yaml_path)
    params = _parameters(path, _read_yaml(path))
    where = f"map file {str(path)!r}"
    channels, alpha, full = _read_image(params["image"], where)
    data = np.flipud(_occupancy(channels, alpha, full, params))  # image row 0 is the top of the map
    try:
        return OccupancyMap(
            data=np.ascontiguousarray(data),
            resolution=params["resolution"],
            origin=params["origin"],
            name=path.stem,
            source=str(path),
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


@functools.lru_cache(maxsize=len(SHIPPED_MAPS))
def _shipped(name: str) -> OccupancyMap:
    ref = resources.files("vo_gym").joinpath(f"data/maps/{name}.yaml")
    with resources.as_file(ref) as path:
        m = load_map(path)
    return OccupancyMap(
        data=m.data, resolution=m.resolution, origin=m.origin, name=name, source=f"map:{name}"
    )


def _resolve(map_: str | Path | OccupancyMap) -> OccupancyMap:
    if isinstance(map_, OccupancyMap):
        return map_
    if isinstance(map_, str) and map_ in SHIPPED_MAPS:
        return _shipped(map_)
    if isinstance(map_, (str, Path)) and Path(map_).suffix.lower() in (".yaml", ".yml"):
        return load_map(map_)
    raise ValueError(
        f"map must be one of {list(SHIPPED_MAPS)}, a map_server .yaml file or an OccupancyMap, got {map_!r}"
    )


# ---------------------------------------------------------------------------------------------------
# scenarios on a map
# ---------------------------------------------------------------------------------------------------


def _obstacles(m: OccupancyMap, unknown_occupied: bool) -> dict[str, Any]:
    """The obstacle grid of a map, its circles, and the clearance of each cell centre (cached per map)."""
    key = ("obstacles", bool(unknown_occupied))
    if key not in m._cache:
        from scipy import ndimage

        mask = m.obstacle_mask(unknown_occupied)
        try:
            centers, radii, groups = grid_obstacles(mask, m.resolution, m.origin)
        except ValueError as exc:
            raise ValueError(f"map {m.name!r}: {exc}") from None
        # the circle model's distance from each cell centre to the nearest obstacle surface (the nearest
        # occupied cell is a boundary cell), with the map's rim counted as a wall (the scenario's bounds)
        padded = np.pad(~mask, 1, constant_values=False)
        dist = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * m.resolution
        clearance = np.where(mask, -np.inf, dist - m.resolution / math.sqrt(2.0))
        for arr in (mask, centers, radii, groups, clearance):
            arr.setflags(write=False)
        m._cache[key] = {
            "mask": mask,
            "centers": centers,
            "radii": radii,
            "groups": groups,
            "clearance": clearance,
        }
    return m._cache[key]


def _check_point(label: str, value: Any, m: OccupancyMap, obs: dict[str, Any]) -> np.ndarray:
    try:
        q = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        q = np.zeros(0)
    if q.shape != (2,) or not np.all(np.isfinite(q)):
        raise ValueError(f"{label} must be a pair of finite numbers [x, y] in metres, got {value!r}")
    xmin, ymin, xmax, ymax = m.extent
    if not (xmin < q[0] < xmax and ymin < q[1] < ymax):
        raise ValueError(
            f"{label} {q.tolist()} lies outside the map {m.name!r}, whose extent is "
            f"x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g}"
        )
    row, col = (int(v) for v in m.world_to_cell(q[0], q[1]))
    if obs["mask"][row, col]:
        raise ValueError(
            f"{label} {q.tolist()} is inside an obstacle of the map {m.name!r} (its cell, row {row} "
            f"col {col}, is one)"
        )
    if len(obs["radii"]):
        rho = np.hypot(*(obs["centers"] - q).T) - obs["radii"]
        k = int(np.argmin(rho))
        if rho[k] <= 0:
            r, c = (int(v) for v in m.world_to_cell(*obs["centers"][k]))
            raise ValueError(
                f"{label} {q.tolist()} is inside an obstacle of the map {m.name!r} ({-rho[k]:.3g} m inside "
                f"the circle of the obstacle cell row {r} col {c})"
            )
    return q


def map_scenario(
    map: str | Path | OccupancyMap,
    start: Any = None,
    goal: Any = None,
    seed: int | None = None,
    *,
    min_clearance: float = 0.3,
    min_distance: float = 2.0,
    unknown_occupied: bool = True,
    max_attempts: int = 100,
) -> Scenario:
    """A scenario on a map: its obstacles (:func:`grid_obstacles`), a start and a goal, the map's extent
    as ``bounds`` and its obstacle grid as ``occupancy``.

    Args:
        map: a shipped map's name (:data:`SHIPPED_MAPS`), a map_server ``.yaml`` file, or an OccupancyMap.
        start, goal: positions in metres, on the map and outside every obstacle; ``None``: drawn at random.
        seed: the seed of the draws (``None``: 0, so that a name always gives the same scenario).
        min_clearance: a drawn start or goal lies at least this far (metres) from every obstacle's
            surface and from the map's rim, and the two lie in one region of the free space that keeps
            this clearance (so a disc of that radius can pass from one to the other). Pass the robot's
            radius plus its margin, or more.
        min_distance: a drawn start and goal lie at least this far apart (metres).
        unknown_occupied: unknown cells are obstacles (the default) or free space.
        max_attempts: how many starts are drawn before giving up (each with a goal drawn among the
            cells that qualify).

    Drawn points are cell centres. A start or goal given outside the map or inside an obstacle, or no
    draw that qualifies, raises a one-line ``ValueError``.
    """
    from scipy import ndimage

    from vo_gym.core.config import check_real

    m = _resolve(map)
    min_clearance = check_real("min_clearance", min_clearance, nonnegative=True)
    min_distance = check_real("min_distance", min_distance, nonnegative=True)
    max_attempts = int(check_real("max_attempts", max_attempts, positive=True, integer=True))
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"seed must be an integer >= 0 or None, got {seed!r}")
    obs = _obstacles(m, unknown_occupied)
    q_start = None if start is None else _check_point("start", start, m, obs)
    q_goal = None if goal is None else _check_point("goal", goal, m, obs)
    drawn = q_start is None or q_goal is None
    if drawn:
        eligible = obs["clearance"] >= min_clearance
        regions, _ = ndimage.label(eligible, structure=np.ones((3, 3), dtype=bool))
        rows, cols = np.nonzero(eligible)
        xs, ys = m.cell_to_world(rows, cols)
        cell_region = regions[rows, cols]
        rng = np.random.default_rng(0 if seed is None else int(seed))

        def region_of(q: np.ndarray) -> int:
            r, c = (int(v) for v in m.world_to_cell(q[0], q[1]))
            return int(regions[r, c])

        def partner(q: np.ndarray) -> np.ndarray | None:
            """A cell centre drawn among those that qualify as the other end of ``q``."""
            ok = np.hypot(xs - q[0], ys - q[1]) >= min_distance
            region = region_of(q)
            if region:
                ok &= cell_region == region
            idx = np.flatnonzero(ok)
            if not len(idx):
                return None
            k = idx[rng.integers(len(idx))]
            return np.array([xs[k], ys[k]])

        fixed = q_start if q_start is not None else q_goal
        for _ in range(max_attempts if fixed is None else 1):
            if not len(xs):
                break
            anchor = fixed
            if anchor is None:
                k = rng.integers(len(xs))
                anchor = np.array([xs[k], ys[k]])
            other = partner(anchor)
            if other is not None:
                if q_start is None and q_goal is None:
                    q_start, q_goal = anchor, other
                elif q_start is None:
                    q_start = other
                else:
                    q_goal = other
                break
        if q_start is None or q_goal is None:
            missing, known = ("goal", "start") if q_goal is None else ("start", "goal")
            what = (
                f"a start and a goal ({max_attempts} draws, seed {0 if seed is None else seed})"
                if fixed is None
                else f"a {missing} for the {known} {fixed.tolist()}"
            )
            raise ValueError(
                f"map {m.name!r}: found no {what} with a clearance >= {min_clearance:g} m, at least "
                f"{min_distance:g} m apart, in one free region"
            )
    how = (
        f"start and goal drawn from seed {0 if seed is None else seed} (clearance >= {min_clearance:g} m, "
        f">= {min_distance:g} m apart)"
        if drawn
        else "start and goal given"
    )
    grid = OccupancyMap(
        data=np.where(obs["mask"], OCCUPIED, FREE).astype(np.int8),
        resolution=m.resolution,
        origin=m.origin,
        name=m.name,
        source=m.source,
    )
    return Scenario(
        name=f"map:{m.name}" if m.source == f"map:{m.name}" else m.name,
        start=q_start,
        goal=q_goal,
        centers=obs["centers"],
        radii=obs["radii"],
        groups=obs["groups"],
        bounds=m.extent,
        occupancy=grid,
        description=(
            f"ROS map {m.name!r} ({m.width} x {m.height} cells of {m.resolution:g} m; unknown cells "
            f"{'occupied' if unknown_occupied else 'free'}); {how}"
        ),
    )
