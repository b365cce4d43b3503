"""What DWA reads of the obstacles (vo_gym.core.clearance): exact distances, walls, distance fields and the
atlas that reads many of them, against the distance field's own lookup and the exact distances."""

import math

import numpy as np

from vo_gym.core.clearance import (
    FieldAtlas,
    ScenarioClearance,
    box_clearance,
    circle_clearance,
    clearance_field,
    uses_field,
)
from vo_gym.core.generators import random_scenario
from vo_gym.core.global_path import distance_field
from vo_gym.core.scenarios import Scenario, get_scenario


def test_circle_and_box_clearance_by_hand():
    c = circle_clearance(np.array([0.0, 3.0]), np.array([0.0, 4.0]), [0.0, 3.0], [1.0, 0.0], [0.5, 1.0])
    np.testing.assert_allclose(c, [0.5, 3.0])  # (0, 0): 1 - 0.5 and 3 - 1; (3, 4): 4 - 1 and 5 - 0.5
    assert circle_clearance(1.0, 2.0, [], [], []) == math.inf
    # circles per row; an absent one has radius -inf
    cx, cy, r = np.array([[0.0, 9.0], [5.0, 0.0]]), np.zeros((2, 2)), np.array([[0.1, -np.inf], [0.2, 0.3]])
    x = np.array([[1.0, 2.0], [5.0, 4.0]])
    np.testing.assert_allclose(circle_clearance(x, np.zeros((2, 2)), cx, cy, r), [[0.9, 1.9], [-0.2, 0.8]])
    b = box_clearance(np.array([0.5, -0.5, 0.9]), np.array([0.5, 0.2, 0.3]), (0.0, 0.0, 1.0, 2.0))
    np.testing.assert_allclose(b, [0.5, -0.5, 0.1])
    assert np.all(box_clearance([0.0, 1e9], [0.0, 0.0], None) == math.inf)
    per_row = np.array([[0.0, 0.0, 1.0, 1.0], [-10.0, -10.0, 10.0, 10.0]])
    np.testing.assert_allclose(
        box_clearance(np.array([[0.5], [0.5]]), np.zeros((2, 1)), per_row), [[0.0], [9.5]]
    )


def test_which_scenarios_read_a_field():
    assert not uses_field(get_scenario("paper-a3"))
    assert not uses_field(random_scenario(np.random.default_rng(0), 10))
    assert uses_field(get_scenario("barn:0"))
    assert not uses_field(Scenario(name="empty", start=(0, 0), goal=(1, 0)))


def test_the_atlas_reads_each_field_as_the_distance_field_does():
    rng = np.random.default_rng(0)
    scs = [get_scenario("barn:5"), get_scenario("paper-a3"), get_scenario("barn:80")]
    fields = [distance_field(sc, h) for sc, h in zip(scs, (0.025, 0.05, 0.04))]
    atlas = FieldAtlas()
    slots = [atlas.slot(f) for f in fields]
    assert slots == [0, 1, 2] and atlas.slot(fields[1]) == 1 and len(atlas) == 3
    x = rng.uniform(-7.0, 3.0, (3, 500))
    y = rng.uniform(-3.0, 16.0, (3, 500))
    got = atlas.lookup(x, y, np.array(slots))
    for k, f in enumerate(fields):
        # float32 values: within 1e-7 of themselves
        np.testing.assert_allclose(got[k], f.clearance_at(x[k], y[k]), rtol=2e-7, atol=1e-9)
    # the cached grid of DWA's resolution reads as that field
    g = clearance_field(scs[0])
    assert g is clearance_field(scs[0]) and g.values.dtype == np.float32 and g.resolution == 0.025
    np.testing.assert_allclose(g.at(x[0], y[0]), fields[0].clearance_at(x[0], y[0]), rtol=2e-7, atol=1e-9)


def test_the_field_is_within_a_cell_of_the_exact_distance_on_barn():
    sc = get_scenario("barn:10")
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-4.5, 0.0, 20000), rng.uniform(0.0, 10.0, 20000)
    exact = circle_clearance(x, y, sc.centers[:, 0], sc.centers[:, 1], sc.radii)
    field = clearance_field(sc).at(x, y)
    near = (exact > 0.05) & (exact < 1.0)
    err = (field - exact)[near]
    assert err.max() <= 1e-6 and err.min() >= -0.025  # never more, at most a cell less


def test_scenario_clearance_mixes_fields_circles_walls_and_moving_circles():
    rng = np.random.default_rng(2)
    barn, rnd, paper = get_scenario("barn:1"), random_scenario(rng, 6), get_scenario("paper-a2")
    cl = ScenarioClearance()
    rows = cl.rows_for([barn, rnd, paper, barn])
    cl.set(rows)
    x = rng.uniform(-3.0, 3.0, (4, 7, 3))
    y = rng.uniform(-3.0, 3.0, (4, 7, 3))
    got = cl(x, y, np.arange(4))
    f = clearance_field(barn)
    np.testing.assert_array_equal(got[0], f.at(x[0], y[0]))
    np.testing.assert_array_equal(got[3], f.at(x[3], y[3]))
    walls = box_clearance(x[1], y[1], rnd.bounds)
    exact = circle_clearance(x[1], y[1], rnd.centers[:, 0], rnd.centers[:, 1], rnd.radii)
    np.testing.assert_array_equal(got[1], np.minimum(exact, walls))
    np.testing.assert_array_equal(
        got[2], circle_clearance(x[2], y[2], paper.centers[:, 0], paper.centers[:, 1], paper.radii)
    )
    # rows in any order, repeated
    np.testing.assert_array_equal(cl(x[[2, 0]], y[[2, 0]], np.array([2, 0])), got[[2, 0]])
    # moving circles are read exactly besides
    moving = (np.full((4, 1), 0.5), np.full((4, 1), 0.5), np.array([[0.2], [0.2], [-np.inf], [0.2]]))
    cl.set(rows, moving)
    extra = circle_clearance(x, y, *moving)
    np.testing.assert_array_equal(cl(x, y, np.arange(4)), np.minimum(got, extra))
