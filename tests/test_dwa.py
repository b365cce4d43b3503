"""The Dynamic Window Approach: its window, samples, admissibility, cost and choice, the fallback, the
vectorised kernel against the one-robot reference."""

import math

import numpy as np
import pytest

import vo_gym.core.dwa as dwa
from vo_gym.core.diffdrive import DiffDriveConfig, V, W, make_state, step
from vo_gym.core.dwa import (
    INFLATION_MAX_COST,
    DWAConfig,
    dwa_command,
    dwa_reference,
    dynamic_window,
    inflation_cost,
)

R = DWAConfig().robot_radius  # 0.215


def circles(centers, radii):
    """The exact clearance of circles: the distance from each position to the nearest circle's surface."""
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    r = np.asarray(radii, dtype=float).reshape(-1)

    def clearance(x, y):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if not len(r):
            return np.full(x.shape, np.inf)
        return (np.hypot(x[..., None] - c[:, 0], y[..., None] - c[:, 1]) - r).min(axis=-1)

    return clearance


FREE = circles(np.zeros((0, 2)), [])
SMALL = DWAConfig(
    vx_samples=3, vtheta_samples=5, sim_granularity=0.1, sim_time=1.0
)  # 4 x 6 samples of 5 points


def test_defaults_are_barns_base_local_planner():
    cfg = DWAConfig()
    barn = dict(
        max_vel_x=0.5, min_vel_x=0.1, max_vel_theta=1.57, acc_lim_x=10.0, acc_lim_theta=20.0, sim_time=2.0,
        sim_granularity=0.02, vx_samples=6, vtheta_samples=20, controller_frequency=20.0, pdist_scale=0.75,
        gdist_scale=1.0, occdist_scale=0.1, heading_lookahead=0.325, min_in_place_vel_theta=0.314,
        inflation_radius=0.30,
    )  # fmt: skip
    assert {k: getattr(cfg, k) for k in barn} == barn
    assert cfg.period == 0.05 and cfg.points == 50  # 0.5 m/s x 2 s / 0.02 m
    assert cfg.samples_per_robot == 7 * 21  # 6 speeds and the rotations, 20 rates and the straight one
    assert DWAConfig.from_dict(cfg.to_dict()) == cfg


def test_for_robot_copies_the_robots_limits():
    robot = DiffDriveConfig(max_speed=1.0, max_turn_rate=2.0, accel=3.0, turn_accel=4.0, period=0.1)
    cfg = DWAConfig.for_robot(robot, sim_time=1.5)
    assert (cfg.max_vel_x, cfg.max_vel_theta, cfg.acc_lim_x, cfg.acc_lim_theta) == (1.0, 2.0, 3.0, 4.0)
    assert cfg.controller_frequency == pytest.approx(10.0) and cfg.sim_time == 1.5 and cfg.min_vel_x == 0.1
    assert DWAConfig.for_robot(DiffDriveConfig(min_speed=0.2)).min_vel_x == 0.2


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("max_vel_x", 0.0, "max_vel_x must be > 0"),
        ("min_vel_x", 0.6, "min_vel_x must lie in [-max_vel_x, max_vel_x] = [-0.5, 0.5]"),
        ("max_vel_theta", float("nan"), "max_vel_theta must be finite"),
        ("min_in_place_vel_theta", 2.0, "min_in_place_vel_theta must be at most max_vel_theta (1.57 rad/s)"),
        ("escape_vel", 0.1, "escape_vel must be <= 0"),
        ("acc_lim_x", -1.0, "acc_lim_x must be > 0"),
        ("controller_frequency", 0, "controller_frequency must be > 0"),
        ("sim_time", float("inf"), "sim_time must be finite"),
        ("sim_granularity", 0.0, "sim_granularity must be > 0"),
        (
            "sim_granularity",
            1e-6,
            "asks 147,000,000 trajectory points per decision; expected at most 10,000,000",
        ),
        ("vx_samples", 0, "vx_samples must be > 0"),
        ("vx_samples", 2.5, "vx_samples must be a whole number"),
        ("vtheta_samples", 1001, "vtheta_samples must be at most 1000"),
        ("pdist_scale", -0.1, "pdist_scale must be >= 0"),
        ("occdist_scale", "high", "occdist_scale must be a real number"),
        ("robot_radius", 0.0, "robot_radius must be > 0"),
        ("local_goal_distance", 0.0, "local_goal_distance must be > 0"),
        ("in_place_rotations", "yes", "in_place_rotations must be True or False"),
    ],
)
def test_bad_config_is_one_line(field, value, words):
    with pytest.raises(ValueError) as err:
        DWAConfig(**{field: value})
    assert words in str(err.value) and "\n" not in str(err.value)


