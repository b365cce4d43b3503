"""The sensors: exact geometry (the planner's arithmetic) and the laser scanner (vo_gym.sim.sensing)."""

import math

import numpy as np
import pymunk
import pytest

from vo_gym.core.config import RobotConfig
from vo_gym.core.forces import obstacle_geometry
from vo_gym.core.generators import random_scenario
from vo_gym.core.planner import rollout
from vo_gym.core.scenarios import PAPER_SCENARIOS
from vo_gym.sim.sensing import Lidar, exact_directions, exact_geometry, pymunk_scan


def _space(scenario):
    """A pymunk space with the scenario's obstacles and walls (no robot)."""
    space = pymunk.Space()
    for c, r in zip(scenario.centers, scenario.radii):
        b = pymunk.Body(body_type=pymunk.Body.STATIC)
        b.position = (float(c[0]), float(c[1]))
        space.add(b, pymunk.Circle(b, float(r)))
    if scenario.bounds is not None:
        xmin, ymin, xmax, ymax = scenario.bounds
        pts = [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]
        for k in range(4):
            space.add(pymunk.Segment(space.static_body, pts[k], pts[(k + 1) % 4], 0.0))
    return space


def _lists(sc):
    return sc.centers[:, 0].tolist(), sc.centers[:, 1].tolist(), sc.radii.tolist()


def _free_points(sc, rng, k, clearance=0.05):
    xmin, ymin, xmax, ymax = sc.bounds
    out = []
    while len(out) < k:
        p = rng.uniform((xmin + 0.2, ymin + 0.2), (xmax - 0.2, ymax - 0.2))
        if (np.hypot(*(sc.centers - p).T) - sc.radii).min() > clearance:
            out.append((float(p[0]), float(p[1])))
    return out


# -- exact geometry ----------------------------------------------------------------------------------


def test_exact_geometry_is_the_planners_arithmetic():
    rng = np.random.default_rng(0)
    c = rng.uniform(-3, 3, (7, 2))
    r = rng.uniform(0, 0.4, 7)
    for _ in range(50):
        px, py = rng.uniform(-3, 3, 2).tolist()
        ex, ey, dist, rho = exact_geometry(px, py, c[:, 0].tolist(), c[:, 1].tolist(), r.tolist())
        # the planner's operations on arrays: e = p - c, sqrt(ex*ex + ey*ey), rho = dist - r, e * (1/dist)
        exn = px - c[:, 0]
        eyn = py - c[:, 1]
        distn = np.sqrt(exn * exn + eyn * eyn)
        assert ex == exn.tolist() and ey == eyn.tolist()
        assert dist == distn.tolist()
        assert rho == (distn - r).tolist()
        ux, uy = exact_directions(ex, ey, dist)
        assert ux == (exn * (1.0 / distn)).tolist() and uy == (eyn * (1.0 / distn)).tolist()
        rho_core, grad = obstacle_geometry(np.array([px, py]), c, r)
        np.testing.assert_allclose(rho, rho_core, atol=1e-15)
        np.testing.assert_allclose(np.stack((ux, uy), 1), grad, atol=1e-15)


def test_exact_directions_on_a_centre_is_zero():
    ux, uy = exact_directions([0.0, 1.0], [0.0, 0.0], [0.0, 1.0])
    assert ux == [0.0, 1.0] and uy == [0.0, 0.0]


# -- the lidar: agreement with pymunk's segment queries ---------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_lidar_matches_pymunk_segment_queries(seed):
    """Each beam's echo is the nearest surface in its sector: the limit of many thin rays (pymunk)."""
    rng = np.random.default_rng(seed)
    lidar = Lidar(90, 4.0)
    for _ in range(3):
        sc = random_scenario(rng, 10)
        lidar.set_walls(sc.bounds)
        space = _space(sc)
        cx, cy, r = _lists(sc)
        for px, py in _free_points(sc, rng, 3):
            ex, ey, dist, rho = exact_geometry(px, py, cx, cy, r)
            reading = lidar.scan(ex, ey, dist, rho, r, lidar.wall_ranges(px, py))
            ref = pymunk_scan(space, px, py, lidar, rays_per_beam=33)
            assert np.all(reading.ranges <= ref + 1e-9)  # a limit from above
            np.testing.assert_allclose(reading.ranges, ref, atol=2e-4)
            assert np.all((reading.ranges >= 0) & (reading.ranges <= lidar.max_range))


