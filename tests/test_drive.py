"""The differential-drive robot rolled out in batches (vo_gym.core.drive): hand-checked runs, contacts, the
batch against its rows one by one, the APF rows against a per-period Python loop over diffdrive.step, track
and reference_direction, the DWA rows against one over dwa_reference, the fitness of the positions."""

import math

import numpy as np
import pytest

from vo_gym.core.clearance import ScenarioClearance
from vo_gym.core.config import FieldConfig, FitnessConfig
from vo_gym.core.diffdrive import DiffDriveConfig, TrackingConfig, make_state, step, track
from vo_gym.core.drive import DEFAULT_MARGIN, DEFAULT_RADIUS, drive_rollout, robot_config
from vo_gym.core.dwa import DWAConfig, dwa_reference
from vo_gym.core.fitness import path_fitness
from vo_gym.core.forces import reference_direction
from vo_gym.core.global_path import lookahead
from vo_gym.core.planner import WorkLimits
from vo_gym.core.scenarios import Scenario, get_scenario

FREE = Scenario(name="free", start=(0.0, 0.0), goal=(2.0, 0.0))
#: a small DWA (4 x 6 samples of 10 points) for the reference loops
SMALL = dict(vx_samples=3, vtheta_samples=5, sim_time=1.0, sim_granularity=0.05)


def _dedup(points):
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.any(points[1:] != points[:-1], axis=1)
    return points[keep]


# -- by hand --------------------------------------------------------------------------------------------


def test_a_free_straight_run_accelerates_then_cruises():
    # 1 m/s^2 at 20 Hz: +0.05 m/s a period, full speed (0.5 m/s) after 10 periods, 0.1375 m in them; then
    # 0.025 m a period: the goal 2 m ahead is within 0.025 m after 74 more (x = 1.9875)
    r = drive_rollout(FREE, robot=DiffDriveConfig(accel=1.0))
    assert r.reached[0] and not r.collided[0] and r.outcome(0) == "succeeded"
    assert r.steps[0] == 84 and r.time[0] == pytest.approx(4.2)
    speeds = np.minimum(0.05 * np.arange(1, 85), 0.5)
    np.testing.assert_allclose(r.path(0)[:, 0], np.concatenate(([0.0], np.cumsum(speeds * 0.05))), atol=1e-12)
    assert np.all(r.path(0)[:, 1] == 0.0) and np.all(r.poses(0)[:, 2] == 0.0)
    assert r.length[0] == pytest.approx(1.9875, abs=1e-12)
    # time = distance / v_max plus the acceleration phase (v_max / (2 a) = 0.25 s), on the period grid
    assert r.time[0] == pytest.approx(math.ceil((1.975 / 0.5 + 0.25) / 0.05) * 0.05)
    assert r.alphapath[0] == 0.0 and r.d[0] == 0.0 and r.fitness[0] == 0.0
    assert r.min_clearance[0] == math.inf and r.fallbacks[0] == 0
    assert r.decision_time[0] >= 0 and math.isfinite(r.decision_time[0])
    # BARN's Jackal (10 m/s^2): full speed in the first period, then within 0.025 m of x = 2.01 at x = 2.0
    r = drive_rollout(Scenario(name="free", start=(0.0, 0.0), goal=(2.01, 0.0)))
    assert r.steps[0] == 80 and r.path(0)[1, 0] == pytest.approx(0.025) and r.time[0] == pytest.approx(4.0)


def test_a_goal_behind_is_faced_by_turning_on_the_spot():
    # heading error pi: v = 0 until the error is below 90 degrees; w = 1 rad/s in the first period (20 rad/s^2
    # for 0.05 s), then the 1.57 rad/s cap: the heading is 0.05 + 0.0785 (k - 1) after period k, past pi / 2
    # after period 21, so the robot leaves the origin in period 22
    sc = Scenario(name="behind", start=(0.0, 0.0), goal=(-2.0, 0.0))
    r = drive_rollout(sc, heading=0.0)
    P = r.poses(0)
    assert np.all(P[:22, :2] == 0.0) and np.all(P[1:22, 3] == 0.0)
    expected = np.concatenate(([0.0, 0.05], 0.05 + 0.0785 * np.arange(1, 21)))
    np.testing.assert_allclose(P[:22, 2], expected, atol=1e-12)
    assert P[22, 3] > 0 and np.hypot(*P[22, :2]) > 0
    assert r.reached[0]
    # a turn in place adds no point to the fitness: the path's first segment is the first move
    pts = r.path(0)
    np.testing.assert_allclose(
        r.alphapath[0], path_fitness(_dedup(pts), np.zeros((0, 2)), [], r_cfg()).alphapath
    )