def test_the_window_by_hand():
    s = make_state([0, 0, 0], [0, 0, 0], [0, 0, 0], [0.0, 0.45, 2.0], [0.0, 1.2, -1.57])
    v_lo, v_hi, w_lo, w_hi = dynamic_window(s, DWAConfig())  # 0.5 m/s and 1 rad/s per period
    np.testing.assert_allclose(v_lo, [0.1, 0.1, 1.5])
    np.testing.assert_allclose(v_hi, [0.5, 0.5, 1.5])  # a robot beyond the limits brakes as hard as it can
    np.testing.assert_allclose(w_lo, [-1.0, 0.2, -1.57])
    np.testing.assert_allclose(w_hi, [1.0, 1.57, -0.57])


def test_inflation_cost_by_hand():
    cfg = DWAConfig()
    np.testing.assert_allclose(
        inflation_cost([R, R + 0.05, 0.30, 0.3001, 5.0], cfg),
        [INFLATION_MAX_COST, 252 * math.exp(-0.5), 252 * math.exp(-10 * (0.30 - R)), 0.0, 0.0],
    )


def test_a_free_goal_ahead_is_driven_at_straight_at_full_speed():
    s = make_state(0.0, 0.0, 0.0)  # at rest: the window reaches [0.1, 0.5] m/s in one period
    # the end of the straight trajectory is 1 m ahead: 9 m from the goal; on the path, at its local goal
    for path, cost in ((None, 9.0), (np.array([[-1.0, 0.0], [10.0, 0.0]]), 0.0)):
        v, w, info = dwa_command(s, DWAConfig(), [10.0, 0.0], path, FREE)
        assert (float(v), float(w)) == (0.5, 0.0)
        assert info["cost"][0] == pytest.approx(cost, abs=1e-12) and not info["fallback"][0]
        assert info["admissible"][0] == 7 * 21 - 1  # every sample but standing still
    # with a small acceleration the window holds one speed: the robot speeds up as fast as it can
    v, w, _ = dwa_command(s, DWAConfig(acc_lim_x=2.0, min_vel_x=0.0), [10.0, 0.0], None, FREE)
    assert (float(v), float(w)) == (pytest.approx(0.1), 0.0)


def test_a_wall_ahead_makes_it_turn():
    # posts along x = 0.4: every straight sample (at least 0.1 m/s for 2 s) hits them; the goal is up and
    # beyond, to the left
    ys = np.arange(-3.0, 3.01, 0.1)
    wall = circles(np.column_stack([np.full(len(ys), 0.4), ys]), np.full(len(ys), 0.05))
    s = make_state(0.0, 0.0, 0.0, 0.3, 0.0)
    goal = [3.0, 2.0]
    assert wall(0.2, 0.0) < R  # which every straight sample passes (it covers 0.2 m at least)
    # every arc that clears the posts passes within the inflation radius: staying costs less, so the
    # robot turns on the spot, left, by the smallest rotation (its heading after 2 s, 0.63 rad, is the
    # nearest to the goal's 0.59 rad)
    v, w, info = dwa_command(s, DWAConfig(), goal, None, wall)
    assert (float(v), float(w)) == (0.0, 0.314) and info["cost"][0] == pytest.approx(math.hypot(3, 2))
    # without the obstacle cost it drives the slowest arc to the left; without rotations, the tightest
    for cfg, want in (
        (DWAConfig(occdist_scale=0.0), (0.1, 15 / 19)),
        (DWAConfig(in_place_rotations=False), (0.1, 1.0)),
    ):
        v, w, info = dwa_command(s, cfg, goal, None, wall)
        assert (float(v), float(w)) == pytest.approx(want, abs=1e-12) and info["min_clearance"][0] >= R
        ref = dwa_reference(s, cfg, goal, None, wall)
        assert (ref[0], ref[1]) == pytest.approx(want, abs=1e-12)


