"""The paper's fitness on hand-built paths, worked out by hand."""

import numpy as np
import pytest

from vo_gym.core.config import FitnessConfig, RobotConfig
from vo_gym.core.fitness import (
    FitnessTracker,
    algorithm1,
    path_fitness,
    safe_values,
    turn_angles,
    window_mask,
)

PATH = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [3.0, 1.0]])
ONE = np.array([[1.0, 0.5]]), np.array([0.0])


def robot(margin):
    with pytest.warns(UserWarning):  # no matter: these robots are not stepping
        return RobotConfig(diameter=0.2, step=1.0, margin=margin)


def test_algorithm1():
    np.testing.assert_array_equal(algorithm1(np.array([-0.1, 0.0, 0.3]), 20.0), [-2.0, 0.0, 0.3])


def test_turns_by_hand():
    # +45 degrees then -45 degrees
    np.testing.assert_allclose(turn_angles(PATH), [np.pi / 4, -np.pi / 4])
    # a U-turn is pi, not -pi
    assert turn_angles(np.array([[0, 0], [1, 0], [0, 0.0]]))[0] == pytest.approx(np.pi)


def test_fitness_by_hand_outside_the_margin():
    r = robot(0.1)  # R + margin = 0.2
    safe = safe_values(PATH, *ONE, r)
    np.testing.assert_allclose(safe, [np.sqrt(1.25) - 0.2, 0.3, np.sqrt(1.25) - 0.2, np.sqrt(4.25) - 0.2])
    cfg = FitnessConfig(band=0.5)
    np.testing.assert_array_equal(window_mask(safe, 0.5), [False, True, False, False])
    t = path_fitness(PATH, *ONE, r, cfg)
    assert t.alphapath == pytest.approx(2 * (1 / 4) ** 2)  # (pi/4 / pi)^2 twice
    assert t.d == pytest.approx((0.3 / 2) ** 2)
    assert t.fitness == pytest.approx(0.125 + 0.0225)
    assert t.min_safe == pytest.approx(0.3)
    weighted = path_fitness(PATH, *ONE, r, FitnessConfig(band=0.5, w1=2.0, w2=3.0))
    assert weighted.fitness == pytest.approx(2 * 0.125 + 3 * 0.0225)


def test_fitness_by_hand_inside_the_margin_pays_w():
    r = robot(0.5)  # R + margin = 0.6: the point (1, 0) is 0.1 inside
    t = path_fitness(PATH, *ONE, r, FitnessConfig(band=0.5))
    assert t.d == pytest.approx((20 * -0.1 / 2) ** 2)
    assert t.min_safe == pytest.approx(-0.1)
    t5 = path_fitness(PATH, *ONE, r, FitnessConfig(band=0.5, w=5.0))
    assert t5.d == pytest.approx((5 * -0.1 / 2) ** 2)


def test_a_far_path_is_charged_for_its_closest_approach():
    far = np.array([[1.0, 5.0]]), np.array([0.0])
    t = path_fitness(PATH, *far, robot(0.1), FitnessConfig(band=0.5))
    closest = np.sqrt(17.0) - 0.2  # the point (2, 1)
    assert t.d == pytest.approx((closest / 2) ** 2)


def test_window_band_defaults_to_the_step():
    with pytest.warns(UserWarning):
        r = RobotConfig(diameter=0.2, step=0.7, margin=0.1)
    t = path_fitness(PATH, *ONE, r)  # band 0.7: (0,0) and (2,1) at 0.918 stay out; (1,0) in
    assert t.d == pytest.approx((0.3 / 2) ** 2)
    t2 = path_fitness(PATH, *ONE, r, FitnessConfig(band=1.0))  # now three points are in
    assert t2.d == pytest.approx(2 * ((np.sqrt(1.25) - 0.2) / 2) ** 2 + (0.3 / 2) ** 2)


def test_unreached_paths_get_infinite_fitness_but_finite_terms():
    t = path_fitness(PATH, *ONE, robot(0.1), FitnessConfig(band=0.5), reached=False)
    assert t.fitness == np.inf
    assert np.isfinite(t.alphapath) and np.isfinite(t.d)


def test_tracker_equals_path_fitness_point_by_point():
    r = robot(0.5)
    cfg = FitnessConfig(band=0.5)
    tr = FitnessTracker(r, cfg)
    safe = safe_values(PATH, *ONE, r)
    for k, (p, s) in enumerate(zip(PATH, safe)):
        tr.add(p, s)
        ref = path_fitness(PATH[: k + 1], *ONE, r, cfg)
        assert tr.partial_fitness() == pytest.approx(ref.fitness, abs=1e-12)
    assert tr.terms(True).fitness == pytest.approx(path_fitness(PATH, *ONE, r, cfg).fitness, abs=1e-12)


def test_bad_points():
    with pytest.raises(ValueError, match="points"):
        path_fitness(np.zeros((3, 3)), *ONE, robot(0.1))
    with pytest.raises(ValueError, match="finite"):
        path_fitness(np.array([[0, 0], [np.nan, 1.0]]), *ONE, robot(0.1))