def r_cfg(radius=DEFAULT_RADIUS, margin=DEFAULT_MARGIN):
    return robot_config(DiffDriveConfig(), radius, margin)


def test_a_contact_on_the_chord_between_two_points_is_flagged():
    # driving along y = 0 at 0.5 m/s, a circle passes 0.3149 m from the middle of period 21's chord
    # (x 0.5 to 0.525): reach 0.1 + 0.215 = 0.315, but 0.31515 m from both ends
    field = FieldConfig(rho0=0.05)  # no repulsion before the contact
    sc = Scenario(name="graze", start=(0.0, 0.0), goal=(3.0, 0.0), centers=[(0.5125, 0.3149)], radii=[0.1])
    state = make_state(0.0, 0.0, 0.0, 0.5, 0.0)
    r = drive_rollout(sc, field=field, state=state)
    assert r.collided[0] and not r.reached[0] and r.outcome(0) == "collided"
    assert r.steps[0] == 21
    assert r.min_clearance[0] > 0  # no point overlaps: the move did
    # a little farther out, no contact at all
    sc2 = Scenario(name="clear", start=(0.0, 0.0), goal=(3.0, 0.0), centers=[(0.5125, 0.3152)], radii=[0.1])
    assert drive_rollout(sc2, field=field, state=state).reached[0]
    # a circle in the way: the overlap at a point
    sc3 = Scenario(name="wall", start=(0.0, 0.0), goal=(3.0, 0.0), centers=[(1.0, 0.0)], radii=[0.2])
    r3 = drive_rollout(sc3, field=field, state=state)
    assert r3.collided[0] and r3.min_clearance[0] < 0
    assert r3.path(0)[-1, 0] == pytest.approx(1.0 - 0.2 - 0.215, abs=0.025)


def test_leaving_the_arena_is_a_contact_and_the_budget_a_timeout():
    sc = Scenario(name="box", start=(0.0, 0.0), goal=(3.0, 0.0), bounds=(-1.0, -1.0, 1.0, 1.0))
    r = drive_rollout(sc)
    assert r.collided[0] and r.path(0)[-1, 0] > 1.0 - DEFAULT_RADIUS
    r = drive_rollout(FREE, max_periods=10)
    assert r.timed_out[0] and r.steps[0] == 10 and r.outcome(0) == "timeout"
    r = drive_rollout(FREE, time_limit=1.0)
    assert r.timed_out[0] and r.steps[0] == 20 and r.budget[0] == 20
    # BARN's success radius: within 1 m
    r = drive_rollout(FREE, goal_radius=1.0)
    assert r.reached[0] and r.steps[0] == 40
    # the default budget: ten times the distance over a period's full-speed run
    assert drive_rollout(FREE, record_paths=False).budget[0] == math.ceil(10 * 2.0 / 0.025)


# -- the batch --------------------------------------------------------------------------------------------


def _rows():
    rng = np.random.default_rng(3)
    from vo_gym.core.generators import random_scenario

    scs = [get_scenario("barn:3"), get_scenario("paper-a3"), random_scenario(rng, 8), get_scenario("barn:7")]
    return scs