def test_a_goal_behind_is_faced_by_a_rotation_in_place():
    # facing away: every moving sample ends farther from the goal than the robot stands, so it turns on the
    # spot; both ways face equally well after 2 s at 1 rad/s, and the earlier rate (-1) wins the tie
    v, w, info = dwa_command(make_state(0.0, 0.0, math.pi), DWAConfig(), [10.0, 0.0], None, FREE)
    assert (float(v), float(w)) == (0.0, -1.0)
    assert info["cost"][0] == pytest.approx(10.0)  # what staying costs
    no_turns = DWAConfig(in_place_rotations=False)
    v, _, _ = dwa_command(make_state(0.0, 0.0, math.pi), no_turns, [10.0, 0.0], None, FREE)
    assert float(v) > 0


def test_the_path_pulls_the_robot_back_and_the_local_goal_lies_along_it():
    path = np.array([[-1.0, 0.0], [5.0, 0.0]])
    s = make_state([0.0, 0.0, 4.5], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.5, 0.5], 0.0)
    v, w, info = dwa_command(s, DWAConfig(), [5.0, 0.0], path, FREE)
    np.testing.assert_allclose(info["local_goal"], [[1.0, 0.0], [1.0, 0.0], [5.0, 0.0]])  # 1 m on; the goal
    assert w[0] < 0  # 0.5 m left of the path: it turns right, back towards it
    _, _, info = dwa_command(s, DWAConfig(), [5.0, 0.0], None, FREE)
    np.testing.assert_array_equal(info["local_goal"], [[5.0, 0.0]] * 3)


def test_the_command_lies_in_the_window():
    rng = np.random.default_rng(5)
    n = 60
    s = make_state(
        rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-4, 4, n), rng.uniform(0, 0.5, n),
        rng.uniform(-1.57, 1.57, n),
    )  # fmt: skip
    scene = circles(rng.uniform(-3, 3, (40, 2)), np.full(40, 0.1))
    for cfg in (
        DWAConfig(sim_granularity=0.05),
        DWAConfig(acc_lim_x=1.0, acc_lim_theta=2.0, escape_vel=-0.3),
    ):
        v, w, info = dwa_command(s, cfg, [0.0, 5.0], None, scene)
        dv = cfg.acc_lim_x * cfg.period
        dw = cfg.acc_lim_theta * cfg.period
        assert (np.abs(v - s[:, V]) <= dv + 1e-12).all() and (np.abs(w - s[:, W]) <= dw + 1e-12).all()
        assert (np.abs(w) <= cfg.max_vel_theta + 1e-12).all() and (v <= cfg.max_vel_x + 1e-12).all()
        v_lo, v_hi, w_lo, w_hi = dynamic_window(s, cfg)
        rotation = v == np.clip(0.0, s[:, V] - dv, s[:, V] + dv)  # the rotations' row: the slowest speed
        ok = ~info["fallback"]
        assert ((v >= v_lo - 1e-12) & (v <= v_hi + 1e-12) | rotation)[ok].all()
        assert ((w >= w_lo - 1e-12) & (w <= w_hi + 1e-12)).all()
        assert (info["min_clearance"][~info["fallback"]] >= R).all()


