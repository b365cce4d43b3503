"""The constant-step planner, batched over lam: the paper's claims and the equivalences."""

import numpy as np
import pytest

from vo_gym import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, Scenario, path_fitness, rollout

ROBOT = RobotConfig(diameter=0.3, step=0.1, margin=0.113)


def test_gnron_classic_apf_stops_at_the_local_minimum():
    r = RobotConfig(diameter=0.2, step=0.1, margin=0.05)
    res = rollout("paper-a1", r, None)
    assert not res.reached[0] and res.fitness[0] == np.inf
    p = res.path(0)
    assert np.all(p[:, 1] == 0)  # stays on the line
    # it never passes the local minimum at x = 2.5 and ends within one step of it
    assert p[:, 0].max() <= 2.5 + 1e-9
    assert abs(p[-1, 0] - 2.5) <= r.step + 1e-9
    assert np.linalg.norm(p[-1] - res.scenario.goal) > 0.45


@pytest.mark.parametrize("lam", [0.05, 0.25, 0.5, 0.75, 1.0])
def test_gnron_with_the_virtual_obstacle_reaches_the_goal(lam):
    r = RobotConfig(diameter=0.2, step=0.1, margin=0.05)
    res = rollout("paper-a1", r, [lam])
    assert res.reached[0] and not res.collided[0]
    np.testing.assert_array_equal(res.path(0)[-1], [3.0, 0.0])
    # it moves towards the goal at every step (no oscillation)
    assert np.all(np.diff(res.path(0)[:, 0]) > 0)


def test_test_case_closest_approach_grows_with_lambda():
    lams = np.round(np.arange(0.3, 0.7001, 0.02), 2)
    res = rollout("paper-a3", ROBOT, lams)
    assert res.reached.all()
    assert np.all(np.diff(res.min_clearance) > 0)


def test_lambda_zero_goes_straight_to_the_goal():
    res = rollout("paper-a3", ROBOT, [0.0])
    p = res.path(0)
    assert res.reached[0]
    # straight up to the obstacle's faint repulsion before the virtual obstacle is in range
    assert np.abs(p[:, 1]).max() < 1e-4
    assert res.length[0] == pytest.approx(2.5, abs=1e-6)
    assert res.collided[0]  # it runs over the obstacle: what small lam means
    assert res.steps[0] in (24, 25)


def test_large_lambda_is_a_longer_detour():
    res = rollout("paper-a3", ROBOT, [0.4, 0.6, 0.9])
    assert np.all(np.diff(res.length) > 0)


def test_path_bookkeeping():
    res = rollout("paper-a3", ROBOT, [0.2, 0.5, 0.9])
    for i in range(3):
        p = res.path(i)
        assert len(p) == res.n_points[i]
        np.testing.assert_array_equal(p[0], [-2.0, 0.0])
        np.testing.assert_array_equal(p[-1], [0.5, 0.0])
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        np.testing.assert_allclose(seg[:-1], ROBOT.step, rtol=1e-12)
        assert seg[-1] <= ROBOT.step + 1e-12
        assert res.length[i] == pytest.approx(seg.sum(), abs=1e-12)