@pytest.mark.parametrize("controller", ["apf", "dwa"])
def test_the_batch_equals_its_rows_one_by_one(controller):
    scs = _rows()
    scenarios = [scs[0], scs[1], scs[2], scs[3], scs[0], scs[2]]
    guide = ["plan", None, None, "plan", None, "plan"]
    kw = dict(max_periods=120, margin=0.02)
    if controller == "apf":
        extra = dict(lam=[0.5, 0.48, 0.2, np.inf, 0.9, 0.3], lookahead=[0.5, 0.5, 0.5, 0.3, 0.5, 0.7])
        extra["field"] = [FieldConfig(rho0=0.5)] * 6
    else:
        d1, d2 = DWAConfig.for_robot(DiffDriveConfig(), robot_radius=DEFAULT_RADIUS, **SMALL), dict(SMALL)
        extra = dict(dwa=[d1, d1, d2, d1, d2, d1])
    batch = drive_rollout(scenarios, controller, guide=guide, **kw, **extra)
    for i in range(6):
        one = {k: (v[i] if isinstance(v, list) else v) for k, v in extra.items()}
        if controller == "apf" and not isinstance(one["lam"], float):
            one["lam"] = float(one["lam"])
        single = drive_rollout(scenarios[i], controller, guide=guide[i], **kw, **one)
        np.testing.assert_array_equal(batch.poses(i), single.poses(0), err_msg=f"row {i}")
        for name in (
            "reached",
            "collided",
            "stuck",
            "timed_out",
            "steps",
            "length",
            "alphapath",
            "d",
            "fitness",
        ):
            assert getattr(batch, name)[i] == getattr(single, name)[0], (i, name)
        assert batch.min_clearance[i] == single.min_clearance[0]
        assert batch.mode(i) == ("direct" if guide[i] is None else "global-path")
    # without recording the paths: the same outcomes
    quiet = drive_rollout(scenarios, controller, guide=guide, record_paths=False, **kw, **extra)
    np.testing.assert_array_equal(quiet.end, batch.end)
    np.testing.assert_array_equal(quiet.fitness, batch.fitness)
    with pytest.raises(ValueError, match="record_paths=False"):
        quiet.path(0)


# -- against the references -------------------------------------------------------------------------------


@pytest.mark.parametrize("name, guided", [("paper-a3", False), ("barn:12", False), ("barn:12", True)])
def test_apf_rows_equal_a_python_loop_over_step_track_and_reference_direction(name, guided):
    sc = get_scenario(name)
    fc = FieldConfig(rho0=0.5) if name.startswith("barn") else sc.field_config
    rob, tc = DiffDriveConfig(), TrackingConfig(gain=2.5, speed_exponent=2.0)
    lam = 0.45
    r = drive_rollout(sc, lam=lam, field=fc, tracking=tc, guide="plan" if guided else None, max_periods=250)
    gp = r.guides[0]
    s = r.start[0].copy()
    progress = 0.0
    got = r.poses(0)
    for k in range(len(got) - 1):
        q = s[None, :2]
        aim = sc.goal
        if gp is not None:
            pt, progress = lookahead(gp, s[:2], progress, 0.5, search=2.0)
            if np.hypot(*(pt - s[:2])) > 0:
                aim = pt
        d, stuck = reference_direction(q, aim, sc.centers, sc.radii, np.array([lam]), fc, groups=sc.groups)
        assert not stuck[0]
        v, w = track(s, d[0], rob, tc, goal_distance=np.hypot(*(sc.goal - s[:2])))
        s = step(s, v, w, rob)
        np.testing.assert_allclose(s, got[k + 1], rtol=0, atol=1e-9, err_msg=f"period {k + 1}")
    assert len(got) > 100


@pytest.mark.parametrize("name", ["paper-a3", "barn:40"])
def test_dwa_rows_equal_a_python_loop_over_step_and_dwa_reference(name):
    sc = get_scenario(name)
    sc = Scenario(
        name=sc.name, start=sc.start, goal=sc.goal, centers=sc.centers, radii=sc.radii, groups=sc.groups,
        bounds=(-6.0, -1.0, 3.0, 14.0) if name.startswith("barn") else None,
    )  # fmt: skip
    cfg = DWAConfig.for_robot(DiffDriveConfig(), robot_radius=DEFAULT_RADIUS, **SMALL)
    r = drive_rollout(sc, "dwa", dwa=cfg, max_periods=30)
    cl = ScenarioClearance()
    cl.set(cl.rows_for([sc]))

    def clearance(x, y):
        return float(cl(np.array([x]), np.array([y]), np.zeros(1, dtype=np.intp))[0])

    s = r.start[0].copy()
    got = r.poses(0)
    for k in range(len(got) - 1):
        v, w, _ = dwa_reference(s, cfg, sc.goal, None, clearance)
        s = step(s, v, w, DiffDriveConfig())
        np.testing.assert_allclose(s, got[k + 1], rtol=0, atol=1e-12, err_msg=f"period {k + 1}")
    assert len(got) == 31