def test_no_admissible_trajectory_stops_or_backs_up():
    blocked = lambda x, y: np.full(np.shape(x), 0.1)  # noqa: E731  (everywhere closer than the radius)
    s = make_state([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.5, 0.0], [1.0, 0.0])
    v, w, info = dwa_command(s, DWAConfig(acc_lim_x=2.0), [5.0, 0.0], None, blocked)
    assert info["fallback"].all() and not info["escape"].any() and np.isinf(info["cost"]).all()
    np.testing.assert_allclose(v, [0.4, 0.0])  # braking at 2 m/s^2 for 0.05 s
    np.testing.assert_allclose(w, [0.0, 0.0])
    np.testing.assert_allclose(info["min_clearance"], [0.1, 0.1])
    # a wall 0.3 m ahead (x = 1): every forward arc reaches it; backing up is free; without rotations
    wall = lambda x, y: 1.0 - np.asarray(x)  # noqa: E731
    at = make_state(0.7, 0.0, 0.0)
    cfg = DWAConfig(in_place_rotations=False, escape_vel=-0.3)
    v, w, info = dwa_command(at, cfg, [5.0, 0.0], None, wall)
    assert (float(v), float(w)) == (-0.3, 0.0) and info["fallback"][0] and info["escape"][0]
    assert info["min_clearance"][0] == pytest.approx(0.312)  # the first point, 0.04 s back: 1 - 0.688
    # with rotations in place the robot turns where it stands instead
    v, w, info = dwa_command(at, DWAConfig(escape_vel=-0.3), [5.0, 0.0], None, wall)
    assert float(v) == 0.0 and abs(float(w)) >= 0.314 and not info["fallback"][0]
    # backing up into another wall: stop
    boxed = lambda x, y: np.minimum(1.0 - np.asarray(x), np.asarray(x) - 0.4)  # noqa: E731
    v, w, info = dwa_command(at, cfg, [5.0, 0.0], None, boxed)
    assert (float(v), float(w)) == (0.0, 0.0) and info["fallback"][0] and not info["escape"][0]
    for fn in (blocked, wall, boxed):
        for c in (cfg.replace(sim_granularity=0.1), DWAConfig(acc_lim_x=2.0, sim_granularity=0.1)):
            ref = dwa_reference(at, c, [5.0, 0.0], None, fn)
            got = dwa_command(at, c, [5.0, 0.0], None, fn)
            assert (ref[0], ref[1], ref[2]["escape"]) == (
                float(got[0]),
                float(got[1]),
                bool(got[2]["escape"][0]),
            )


def _scene(rng, n_obstacles=25):
    centers = rng.uniform(-2.5, 2.5, (n_obstacles, 2))
    radii = rng.uniform(0.05, 0.3, n_obstacles)
    return circles(centers, radii)


def _robots(rng, clearance, n):
    xs, ys = rng.uniform(-2, 2, (2, 4 * n))
    keep = clearance(xs, ys) >= 0.8 * R  # mostly free; a few overlap an obstacle already
    xs, ys = xs[keep][:n], ys[keep][:n]
    return make_state(xs, ys, rng.uniform(-4, 4, n), rng.uniform(-0.1, 0.6, n), rng.uniform(-2.0, 2.0, n))


@pytest.mark.parametrize("seed", range(4))
def test_the_kernel_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    scene = _scene(rng)
    s = _robots(rng, scene, 25)
    path = np.cumsum(rng.uniform(-0.6, 0.8, (8, 2)), axis=0)
    goal = path[-1] + [0.3, 0.2]
    cfgs = [
        SMALL,
        SMALL.replace(escape_vel=-0.2, speed_scale=0.5, in_place_rotations=False),
        SMALL.replace(vx_samples=1, vtheta_samples=1, occdist_scale=0.0, heading_lookahead=0.0),
        SMALL.replace(acc_lim_x=1.0, min_vel_x=-0.2, local_goal_distance=0.3, pdist_scale=2.0),
    ]
    for cfg in cfgs:
        for p in (path, None):
            v, w, info = dwa_command(s, cfg, goal, p, scene)
            for i in range(len(s)):
                rv, rw, ri = dwa_reference(s[i], cfg, goal, p, scene)
                assert (float(v[i]), float(w[i])) == pytest.approx((rv, rw), abs=1e-12), (cfg, i)
                assert info["admissible"][i] == ri["admissible"] and info["fallback"][i] == ri["fallback"]
                assert info["escape"][i] == ri["escape"]
                assert info["cost"][i] == pytest.approx(ri["cost"], rel=1e-12, abs=1e-12)
                assert info["min_clearance"][i] == pytest.approx(ri["min_clearance"], rel=1e-12)
                np.testing.assert_allclose(info["local_goal"][i], ri["local_goal"], atol=1e-12)


