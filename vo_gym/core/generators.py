"""Random scenarios: circles of random radii in a square arena, start and goal free and apart.

Everything random comes from the ``numpy.random.Generator`` passed in, so a scenario is reproducible
from a seed (``np.random.default_rng(seed)`` or an env's ``self.np_random``).
"""

from __future__ import annotations

import numpy as np

from vo_gym.core.config import check_real
from vo_gym.core.scenarios import Scenario

__all__ = ["random_scenario", "moving_scenario", "random_scenarios"]


def _check_generator(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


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

    Start and goal are drawn at least ``min_distance`` apart (default: the arena's half width) and
    at least ``wall_clearance`` metres from the walls (so a robot of radius up to ``wall_clearance``
    fits at both; ``< arena``), and every obstacle keeps ``clearance`` metres of free space around both. ``n_moving`` of the
    obstacles get a random velocity of speed up to ``max_speed`` (metres per second); the arena
    is stored as the scenario's ``bounds`` so that the pymunk world can bounce them off its walls.
    """
    rng = _check_generator(rng)
    n = int(check_real("n_obstacles", n_obstacles, nonnegative=True, integer=True))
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
    if dmin >= 2 * np.sqrt(2) * inner:
        raise ValueError(
            f"min_distance must be below the diagonal {2 * np.sqrt(2) * inner} of the square that start "
            f"and goal are drawn from (the arena less wall_clearance), got {dmin}"
        )
    nm = int(check_real("n_moving", n_moving, nonnegative=True, integer=True))
    if nm > n:
        raise ValueError(f"n_moving must be <= n_obstacles ({n}), got {nm}")
    speed = check_real("max_speed", max_speed, nonnegative=True)
    max_tries = int(check_real("max_tries", max_tries, positive=True, integer=True))
    for _ in range(max_tries):
        start = rng.uniform(-inner, inner, 2)
        goal = rng.uniform(-inner, inner, 2)
        if np.hypot(*(goal - start)) >= dmin:
            break
    else:
        raise ValueError(
            f"could not draw a start and a goal {dmin} m apart in [-{inner}, {inner}]^2 in {max_tries} "
            "tries: a smaller min_distance or wall_clearance, or a larger arena"
        )
    centers = np.zeros((n, 2))
    radii = np.zeros(n)
    k = 0
    tries = 0
    while k < n:
        tries += 1
        if tries > max_tries * max(n, 1):
            raise ValueError(
                f"could not place {n} obstacles of radius {radius_range} in an arena of half width "
                f"{a} with clearance {clear}: fewer or smaller obstacles, or a larger arena"
            )
        r = rng.uniform(rmin, rmax)
        c = rng.uniform(-a + r, a - r, 2)
        if np.hypot(*(c - start)) < r + clear or np.hypot(*(c - goal)) < r + clear:
            continue
        centers[k] = c
        radii[k] = r
        k += 1
    velocities = np.zeros((n, 2))
    if nm and speed > 0:
        ang = rng.uniform(-np.pi, np.pi, nm)
        sp = rng.uniform(0.5 * speed, speed, nm)
        velocities[:nm] = np.stack((np.cos(ang), np.sin(ang)), axis=1) * sp[:, None]
    return Scenario(
        name=name,
        start=start,
        goal=goal,
        centers=centers,
        radii=radii,
        velocities=velocities,
        bounds=(-a, -a, a, a),
        description=f"{n} random circles ({nm} moving) in [-{a}, {a}]^2",
    )


def moving_scenario(rng: np.random.Generator, n_obstacles: int = 8, **kwargs) -> Scenario:
    """A random scenario in which half of the obstacles move (0.2 m/s at most by default)."""
    kwargs.setdefault("n_moving", max(1, n_obstacles // 2))
    kwargs.setdefault("max_speed", 0.2)
    kwargs.setdefault("name", "moving")
    return random_scenario(rng, n_obstacles, **kwargs)


def random_scenarios(seed: int, count: int, n_obstacles: int = 10, **kwargs) -> list[Scenario]:
    """``count`` random scenarios drawn from one seed (the same seed gives the same list)."""
    c = int(check_real("count", count, positive=True, integer=True))
    rng = np.random.default_rng(seed)
    return [random_scenario(rng, n_obstacles, name=f"random-{seed}-{i}", **kwargs) for i in range(c)]