def test_lidar_axis_rays_hit_where_pymunk_says():
    """A beam's axis ray (one pymunk query) can only be farther than the whole sector's echo."""
    rng = np.random.default_rng(5)
    sc = random_scenario(rng, 10)
    lidar = Lidar(180, 4.0)
    lidar.set_walls(sc.bounds)
    space = _space(sc)
    cx, cy, r = _lists(sc)
    for px, py in _free_points(sc, rng, 4):
        ex, ey, dist, rho = exact_geometry(px, py, cx, cy, r)
        reading = lidar.scan(ex, ey, dist, rho, r, lidar.wall_ranges(px, py))
        axis = pymunk_scan(space, px, py, lidar, rays_per_beam=1)
        assert np.all(reading.ranges <= axis + 1e-9)


# -- the lidar: obstacle distances and directions ----------------------------------------------------


def test_lidar_nearest_obstacle_within_a_centimetre_on_random_scenarios():
    """The issue's requirement: circles of radius >= 0.1 m, default lidar, nearest obstacle within 1 cm."""
    rng = np.random.default_rng(2)
    lidar = Lidar()  # the env's default: 90 beams, 4 m
    worst = 0.0
    for _ in range(20):
        sc = random_scenario(rng, 10, radius_range=(0.1, 0.4))
        lidar.set_walls(sc.bounds)
        cx, cy, r = _lists(sc)
        for px, py in _free_points(sc, rng, 10):
            ex, ey, dist, rho = exact_geometry(px, py, cx, cy, r)
            reading, srho, ux, uy = lidar.sense(ex, ey, dist, rho, r, lidar.wall_ranges(px, py))
            i = int(np.argmin(rho))
            if rho[i] < lidar.max_range:
                worst = max(worst, abs(reading.obstacle_range[i] - rho[i]))
                assert min(srho) == pytest.approx(min(rho), abs=0.01)
    assert worst <= 0.01
    assert worst == 0.0  # in fact exact: the nearest point lies in the sector of the centre direction


def test_lidar_directions_within_half_a_beam():
    rng = np.random.default_rng(3)
    lidar = Lidar(90, 4.0)
    for _ in range(10):
        sc = random_scenario(rng, 10)
        cx, cy, r = _lists(sc)
        for px, py in _free_points(sc, rng, 5):
            ex, ey, dist, rho = exact_geometry(px, py, cx, cy, r)
            reading = lidar.scan(ex, ey, dist, rho, r)
            ux, uy = exact_directions(ex, ey, dist)
            for i, k in enumerate(reading.obstacle_beam):
                if k < 0:
                    continue
                # the beam points from the robot towards the obstacle: opposite to grad rho
                cosang = -(lidar.cos[k] * ux[i] + lidar.sin[k] * uy[i])
                if reading.obstacle_range[i] == rho[i]:  # seen at its centre direction
                    assert math.acos(min(1.0, cosang)) <= 0.5 * lidar.width + 1e-12


def test_lidar_sees_the_paper_point_obstacle_at_its_distance():
    """paper-a3's obstacle is a point: along the planner's path it is seen, by one beam, exactly."""
    sc = PAPER_SCENARIOS["paper-a3"]
    path = rollout(sc, RobotConfig(), 0.48).path(0)
    lidar = Lidar(90, 4.0)
    cx, cy, r = _lists(sc)
    for px, py in path[:-1].tolist():
        ex, ey, dist, rho = exact_geometry(px, py, cx, cy, r)
        reading, srho, ux, uy = lidar.sense(ex, ey, dist, rho, r)
        if rho[0] < lidar.max_range:
            assert srho == [rho[0]]
            k = reading.obstacle_beam[0]
            assert np.sum(reading.ranges < lidar.max_range) in (1, 2)  # one beam (two on a boundary)
            assert reading.ranges[k] == rho[0]
            true = math.atan2(-ey[0], -ex[0])
            err = abs(math.remainder(lidar.angles[k] - true, 2 * math.pi))
            assert err <= 0.5 * lidar.width + 1e-12
            assert math.hypot(ux[0], uy[0]) == pytest.approx(1.0)
        else:
            assert srho == [] and reading.obstacle_beam == [-1]


def test_lidar_out_of_range_obstacles_are_unseen():
    lidar = Lidar(90, 2.0)
    ex, ey, dist, rho = exact_geometry(0.0, 0.0, [3.0, 1.0], [0.0, 0.0], [0.5, 0.2])
    reading, srho, ux, uy = lidar.sense(ex, ey, dist, rho, [0.5, 0.2])
    assert reading.obstacle_range[0] == math.inf and reading.obstacle_beam[0] == -1
    assert reading.obstacle_range[1] == pytest.approx(0.8)
    assert srho == [pytest.approx(0.8)] and ux == [pytest.approx(-1.0)]
    assert reading.seen.tolist() == [False, True]