def test_a_given_local_goal_replaces_the_paths_and_the_kernel_equals_the_reference():
    rng = np.random.default_rng(7)
    scene = _scene(rng)
    s = _robots(rng, scene, 12)
    path = np.cumsum(rng.uniform(-0.6, 0.8, (8, 2)), axis=0)
    goal = path[-1] + [0.3, 0.2]
    local = rng.uniform(-1.0, 3.0, (12, 2))
    for p in (path, None):
        v, w, info = dwa_command(s, SMALL, goal, p, scene, local_goal=local)
        np.testing.assert_array_equal(info["local_goal"], local)
        for i in range(len(s)):
            rv, rw, ri = dwa_reference(s[i], SMALL, goal, p, scene, local_goal=local[i])
            assert (float(v[i]), float(w[i])) == pytest.approx((rv, rw), abs=1e-12)
            assert info["cost"][i] == pytest.approx(ri["cost"], rel=1e-12, abs=1e-12)
            assert tuple(ri["local_goal"]) == tuple(local[i])
    # the same local goal as the path's own gives the same decision as without it
    v0, w0, info0 = dwa_command(s, SMALL, goal, path, scene)
    v1, w1, _ = dwa_command(s, SMALL, goal, path, scene, local_goal=info0["local_goal"])
    np.testing.assert_array_equal(v0, v1)
    np.testing.assert_array_equal(w0, w1)
    with pytest.raises(ValueError, match=r"local_goal must have shape \(2,\) or \(12, 2\)"):
        dwa_command(s, SMALL, goal, path, scene, local_goal=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="local_goal must be finite"):
        dwa_command(s, SMALL, goal, path, scene, local_goal=[np.nan, 0.0])


def test_n_robots_equal_n_single_calls():
    rng = np.random.default_rng(11)
    scenes = [_scene(rng) for _ in range(3)]
    s = _robots(rng, scenes[0], 9)
    world = np.arange(9) % 3
    paths = [np.cumsum(rng.uniform(-0.5, 0.8, (int(rng.integers(1, 12)), 2)), axis=0) for _ in range(9)]
    goals = np.array([p[-1] for p in paths]) + 0.25
    calls = []

    def indexed(x, y, rows):
        calls.append(rows)
        out = np.empty(np.shape(x))
        for k in range(3):
            sel = world[rows] == k
            out[sel] = scenes[k](x[sel], y[sel])
        return out

    cfg = DWAConfig(sim_granularity=0.05)
    v, w, info = dwa_command(s, cfg, goals, paths, indexed, indexed=True)
    assert all(np.all((r >= 0) & (r < 9)) for r in calls)
    for i in range(9):
        vi, wi, ii = dwa_command(s[i], cfg, goals[i], paths[i], scenes[world[i]])
        assert (float(vi), float(wi)) == (v[i], w[i])
        for key in ("cost", "admissible", "fallback", "escape", "min_clearance"):
            assert ii[key][0] == info[key][i], key
        np.testing.assert_array_equal(ii["local_goal"][0], info["local_goal"][i])
    # one world for all, a shared path: the same as one call per robot
    v, w, info = dwa_command(s, cfg, goals[0], paths[0], scenes[0])
    for i in range(9):
        vi, wi, _ = dwa_command(s[i : i + 1], cfg, goals[0], paths[0], scenes[0])
        assert (vi[0], wi[0]) == (v[i], w[i])


def test_no_robots_give_empty_commands():
    for path in (None, [[0.0, 0.0], [1.0, 1.0]]):
        v, w, info = dwa_command(np.zeros((0, 5)), DWAConfig(), [1.0, 0.0], path, FREE)
        assert (
            v.shape == w.shape == (0,) and info["local_goal"].shape == (0, 2) and info["cost"].shape == (0,)
        )


def test_chunks_do_not_change_the_result(monkeypatch):
    rng = np.random.default_rng(2)
    scene = _scene(rng)
    s = _robots(rng, scene, 30)
    path = np.cumsum(rng.uniform(-0.5, 0.8, (20, 2)), axis=0)
    whole = dwa_command(s, DWAConfig(), [0.0, 3.0], path, scene)
    monkeypatch.setattr(dwa, "_CHUNK_POINTS", 1)  # one robot per chunk
    parts = dwa_command(s, DWAConfig(), [0.0, 3.0], path, scene)
    np.testing.assert_array_equal(whole[0], parts[0])
    np.testing.assert_array_equal(whole[1], parts[1])
    np.testing.assert_array_equal(whole[2]["cost"], parts[2]["cost"])


