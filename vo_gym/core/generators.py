"""Random scenarios: circles of random radii in a square arena, start and goal free and apart.

Everything random comes from the ``numpy.random.Generator`` passed in, so a scenario is reproducible
from a seed (``np.random.default_rng(seed)`` or an env's ``self.np_random``).
"""

from __future__ import annotations

import inspect
import math
import operator

import numpy as np

from vo_gym.core import scenarios
from vo_gym.core.config import check_real, shown
from vo_gym.core.scenarios import Scenario

__all__ = [
    "random_scenario",
    "moving_scenario",
    "random_scenarios",
    "check_obstacle_count",
    "MAX_OBSTACLES",
    "MAX_SCENARIOS",
    "check_random_arguments",
    "MAX_TRIES",
    "check_scenario_count",
    "max_start_goal_distance",
]

#: The most obstacles :func:`random_scenario` draws: the time of drawing them (each checked against the
#: others) and of every step among them, and their memory. Raise it to go beyond.
MAX_OBSTACLES: int = 1000
#: The most scenarios one call of :func:`random_scenarios` draws (``vo-gym tune --random N``, ``vo-gym
#: check-lambda --n N``): their memory (up to :data:`MAX_OBSTACLES` circles each) and the time of drawing
#: them. Raise it to go beyond.
MAX_SCENARIOS: int = 10_000
#: The most tries :func:`random_scenario` makes for the start and goal and for each obstacle: the time of
#: a request it cannot meet (too many or too large obstacles for the arena). Raise it to go beyond.
MAX_TRIES: int = 1_000_000