def test_lidar_hidden_obstacles():
    """An obstacle behind another is hidden; one partly behind is measured by its unhidden sectors."""
    lidar = Lidar(90, 4.0)
    # obstacle 1 (big, at 1 m) hides obstacle 0 (small, at 3 m) completely
    ex, ey, dist, rho = exact_geometry(0.0, 0.0, [3.0, 1.0], [0.0, 0.0], [0.1, 0.4])
    reading = lidar.scan(ex, ey, dist, rho, [0.1, 0.4])
    assert reading.obstacle_beam[0] == -1 and reading.obstacle_range[0] == math.inf
    assert reading.obstacle_range[1] == pytest.approx(0.6)
    # a thin obstacle in front of the centre of a wide one: the wide one is seen off-centre
    radii = [1.0, 0.02]
    ex, ey, dist, rho = exact_geometry(0.0, 0.0, [3.0, 1.0], [0.0, 0.0], radii)
    reading = lidar.scan(ex, ey, dist, rho, radii)
    assert reading.obstacle_range[1] == pytest.approx(0.98)
    k = reading.obstacle_beam[0]
    assert k not in (-1, 0)
    assert reading.obstacle_range[0] > rho[0]  # farther than its true (hidden) nearest point
    assert reading.ranges[k] == reading.obstacle_range[0]
    assert reading.obstacle_range[0] < rho[0] + 0.05


def test_lidar_inside_an_obstacle_reads_zero():
    lidar = Lidar(36, 4.0)
    ex, ey, dist, rho = exact_geometry(0.05, 0.0, [0.0, 2.0], [0.0, 0.0], [0.2, 0.3])
    reading, srho, ux, uy = lidar.sense(ex, ey, dist, rho, [0.2, 0.3])
    assert np.all(reading.ranges == 0.0)
    assert reading.obstacle_range == [0.0, math.inf]
    assert srho == [0.0]


def test_lidar_walls():
    lidar = Lidar(8, 10.0)  # beams every 45 degrees, sectors of 45 degrees
    lidar.set_walls((-1.0, -2.0, 3.0, 2.0))
    w = lidar.wall_ranges(0.0, 0.0)
    # beam 0 (east) faces x = 3 perpendicularly; beam 2 (north) y = 2; beam 4 (west) x = -1; 6 south
    assert w[0] == pytest.approx(3.0) and w[2] == pytest.approx(2.0)
    assert w[4] == pytest.approx(1.0) and w[6] == pytest.approx(2.0)
    # beam 1 (north-east, sector 22.5..67.5 deg): nearest wall point at the sector edge 67.5 deg on y = 2
    assert w[1] == pytest.approx(min(3.0 / math.cos(math.radians(22.5)), 2.0 / math.cos(math.radians(22.5))))
    # walls are not obstacles: they end the beams but give no rho
    reading, srho, _, _ = lidar.sense([], [], [], [], [], list(w))
    assert srho == [] and reading.ranges.tolist() == pytest.approx(w)
    lidar.set_walls(None)
    assert lidar.wall_ranges(0.0, 0.0) == [10.0] * 8


def test_lidar_walls_clip_to_range_and_zero():
    lidar = Lidar(16, 1.0)
    lidar.set_walls((-5.0, -5.0, 5.0, 5.0))
    assert lidar.wall_ranges(0.0, 0.0) == [1.0] * 16
    w = lidar.wall_ranges(6.0, 0.0)  # outside the arena: beams start on a wall
    assert min(w) == 0.0 and all(np.isfinite(w))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_beams": 3}, "lidar_beams"),
        ({"n_beams": 90.5}, "lidar_beams"),
        ({"n_beams": float("nan")}, "lidar_beams"),
        ({"n_beams": "90"}, "lidar_beams"),
        ({"max_range": 0.0}, "lidar_range"),
        ({"max_range": float("inf")}, "lidar_range"),
        ({"max_range": -1}, "lidar_range"),
    ],
)
def test_lidar_bad_arguments(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Lidar(**kwargs)


def test_pymunk_scan_ignores_filtered_robot():
    lidar = Lidar(12, 3.0)
    space = pymunk.Space()
    robot = pymunk.Body(1.0, float("inf"))
    shape = pymunk.Circle(robot, 0.15)
    shape.filter = pymunk.ShapeFilter(group=1)
    space.add(robot, shape)
    out = pymunk_scan(space, 0.0, 0.0, lidar, shape_filter=pymunk.ShapeFilter(group=1))
    assert np.all(out == 3.0)