def test_a_dwa_robot_reaches_a_goal_between_posts():
    # the decision and the robot together: through a row of posts with a 0.9 m gap, to the goal behind
    posts = np.array([[x, 2.0] for x in np.arange(-3.0, 3.01, 0.3) if abs(x) > 0.4])
    scene = circles(posts, np.full(len(posts), 0.075))
    robot = DiffDriveConfig()
    cfg = DWAConfig.for_robot(robot)
    s = make_state(1.5, 0.0, math.pi / 2)
    closest = np.inf
    for _ in range(400):
        v, w, info = dwa_command(s, cfg, [0.0, 4.0], None, scene)
        s = step(s, v, w, robot)
        closest = min(closest, float(scene(s[0], s[1])))
        if math.hypot(s[0], s[1] - 4.0) < 0.2:
            break
    assert math.hypot(s[0], s[1] - 4.0) < 0.2 and closest >= R


@pytest.mark.parametrize(
    "call, words",
    [
        (
            lambda: dwa_command(np.zeros((2, 4)), DWAConfig(), [1, 0], None, FREE),
            "state must have shape (N, 5)",
        ),
        (lambda: dwa_command(np.zeros(5), {"sim_time": 1}, [1, 0], None, FREE), "cfg must be a DWAConfig"),
        (
            lambda: dwa_command(np.zeros((2, 5)), DWAConfig(), [[1, 0]] * 3, None, FREE),
            "goal must have shape (2,) or (2, 2)",
        ),
        (lambda: dwa_command(np.zeros(5), DWAConfig(), [np.nan, 0], None, FREE), "goal must be finite"),
        (
            lambda: dwa_command(np.zeros(5), DWAConfig(), [1, 0], np.zeros((3, 3)), FREE),
            "path must be an (M, 2) array",
        ),
        (
            lambda: dwa_command(np.zeros(5), DWAConfig(), [1, 0], [[0, 0], [np.inf, 1]], FREE),
            "path must be finite",
        ),
        (
            lambda: dwa_command(np.zeros((2, 5)), DWAConfig(), [1, 0], [np.zeros((2, 2))] * 3, FREE),
            "path must hold one (M, 2) array per robot (2), got 3",
        ),
        (
            lambda: dwa_command(np.zeros(5), DWAConfig(), [1, 0], "A*", FREE),
            "path must be None, an (M, 2) array",
        ),
        (
            lambda: dwa_command(np.zeros(5), DWAConfig(), [1, 0], np.zeros((100_001, 2)), FREE),
            "path must hold at most 100,000 points",
        ),
        (lambda: dwa_command(np.zeros(5), DWAConfig(), [1, 0], None, None), "clearance must be a function"),
        (
            lambda: dwa_command(np.zeros(5), DWAConfig(), [1, 0], None, lambda x, y: 1.0),
            "clearance(x, y) must return an array of the shape of x",
        ),
        (
            lambda: dwa_command(
                np.zeros(5), DWAConfig(), [1, 0], None, lambda x, y: np.full(np.shape(x), np.nan)
            ),
            "clearance returned NaN",
        ),
        (
            lambda: dwa_reference(np.zeros((2, 5)), DWAConfig(), [1, 0], None, FREE),
            "state must have shape (5,) (one robot)",
        ),
        (
            lambda: dwa_reference(np.zeros(5), SMALL, [1, 0], None, lambda x, y: np.nan),
            "clearance returned NaN",
        ),
    ],
)
def test_bad_input_is_one_line(call, words):
    with pytest.raises(ValueError) as err:
        call()
    assert words in str(err.value) and "\n" not in str(err.value)


def test_path_cap_is_the_global_paths_and_read_at_each_call(monkeypatch):
    """The cap on a path's points is vo_gym.core.global_path.MAX_PATH_POINTS, read when DWA is called: a
    lower value refuses a path that the default takes, in both the kernel and the reference."""
    import vo_gym.core.global_path as global_path

    path = [[0.2, 0.0], [0.4, 0.0], [0.6, 0.0], [0.8, 0.0]]
    s = make_state(0.0, 0.0, 0.0)
    dwa_command(s, SMALL, [1, 0], path, FREE)
    monkeypatch.setattr(global_path, "MAX_PATH_POINTS", 3)
    for call in (dwa_command, dwa_reference):
        with pytest.raises(
            ValueError, match=r"at most 3 points \(vo_gym\.core\.global_path\.MAX_PATH_POINTS\), got 4$"
        ):
            call(s, SMALL, [1, 0], path, FREE)