def _check_generator(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


#: the arguments of the last successful call of random_scenario (the objects, compared by identity) and
#: their checked values: an env drawing scenario after scenario with the same options checks them once
_LAST_ARGUMENTS: list = [None]


def _capped(name: str, value, cap: int, attr: str, *, positive: bool = False) -> int:
    """A whole number ``value`` (>= 0, or > 0), refused above ``cap`` (this module's ``attr``)."""
    v = check_real(name, value, positive=positive, nonnegative=not positive, integer=True)
    if v > cap:
        raise ValueError(
            f"{name} must be <= {cap:g} (vo_gym.core.generators.{attr}), got {value!r}; to go beyond, "
            f"raise vo_gym.core.generators.{attr}"
        )
    return int(v)


def check_obstacle_count(n_obstacles) -> int:
    """``n_obstacles`` of :func:`random_scenario` checked: a whole number in ``[0, MAX_OBSTACLES]``."""
    return _capped("n_obstacles", n_obstacles, MAX_OBSTACLES, "MAX_OBSTACLES")


def max_start_goal_distance(arena: float = 3.0, wall_clearance: float = 0.25) -> float:
    """The longest start-goal distance :func:`random_scenario` can draw (metres): the diagonal of the square
    start and goal are drawn from. What a request's work is estimated from before its scenarios exist."""
    return 2.0 * math.sqrt(2.0) * (float(arena) - float(wall_clearance))


def check_scenario_count(count) -> int:
    """``count`` of :func:`random_scenarios` checked: a whole number in ``[1, MAX_SCENARIOS]``."""
    return _capped("count", count, MAX_SCENARIOS, "MAX_SCENARIOS", positive=True)


def _check_arguments(
    n_obstacles, radius_range, arena, clearance, wall_clearance, min_distance, max_speed, n_moving, max_tries
):
    """:func:`random_scenario`'s arguments checked:
    ``(n, rmin, rmax, a, clear, inner, dmin, nm, speed, max_tries)``."""
    n = check_obstacle_count(n_obstacles)
    rmin = check_real("radius_range[0]", radius_range[0], nonnegative=True)
    rmax = check_real("radius_range[1]", radius_range[1], nonnegative=True)
    if rmin > rmax:
        raise ValueError(f"radius_range must be (low, high) with low <= high, got {radius_range!r}")
    a = check_real("arena", arena, positive=True)
    clear = check_real("clearance", clearance, nonnegative=True)
    wall = check_real("wall_clearance", wall_clearance, nonnegative=True)
    if wall >= a:
        raise ValueError(f"wall_clearance must be below the arena's half width {a}, got {wall_clearance!r}")
    inner = a - wall  # start and goal in [-inner, inner]^2
    dmin = a if min_distance is None else check_real("min_distance", min_distance, positive=True)
    if dmin >= 2 * math.sqrt(2) * inner:
        raise ValueError(
            f"min_distance must be below the diagonal {2 * math.sqrt(2) * inner} of the square that start "
            f"and goal are drawn from (the arena less wall_clearance), got {dmin}"
        )
    nm = int(check_real("n_moving", n_moving, nonnegative=True, integer=True))
    if nm > n:
        raise ValueError(f"n_moving must be <= n_obstacles ({n}), got {nm}")
    speed = check_real("max_speed", max_speed, nonnegative=True)
    max_tries = _capped("max_tries", max_tries, MAX_TRIES, "MAX_TRIES", positive=True)
    return n, rmin, rmax, a, clear, inner, dmin, nm, speed, max_tries


def check_random_arguments(n_obstacles: int = 10, **options) -> None:
    """:func:`random_scenario`'s arguments checked without a draw: the same keywords (``name`` is not
    checked), its defaults, its errors. An env that draws its scenarios checks them when it is made, not at
    its first reset."""
    # random_scenario's own signature binds the options (an unknown keyword: TypeError, as in a call)
    given = inspect.signature(random_scenario).bind(None, n_obstacles, **options)
    given.apply_defaults()
    del given.arguments["rng"], given.arguments["name"]
    _check_arguments(**given.arguments)


def random_scenario(
    rng: np.random.Generator,
    n_obstacles: int = 10,
    *,
    radius_range: tuple[float, float] = (0.1, 0.4),
    arena: float = 3.0,
    clearance: float = 0.5,
    wall_clearance: float = 0.25,
    min_distance: float | None = None,
    max_speed: float = 0.0,
    n_moving: int = 0,
    name: str = "random",
    max_tries: int = 1000,
) -> Scenario:
    """A scenario of ``n_obstacles`` circles in the square ``[-arena, arena]^2`` (metres).

    Start and goal are drawn at least ``min_distance`` apart (default: the arena's half width) and at least
    ``wall_clearance`` metres from the walls (so a robot of radius up to ``wall_clearance`` fits at both; ``<
    arena``), and every obstacle keeps ``clearance`` metres of free space around both. ``n_moving`` of the
    obstacles get a random velocity of speed up to ``max_speed`` (metres per second); the arena is stored as
    the scenario's ``bounds`` so that the pymunk world can bounce them off its walls.
    """
    rng = _check_generator(rng)
    args = (
        n_obstacles,
        radius_range,
        arena,
        clearance,
        wall_clearance,
        min_distance,
        max_speed,
        n_moving,
        max_tries,
    )
    memo = _LAST_ARGUMENTS[0]
    if memo is not None and all(map(operator.is_, args, memo[0])):
        checked = memo[1]  # the very objects of the last call: the same values, checked then
    else:
        checked = _check_arguments(*args)
        if type(radius_range) is tuple:  # (immutable: its identity stands for its values)
            _LAST_ARGUMENTS[0] = (args, checked)
    n, rmin, rmax, a, clear, inner, dmin, nm, speed, max_tries = checked
    stream = _Stream(rng)
    try:
        start, goal, centers, radii, velocities, tight = _draw(
            stream, n, rmin, rmax, a, clear, inner, dmin, nm, speed, max_tries, radius_range
        )
    finally:
        stream.close()
    bounds = (-a, -a, a, a)
    description = f"{n} random circles ({nm} moving) in [-{a}, {a}]^2"
    if not tight and type(name) is str and name and 2.0 * (a + rmax) <= scenarios.MAX_COORDINATE:
        # every check of Scenario holds by construction: start, goal and centres finite and within the
        # arena (|x| <= a + rmax, half the size cap at most), radii in [rmin, rmax] (>= 0), start and goal
        # apart (numpy's distance >= min_distance > 0), each obstacle's distance to both >= r + clearance
        # > r (numpy's hypot, as Scenario's; ``tight`` where r + clearance rounds to r), finite velocities,
        # bounds four floats with -a < a
        return Scenario._unchecked(name, start, goal, centers, radii, velocities, bounds, description)
    return Scenario(
        name=name,
        start=start,
        goal=goal,
        centers=centers,
        radii=radii,
        velocities=velocities,
        bounds=bounds,
        description=description,
    )


class _Stream:
    """The generator's uniform doubles (``rng.random()``, which ``rng.uniform(lo, hi)`` scales as
    ``lo + (hi - lo) * u``), drawn in blocks: :attr:`buf` holds them, :attr:`at` is the next one to use.

    For a PCG64 generator a block is drawn ahead and :meth:`close` steps the generator back over the doubles
    not used, so that it ends exactly where drawing them one by one would have left it; other bit
    generators cannot step back, and their doubles are drawn exactly as many as asked for.
    """

    __slots__ = ("rng", "bits", "buf", "at", "ahead", "saved")

    BLOCK = 64

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.bits = rng.bit_generator
        self.ahead = type(self.bits) is np.random.PCG64
        self.saved = self.bits.state if self.ahead else None
        self.buf: list[float] = []
        self.at = 0

    def more(self, k: int) -> list[float]:
        """:attr:`buf` with at least ``k`` doubles from :attr:`at` on (drawn if needed)."""
        short = self.at + k - len(self.buf)
        if short > 0:
            self.buf = (
                self.buf[self.at :]
                + self.rng.random(max(short, self.BLOCK) if self.ahead else short).tolist()
            )
            self.at = 0
        return self.buf

    def close(self) -> None:
        """Step the generator back over the doubles drawn ahead but not used."""
        unused = len(self.buf) - self.at
        if self.ahead and unused:
            self.bits.advance(-unused)  # modulo the period 2**128: back ``unused`` draws
            saved = self.saved
            if saved["has_uint32"]:  # advance() forgets a buffered 32-bit half: restore it
                state = self.bits.state
                state["has_uint32"], state["uinteger"] = saved["has_uint32"], saved["uinteger"]
                self.bits.state = state
        self.buf, self.at = [], 0


# ``math.hypot`` and numpy's ``hypot`` (what the generator used before, and what decides) may differ in
# the last bits: where ``math.hypot`` lies within a relative 1e-15 (a few ulps) of a limit, numpy's decides.
_LO, _HI = 1.0 - 1e-15, 1.0 + 1e-15


def _below(h: float, limit: float, dx: float, dy: float) -> bool:
    """Whether ``numpy.hypot(dx, dy) < limit``, given ``h = math.hypot(dx, dy) <= limit * _HI``."""
    if h < limit * _LO:
        return True
    return float(np.hypot(dx, dy)) < limit


def _draw(st: _Stream, n, rmin, rmax, a, clear, inner, dmin, nm, speed, max_tries, radius_range):
    """The draws of :func:`random_scenario`: the order and the arithmetic of ``rng.uniform``, one by one."""
    hypot = math.hypot
    lo, span = -inner, inner - -inner
    far = dmin * _HI
    buf, i = st.buf, st.at
    nb = len(buf)
    for _ in range(max_tries):
        if i + 4 > nb:
            st.at = i
            buf, i = st.more(4), st.at
            nb = len(buf)
        sx, sy = lo + span * buf[i], lo + span * buf[i + 1]
        gx, gy = lo + span * buf[i + 2], lo + span * buf[i + 3]
        i += 4
        dx, dy = gx - sx, gy - sy
        h = hypot(dx, dy)
        if h > far or not _below(h, dmin, dx, dy):
            break
    else:
        st.at = i
        raise ValueError(
            f"could not draw a start and a goal {dmin} m apart in [-{inner}, {inner}]^2 in {max_tries} "
            "tries: a smaller min_distance or wall_clearance, or a larger arena"
        )
    cs: list[tuple[float, float]] = []
    rs: list[float] = []
    tight = False  # an obstacle whose r + clearance rounds to r (its distance >= r only)
    k = 0
    tries = 0
    rspan = rmax - rmin
    limit = max_tries * max(n, 1)
    while k < n:
        tries += 1
        if tries > limit:
            st.at = i
            raise ValueError(
                f"could not place {n} obstacles of radius {radius_range} in an arena of half width "
                f"{a} with clearance {clear}: fewer or smaller obstacles, or a larger arena"
            )
        if i + 3 > nb:
            st.at = i
            buf, i = st.more(3), st.at
            nb = len(buf)
        r = rmin + rspan * buf[i]
        clo = -a + r
        cspan = (a - r) - clo
        cx, cy = clo + cspan * buf[i + 1], clo + cspan * buf[i + 2]
        i += 3
        need = r + clear
        near = need * _HI
        dx, dy = cx - sx, cy - sy
        h = hypot(dx, dy)
        if h <= near and _below(h, need, dx, dy):
            continue
        dx, dy = cx - gx, cy - gy
        h = hypot(dx, dy)
        if h <= near and _below(h, need, dx, dy):
            continue
        cs.append((cx, cy))
        rs.append(r)
        if need == r:
            tight = True
        k += 1
    velocities = np.zeros((n, 2))
    if nm and speed > 0:
        st.at = i
        buf, i = st.more(2 * nm), st.at
        ang = -np.pi + (np.pi - -np.pi) * np.array(buf[i : i + nm])
        half = 0.5 * speed
        sp = half + (speed - half) * np.array(buf[i + nm : i + 2 * nm])
        velocities[:nm] = np.stack((np.cos(ang), np.sin(ang)), axis=1) * sp[:, None]
        i += 2 * nm
    st.at = i
    centers = np.array(cs, dtype=np.float64) if n else np.zeros((0, 2))
    return np.array((sx, sy)), np.array((gx, gy)), centers, np.array(rs, dtype=np.float64), velocities, tight


def moving_scenario(rng: np.random.Generator, n_obstacles: int = 8, **kwargs) -> Scenario:
    """A random scenario in which half of the obstacles move (0.2 m/s at most by default)."""
    kwargs.setdefault("n_moving", max(1, n_obstacles // 2))
    kwargs.setdefault("max_speed", 0.2)
    kwargs.setdefault("name", "moving")
    return random_scenario(rng, n_obstacles, **kwargs)


def random_scenarios(seed: int, count: int, n_obstacles: int = 10, **kwargs) -> list[Scenario]:
    """``count`` random scenarios drawn from one seed (the same seed gives the same list)."""
    c = check_scenario_count(count)
    check_obstacle_count(n_obstacles)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {shown(seed)}")
    rng = np.random.default_rng(seed)
    return [random_scenario(rng, n_obstacles, name=f"random-{seed}-{i}", **kwargs) for i in range(c)]
