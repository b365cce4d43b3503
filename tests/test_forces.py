"""The field of docs/model.md: forces, the virtual obstacle, the controller's direction."""

import numpy as np
import pytest

from vo_gym.core.config import FieldConfig
from vo_gym.core.forces import (
    attraction,
    attractive_potential,
    lambda_weights,
    obstacle_geometry,
    repulsion,
    repulsive_potential,
    step_direction,
    total_force,
    virtual_obstacle_distance,
    virtual_obstacle_force,
    virtual_obstacle_position,
)

GOAL = np.array([0.5, 0.0])
CENTERS = np.array([[0.0, 0.1], [1.0, 1.0]])
RADII = np.array([0.0, 0.2])


def _direction(q, lam, field=FieldConfig()):
    q = np.atleast_2d(q)
    rho, grad = obstacle_geometry(q, CENTERS, RADII)
    dg = GOAL - q
    cf, cv = lambda_weights(None if lam is None else np.full(len(q), lam))
    return step_direction(dg, np.hypot(dg[:, 0], dg[:, 1]), rho, grad, cf, cv, field)


def test_attraction_and_repulsion_by_hand():
    q = np.array([[-1.0, 0.1]])
    np.testing.assert_allclose(attraction(q, GOAL, zeta=2.0), [[3.0, -0.2]])
    rho, grad = obstacle_geometry(q, CENTERS[:1], RADII[:1])
    assert rho[0, 0] == pytest.approx(1.0)
    np.testing.assert_allclose(grad[0, 0], [-1.0, 0.0])
    # eta (1/rho - 1/rho0) / rho^2 = 1 * (1 - 0.5) / 1 along grad
    np.testing.assert_allclose(repulsion(rho, grad, eta=1.0, rho0=2.0), [[-0.5, 0.0]])
    # beyond rho0 there is no repulsion
    far = np.array([[-3.0, 0.1]])
    rho, grad = obstacle_geometry(far, CENTERS[:1], RADII[:1])
    np.testing.assert_array_equal(repulsion(rho, grad), [[0.0, 0.0]])


def test_circle_obstacle_distance_is_to_its_surface():
    rho, grad = obstacle_geometry(np.array([1.0, 0.5]), CENTERS[1:], RADII[1:])
    assert rho[0] == pytest.approx(0.5 - 0.2)
    np.testing.assert_allclose(grad[0], [0.0, -1.0])


def test_forces_are_minus_gradients_of_the_potentials():
    q = np.array([-0.7, 0.35])
    h = 1e-6

    def u(p):
        rho, _ = obstacle_geometry(p, CENTERS, RADII)
        return attractive_potential(p, GOAL) + repulsive_potential(rho)

    num = -np.array([(u(q + e) - u(q - e)) / (2 * h) for e in np.eye(2) * h])
    np.testing.assert_allclose(total_force(q, GOAL, CENTERS, RADII, None), num, rtol=1e-6)


def test_virtual_obstacle_stands_behind_the_robot_and_pushes_to_the_goal():
    q = np.array([[-1.0, 0.0]])
    rho_min = np.array([1.0 - 0.0])  # not used for the position
    rho_vo = virtual_obstacle_distance(np.array([1.5]), rho_min)
    assert rho_vo[0] == pytest.approx(1.25)
    pos = virtual_obstacle_position(q, GOAL, rho_vo)
    np.testing.assert_allclose(pos, [[-2.25, 0.0]])
    f = virtual_obstacle_force(q, GOAL, rho_min, np.array([0.5]))
    # (1/0.5^3) (1/1.25 - 1/2) / 1.25^2 towards the goal
    np.testing.assert_allclose(f, [[8 * (0.8 - 0.5) / 1.5625, 0.0]])
    with pytest.raises(ValueError, match="lam"):
        virtual_obstacle_force(q, GOAL, rho_min, np.array([0.0]))


def test_step_direction_equals_the_normalised_total_force():
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, (50, 2))
    q = q[obstacle_geometry(q, CENTERS, RADII)[0].min(axis=1) > 0.05]
    for lam in (0.05, 0.3, 0.7, 1.0, 2.5, None):
        f = total_force(q, GOAL, CENTERS, RADII, None if lam is None else np.full(len(q), lam))
        expected = f / np.linalg.norm(f, axis=1, keepdims=True)
        got, stuck = _direction(q, lam)
        assert not stuck.any()
        np.testing.assert_allclose(got, expected, atol=1e-12)


def test_lambda_zero_is_the_limit_straight_to_the_goal():
    q = np.array([[-1.0, 0.05], [0.2, -0.1]])
    got, _ = _direction(q, 0.0)
    dg = GOAL - q
    np.testing.assert_allclose(got, dg / np.linalg.norm(dg, axis=1, keepdims=True), atol=1e-15)
    tiny, _ = _direction(q, 1e-150)  # lam**3 underflows: still the limit, no NaN
    np.testing.assert_allclose(tiny, got, atol=1e-15)
    near, _ = _direction(q, 1e-4)
    np.testing.assert_allclose(near, got, atol=1e-8)


def test_lambda_zero_out_of_range_falls_back_to_the_field():
    # far from everything (rho_vo > rho0) the virtual obstacle is off, lam = 0 or not
    q = np.array([[-5.0, 0.0]])
    got, _ = _direction(q, 0.0)
    expected, _ = _direction(q, 0.5)
    np.testing.assert_allclose(got, expected)
    assert np.all(np.isfinite(got))


def test_huge_lambda_is_the_classic_field():
    q = np.array([[-1.0, 0.3]])
    np.testing.assert_allclose(_direction(q, 1e200)[0], _direction(q, None)[0], atol=1e-15)


def test_exact_zero_force_is_reported_stuck():
    # on the GNRON line at x = 2.5 attraction and repulsion cancel exactly
    q = np.array([[2.5, 0.0]])
    centers, radii, goal = np.array([[3.5, 0.0]]), np.array([0.0]), np.array([3.0, 0.0])
    rho, grad = obstacle_geometry(q, centers, radii)
    dg = goal - q
    cf, cv = lambda_weights(None)
    d, stuck = step_direction(dg, np.hypot(*dg.T), rho, grad, cf, cv, FieldConfig())
    assert stuck.all() and np.all(d == 0)
