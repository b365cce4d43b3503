"""The global path on a grid: the distance field, the planner (on hand-made scenes, BARN and maps), its
errors, and the lookahead point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vo_gym.core import global_path as gp
from vo_gym.core.barn import BARN_TEST_WORLDS, JACKAL_DIAMETER, barn_world, optimal_length
from vo_gym.core.global_path import GlobalPath, distance_field, lookahead, plan_global_path
from vo_gym.core.scenarios import Scenario, get_scenario

R_JACKAL = JACKAL_DIAMETER / 2


def _true_clearance(sc: Scenario, pts: np.ndarray) -> np.ndarray:
    return (np.hypot(*(pts[:, None, :] - sc.centers[None]).transpose(2, 0, 1)) - sc.radii).min(axis=1)


def _wall_with_gap() -> Scenario:
    """A wall of circles (r 0.1, every 0.1 m) along y = 0 from x = -3 to 3, with a gap between the circles
    at x = 0.9 and x = 1.9 (free from x = 1.0 to 1.8)."""
    xs = np.round(np.arange(-3.0, 3.0001, 0.1), 10)
    xs = xs[(xs <= 0.9) | (xs >= 1.9)]
    return Scenario(
        name="gap",
        start=[0.0, -2.0],
        goal=[0.0, 2.0],
        centers=np.column_stack((xs, np.zeros_like(xs))),
        radii=np.full(len(xs), 0.1),
    )


# -- the distance field ----------------------------------------------------------------------------


def test_distance_field_is_within_a_cell_of_the_exact_clearance():
    sc = Scenario(name="c", start=[-2, 0], goal=[2, 0], centers=[[0.0, 0.3], [1.0, -1.0]], radii=[0.5, 0.0])
    f = distance_field(sc, 0.05)
    assert f.resolution == 0.05 and f.origin == pytest.approx((-3.0, -2.0))  # the extent padded by 1 m
    assert f.shape == (76, 120)
    pts = np.random.default_rng(0).uniform([-2.5, -1.5], [2.5, 1.5], (5000, 2))
    exact = np.maximum(_true_clearance(sc, pts), 0.0)
    # within a cell and a quarter of a point (radius 0: its cell stands for it)
    assert np.abs(f.clearance_at(pts[:, 0], pts[:, 1]) - exact).max() <= 1.25 * 0.05
    # within half a cell of a circle larger than a cell
    one = sc.with_obstacles([[0.0, 0.3]], [0.5])
    inside = pts[np.abs(pts[:, 1]) < 0.9]  # where the grid of this scenario reaches (y -1.2..1.8)
    err = distance_field(one, 0.05).clearance_at(inside[:, 0], inside[:, 1]) - np.maximum(
        _true_clearance(one, inside), 0
    )
    assert np.abs(err).max() <= 0.5 * 0.05
    # obstacle cells are 0, free cells positive
    assert f.values[f.obstacles].max() == 0.0 and f.values[~f.obstacles].min() > 0
    assert float(f.clearance_at(0.0, 0.3)) == 0.0  # the circle's centre
    # beyond the grid: the nearest cell's value
    assert float(f.clearance_at(-100.0, 0.0)) == float(f.clearance_at(f.origin[0], 0.0))
    assert not f.values.flags.writeable


def test_distance_field_of_a_map_scenario_is_its_grid():
    sc = get_scenario("map:depot")
    f = distance_field(sc)
    assert f.resolution == sc.occupancy.resolution and f.shape == sc.occupancy.data.shape
    np.testing.assert_array_equal(f.obstacles, sc.occupancy.data == 100)
    # at a free cell's centre, the grid's clearance is half a cell more than the circles' (radius h / sqrt 2)
    rows, cols = np.nonzero(~f.obstacles)
    pick = np.random.default_rng(1).choice(len(rows), 200, replace=False)
    x, y = f.cell_to_world(rows[pick], cols[pick])
    pts = np.column_stack((x, y))
    np.testing.assert_allclose(
        f.values[rows[pick], cols[pick]],
        _true_clearance(sc, pts) + 0.05 * (1 / math.sqrt(2) - 0.5),
        atol=1e-9,
    )


def test_an_empty_scenario_has_no_obstacle_cells():
    sc = Scenario(name="e", start=[0, 0], goal=[3, 4])
    f = distance_field(sc, 0.1)
    assert not f.obstacles.any() and np.all(np.isinf(f.values))
    path = plan_global_path(sc, 0.2)
    assert path.length == pytest.approx(5.0)  # taut: the straight line
    np.testing.assert_allclose(path.points[:, 1], path.points[:, 0] * 4 / 3, atol=1e-12)


# -- the planner -----------------------------------------------------------------------------------


def test_start_and_goal_in_one_cell():
    sc = Scenario(name="near", start=[0.01, 0.01], goal=[0.02, 0.03])
    path = plan_global_path(sc, 0.1, resolution=0.05)
    np.testing.assert_array_equal(path.points, [[0.01, 0.01], [0.02, 0.03]])
    assert path.length == pytest.approx(math.hypot(0.01, 0.02))


def test_the_path_goes_through_the_gap():
    sc = _wall_with_gap()
    path = plan_global_path(sc, 0.15)
    crossing = path.points[np.argmin(np.abs(path.points[:, 1]))]
    assert 1.0 + 0.15 - 0.05 <= crossing[0] <= 1.8 - 0.15 + 0.05  # between the gap's sides, inflated
    np.testing.assert_array_equal(path.points[0], sc.start)
    np.testing.assert_array_equal(path.points[-1], sc.goal)
    # the shortest path wraps around the wall's end (centre (0.9, 0), inflated radius 0.25): two tangents
    # from A = (0, -2) and B = (0, 2) and the arc between them
    c, r = np.array([0.9, 0.0]), 0.25
    d = math.hypot(*(c - sc.start))
    tangent = math.sqrt(d * d - r * r)
    arc = 2 * (math.atan2(2.0, -0.9) - math.acos(r / d)) * r
    assert 2 * tangent + arc == pytest.approx(4.6263, abs=1e-4)
    assert path.length == pytest.approx(2 * tangent + arc, rel=0.01)
    assert _true_clearance(sc, path.points).min() >= 0.15 - 0.05  # the inflation, within a cell


def test_the_path_keeps_away_where_it_is_cheap_with_near_cost():
    sc = _wall_with_gap()
    short = plan_global_path(sc, 0.15)
    wide = plan_global_path(sc, 0.15, near_cost=20.0, cost_scaling=5.0)
    assert wide.length > short.length
    assert _true_clearance(sc, wide.points).min() > _true_clearance(sc, short.points).min() + 0.1


def test_taut_shortens_the_cell_path_and_spacing_holds():
    sc = _wall_with_gap()
    cells = plan_global_path(sc, 0.15, taut=False, spacing=0.05)
    taut = plan_global_path(sc, 0.15, spacing=0.05)
    assert taut.length < cells.length
    for p in (cells, taut):
        steps = np.hypot(*np.diff(p.points, axis=0).T)
        assert steps.max() <= 0.05 + 1e-9 and steps.min() > 0
        np.testing.assert_allclose(p.cumulative, np.concatenate(([0], np.cumsum(steps))), atol=1e-9)
        assert p.cumulative[-1] == p.length
        np.testing.assert_allclose(p.point_at(p.cumulative), p.points, atol=1e-9)


def test_barn_world_0_has_a_path_shorter_than_barns_reference():
    """BARN's L_opt follows the path its generator carved, which wanders across the field: on world 0 it
    is 13.59 m, while a shortest path for the Jackal is about 10.1 m (the straight line is 10 m)."""
    sc = barn_world(0)
    path = plan_global_path(sc, R_JACKAL)
    assert 10.0 < path.length < 0.8 * optimal_length(0)
    assert path.length == pytest.approx(10.13, abs=0.05)
    assert _true_clearance(sc, path.points).min() >= R_JACKAL - 0.05


def test_every_barn_test_world_has_a_path():
    lengths = []
    for i in BARN_TEST_WORLDS:
        sc = barn_world(i)
        path = plan_global_path(sc, R_JACKAL)
        assert 10.0 <= path.length <= optimal_length(i), i
        assert _true_clearance(sc, path.points).min() >= R_JACKAL - 0.05, i
        lengths.append(path.length / optimal_length(i))
    assert 0.7 < min(lengths) and max(lengths) < 1.0


def test_a_path_around_the_walls_of_a_map():
    sc = get_scenario("map:depot")
    path = plan_global_path(sc, 0.2)
    assert path.length >= math.dist(sc.start, sc.goal)
    occ = sc.occupancy
    assert not np.any(occ.value_at(path.points[:, 0], path.points[:, 1]) == 100)
    assert _true_clearance(sc, path.points).min() >= 0.2 - 0.05


# -- errors ----------------------------------------------------------------------------------------


def test_start_or_goal_inside_the_inflated_obstacles():
    sc = Scenario(
        name="s", start=[0.0, 0.0], goal=[5.0, 0.0], centers=[[0.4, 0.0], [5.0, 1.0]], radii=[0.2, 0.5]
    )
    with pytest.raises(ValueError) as exc:
        plan_global_path(sc, 0.25, margin=0.05)
    msg = str(exc.value)
    assert msg.startswith(
        "start [0.0, 0.0] lies inside the obstacles inflated by 0.3 m (robot radius 0.25 m + margin 0.05 m)"
    )
    assert "its clearance on the grid is 0.175 m, 0.125 m short" in msg
    with pytest.raises(ValueError, match=r"^goal \[5.0, 0.0\] lies inside the obstacles inflated by 0.55 m"):
        plan_global_path(sc.with_obstacles([[5.0, 1.0]], [0.5]), 0.55)


def test_no_path():
    ring = np.column_stack(
        (
            np.cos(np.linspace(0, 2 * np.pi, 60, endpoint=False)),
            np.sin(np.linspace(0, 2 * np.pi, 60, endpoint=False)),
        )
    )
    sc = Scenario(name="ring", start=[-3.0, 0.0], goal=[0.0, 0.0], centers=ring, radii=np.full(60, 0.06))
    with pytest.raises(ValueError) as exc:
        plan_global_path(sc, 0.1)
    assert str(exc.value) == (
        "no path from the start [-3.0, 0.0] to the goal [0.0, 0.0] of scenario 'ring' keeps 0.1 m "
        "(robot radius 0.1 m + margin 0 m) from the obstacles, on a grid of 0.05 m"
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"robot_radius": -0.1}, "robot_radius must be >= 0"),
        ({"robot_radius": 0.0}, r"robot_radius \+ margin must be > 0"),
        ({"robot_radius": math.nan}, "robot_radius must be finite"),
        ({"margin": -1.0}, "margin must be >= 0"),
        ({"spacing": 0.0}, "spacing must be > 0"),
        ({"resolution": -0.05}, "resolution must be > 0"),
        ({"near_cost": -1.0}, "near_cost must be >= 0"),
        ({"cost_scaling": 0.0}, "cost_scaling must be > 0"),
        ({"field": "grid"}, "field must be a DistanceField or None, got str"),
    ],
)
def test_bad_arguments(kwargs, message):
    args = {"robot_radius": 0.2, **kwargs}
    with pytest.raises(ValueError, match=message):
        plan_global_path("barn:0", **args)


def test_the_grid_is_capped():
    with pytest.raises(ValueError) as exc:
        distance_field("barn:0", 0.001)
    assert str(exc.value).startswith("the grid of scenario 'barn:0' at resolution 0.001 m would have")
    assert str(exc.value).endswith(
        f"more than {gp.MAX_GRID_CELLS:,} (vo_gym.core.global_path.MAX_GRID_CELLS): use a coarser resolution"
    )
    with pytest.raises(ValueError, match="MAX_GRID_CELLS"):
        plan_global_path("barn:0", 0.2, resolution=1e-4)


def test_a_shared_field_gives_the_same_path():
    sc = barn_world(6)
    field = distance_field(sc, 0.05, pad=2.0)
    a = plan_global_path(sc, R_JACKAL, field=field)
    b = plan_global_path(sc, R_JACKAL, field=field)
    np.testing.assert_array_equal(a.points, b.points)
    assert a.length == pytest.approx(plan_global_path(sc, R_JACKAL).length, rel=0.01)


# -- the lookahead point ---------------------------------------------------------------------------


def _path(points) -> GlobalPath:
    pts = np.asarray(points, dtype=np.float64)
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    return GlobalPath(points=pts, cumulative=cum, length=float(cum[-1]), inflation=0.1, resolution=0.05)


def test_lookahead_on_a_line():
    line = _path([[0, 0], [5, 0], [10, 0]])
    point, progress = lookahead(line, [1.5, 1.0], 0.0, 2.0)
    np.testing.assert_allclose(point, [3.5, 0.0])
    assert progress == 1.5
    # the projection is searched within 2 m (search) of the progress
    assert lookahead(line, [3.0, 1.0], 0.0, 2.0)[1] == 2.0
    assert lookahead(line, [3.0, 1.0], 0.0, 2.0, search=5.0)[1] == 3.0
    # progress never goes back: from progress 3, a robot at x = 1 projects onto x = 3
    point, progress = lookahead(line, [1.0, 0.0], 3.0, 2.0)
    np.testing.assert_allclose(point, [5.0, 0.0])
    assert progress == 3.0
    # only within search of the progress: from 3 with search 2, a robot at x = 8 projects onto 5
    point, progress = lookahead(line, [8.0, 0.5], 3.0, 1.0, search=2.0)
    np.testing.assert_allclose(point, [6.0, 0.0])
    assert progress == 5.0
    # clipped to the goal
    point, progress = lookahead(line, [9.5, 0.0], 9.0, 3.0)
    np.testing.assert_allclose(point, [10.0, 0.0])
    assert progress == 9.5


def test_lookahead_takes_the_present_stretch_of_a_path_that_comes_back():
    u = _path([[0, 0], [10, 0], [10, 1], [0, 1]])  # out along y = 0, back along y = 1 (length 21)
    # at (2, 0.5) both legs are 0.5 away; from progress 0 the window holds the first leg only
    point, progress = lookahead(u, [2.0, 0.5], 0.0, 1.0)
    assert progress == 2.0
    np.testing.assert_allclose(point, [3.0, 0.0])
    # a window over the whole path: the first of the tied legs
    assert lookahead(u, [2.0, 0.5], 0.0, 1.0, search=100.0)[1] == 2.0
    # on the way back (progress 15: x = 6 on the return leg), a robot at (2, 0.9) projects onto x = 4 with
    # search 2 (arc 17), onto x = 2 with search 10 (arc 19)
    assert lookahead(u, [2.0, 0.9], 15.0, 1.0, search=2.0)[1] == pytest.approx(17.0)
    point, progress = lookahead(u, [2.0, 0.9], 15.0, 1.0, search=10.0)
    assert progress == pytest.approx(19.0)
    np.testing.assert_allclose(point, [1.0, 1.0])


def test_lookahead_is_vectorised_over_rows():
    path = plan_global_path(barn_world(12), R_JACKAL)
    rng = np.random.default_rng(2)
    progress = rng.uniform(0, path.length, 64)
    pos = path.point_at(progress + rng.uniform(-0.5, 1.5, 64)) + rng.normal(0, 0.2, (64, 2))
    dist = rng.uniform(0, 2, 64)
    points, new = lookahead(path, pos, progress, dist)
    assert points.shape == (64, 2) and new.shape == (64,) and np.all(new >= progress)
    for k in range(64):
        p, s = lookahead(path, pos[k], progress[k], dist[k])
        np.testing.assert_array_equal(p, points[k])
        assert s == new[k]
    # the point lies on the path, dist ahead of the new progress (or at the goal)
    np.testing.assert_allclose(points, path.point_at(new + dist), atol=1e-12)


@pytest.mark.parametrize(
    "args, message",
    [
        (([0.0, 0.0, 0.0], 0.0, 1.0), r"position must be finite, of shape \(2,\) or \(m, 2\)"),
        (([math.nan, 0.0], 0.0, 1.0), "position must be finite"),
        (([0.0, 0.0], -1.0, 1.0), "progress must lie in 0..10"),
        (([0.0, 0.0], 11.0, 1.0), "progress must lie in 0..10"),
        (([0.0, 0.0], 0.0, -1.0), "distance must be finite and >= 0"),
        (
            ([[0.0, 0.0], [1.0, 0.0]], [0.0, 1.0, 2.0], 1.0),
            r"progress and distance must be scalars or of shape \(2,\)",
        ),
    ],
)
def test_lookahead_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        lookahead(_path([[0, 0], [10, 0]]), *args)
    with pytest.raises(ValueError, match="search must be >= 0"):
        lookahead(_path([[0, 0], [10, 0]]), [0.0, 0.0], 0.0, 1.0, search=-1.0)