def test_the_fitness_is_the_papers_on_the_positions_without_repeats():
    sc = get_scenario("paper-a3")
    fit = FitnessConfig()
    for controller, kw in (("apf", dict(lam=0.48)), ("dwa", {})):
        r = drive_rollout(sc, controller, radius=0.15, margin=0.113, **kw)
        assert r.reached[0]
        ref = path_fitness(
            _dedup(r.path(0)), sc.centers, sc.radii, robot_config(DiffDriveConfig(), 0.15, 0.113), fit
        )
        assert r.alphapath[0] == pytest.approx(ref.alphapath, rel=1e-10, abs=1e-12)
        assert r.d[0] == pytest.approx(ref.d, rel=1e-10, abs=1e-12)
        assert r.fitness[0] == pytest.approx(ref.fitness, rel=1e-10, abs=1e-12)
        assert r.min_safe[0] == pytest.approx(ref.min_safe, abs=1e-12)
        rho = np.hypot(*(r.path(0)[:, None, :] - sc.centers).transpose(2, 0, 1)) - sc.radii
        assert r.min_clearance[0] == pytest.approx(rho.min() - 0.15, abs=1e-12)
        assert r.length[0] == pytest.approx(np.abs(r.poses(0)[1:, 3]).sum() * 0.05)


def test_dwa_stops_short_of_the_goal_and_its_default_radius_is_its_shortest_trajectory():
    r = drive_rollout(FREE, "dwa")
    assert r.goal_radius[0] == pytest.approx(0.1 * 2.0)
    assert r.reached[0]
    assert np.hypot(*(r.path(0)[-1] - FREE.goal)) <= 0.2
    assert drive_rollout(FREE, "apf").goal_radius[0] == pytest.approx(0.025)


# -- bad input ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(controller="pid"), "controller must be one of"),
        (dict(lam=-0.1), "lam must be >= 0"),
        (dict(lam=[0.1, np.nan]), "lam must be >= 0"),
        (dict(controller="dwa", lam=0.5), "lam applies to the APF only"),
        (dict(dwa={"vx_samples": 3}), "dwa applies to controller='dwa' only"),
        (dict(lam=[0.1, 0.2], scenarios=["paper-a3"] * 3), "must have one length"),
        (dict(max_periods=10, time_limit=2.0), "not both"),
        (dict(max_periods=0), "max_periods must be > 0"),
        (dict(radius=-0.1), "radius must be > 0"),
        (dict(margin=-1.0), "margin must be >= 0"),
        (dict(goal_radius=0.0), "goal_radius must be finite and > 0"),
        (dict(robot={"max_speed": -1}), "max_speed must be > 0"),
        (dict(tracking="fast"), "tracking must be a TrackingConfig"),
        (dict(controller="dwa", dwa=["x"]), "dwa must be a DWAConfig"),
        (dict(state=np.zeros(4)), "state must have shape"),
        (dict(heading=[0.0, np.inf]), "heading must be finite"),
        (dict(max_periods=10**8), "exceeds the cap"),
        (dict(guide="straight"), "guide must be None, 'plan' or a GlobalPath"),
        (dict(field="strong"), "field must be a FieldConfig"),
        (dict(scenarios="nowhere"), "nowhere"),
    ],
)
def test_bad_input_is_one_line(kwargs, words):
    kwargs = dict(kwargs)
    scenarios = kwargs.pop("scenarios", "paper-a3")
    with pytest.raises(ValueError, match=words) as exc:
        drive_rollout(scenarios, **kwargs)
    assert "\n" not in str(exc.value)


def test_the_memory_cap_is_checked_before_the_work():
    with pytest.raises(ValueError, match="GiB"):
        drive_rollout(["paper-a3"] * 4, max_periods=10**6, limits=WorkLimits(max_bytes=1e6))