def test_batched_equals_one_lambda_at_a_time():
    lams = np.concatenate([[0.0], np.linspace(0.01, 1.2, 37)])
    batch = rollout("paper-a3", ROBOT, lams)
    for i, lam in enumerate(lams):
        one = rollout("paper-a3", ROBOT, [lam])
        for name in ("reached", "collided", "stuck", "steps"):
            assert getattr(one, name)[0] == getattr(batch, name)[i], name
        for name in ("length", "min_safe", "alphapath", "d", "fitness"):
            np.testing.assert_allclose(getattr(one, name)[0], getattr(batch, name)[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(one.path(0), batch.path(i), rtol=0, atol=1e-12)


def test_batched_fitness_equals_the_fitness_of_its_paths():
    sc = Scenario(
        name="three", start=[-2.0, 0.3], goal=[2.0, -0.2],
        centers=[[0.0, 0.0], [1.0, 0.6], [-1.0, -0.5]], radii=[0.2, 0.1, 0.0],
    )
    lams = np.linspace(0.0, 1.0, 41)
    res = rollout(sc, ROBOT, lams)
    assert res.reached.any()
    for i in range(len(lams)):
        t = path_fitness(res.path(i), sc.centers, sc.radii, ROBOT, reached=bool(res.reached[i]))
        assert t.alphapath == pytest.approx(res.alphapath[i], abs=1e-12)
        assert t.d == pytest.approx(res.d[i], abs=1e-12)
        assert t.min_safe == pytest.approx(res.min_safe[i], abs=1e-12)
        assert t.fitness == res.fitness[i] or abs(t.fitness - res.fitness[i]) <= 1e-12


def test_record_paths_false_gives_the_same_scores():
    a = rollout("paper-a3", ROBOT, np.linspace(0, 1, 11))
    b = rollout("paper-a3", ROBOT, np.linspace(0, 1, 11), record_paths=False)
    np.testing.assert_array_equal(a.fitness, b.fitness)
    with pytest.raises(ValueError, match="record_paths"):
        b.path(0)


def test_no_obstacles_is_a_straight_line_with_zero_fitness():
    sc = Scenario(name="empty", start=[0, 0], goal=[1.0, 1.0])
    res = rollout(sc, ROBOT, [0.0, 0.5])
    assert res.reached.all()
    np.testing.assert_array_equal(res.alphapath, 0.0)
    np.testing.assert_array_equal(res.fitness, 0.0)


def test_budget_runs_out():
    res = rollout("paper-a3", ROBOT, [0.5], planner=PlannerConfig(max_steps=5))
    assert not res.reached[0] and res.steps[0] == 5 and res.fitness[0] == np.inf
    assert np.isfinite(res.d[0]) and np.isfinite(res.alphapath[0])


def test_start_within_a_step_of_the_goal():
    sc = Scenario(name="near", start=[0, 0], goal=[0.05, 0.0], centers=[[1.0, 1.0]], radii=[0.1])
    res = rollout(sc, ROBOT, [0.5])
    assert res.reached[0] and res.steps[0] == 0
    np.testing.assert_array_equal(res.path(0), [[0, 0], [0.05, 0]])


def test_field_gains_change_the_path():
    a = rollout("paper-a3", ROBOT, [0.5])
    b = rollout("paper-a3", ROBOT, [0.5], field=FieldConfig(eta=3.0))
    assert b.min_clearance[0] > a.min_clearance[0]


def test_robot_inside_a_circle_is_pushed_out_without_nan():
    sc = Scenario(name="squeeze", start=[-1.0, 0.0], goal=[1.0, 0.0], centers=[[0.0, 0.02]], radii=[0.3])
    res = rollout(sc, ROBOT, np.linspace(0, 1, 21))
    for name in ("length", "min_safe", "alphapath", "d"):
        assert np.all(np.isfinite(getattr(res, name)))
    assert res.collided[0]  # lam = 0 drives straight through


def test_fitness_weights_apply():
    a = rollout("paper-a3", ROBOT, [0.5])
    b = rollout("paper-a3", ROBOT, [0.5], fitness=FitnessConfig(w1=2.0, w2=0.5))
    assert b.fitness[0] == pytest.approx(2 * a.alphapath[0] + 0.5 * a.d[0])


@pytest.mark.parametrize("lam", [-0.1, np.nan, np.inf, [0.2, -1.0], [], "x"])
def test_bad_lambda(lam):
    with pytest.raises(ValueError, match="lam"):
        rollout("paper-a3", ROBOT, lam)


def test_bad_robot_argument():
    with pytest.raises(ValueError, match="robot"):
        rollout("paper-a3", {"diameter": 0.3}, [0.5])
