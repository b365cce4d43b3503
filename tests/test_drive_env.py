"""The differential-drive robot in vo_gym/VirtualObstacle-v0 (robot_model="diff-drive"): its options and
their checks, the observation, the env with exact sensing against the core's batched rollout (point for point
until a contact), DWA ignoring the action, the fitness of the positions, the drawn heading."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.config import FieldConfig
from vo_gym.core.diffdrive import DiffDriveConfig, TrackingConfig
from vo_gym.core.drive import drive_rollout, robot_config
from vo_gym.core.dwa import DWAConfig
from vo_gym.core.fitness import path_fitness
from vo_gym.core.generators import random_scenario
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.envs.config import VirtualObstacleConfig

ID = "vo_gym/VirtualObstacle-v0"
SMALL_DWA = {"vx_samples": 3, "vtheta_samples": 6}


def _episode(env, action=None, steps=10**6):
    env.reset(seed=0)
    for _ in range(steps):
        _, _, te, tr, info = env.step(action)
        if te or tr:
            return info
    return info


# -- the configuration ----------------------------------------------------------------------------------


def test_the_diff_drive_options_and_what_they_derive():
    cfg = VirtualObstacleConfig(robot_model="diff-drive", diameter=0.43)
    assert cfg.diff_drive and cfg.drive == DiffDriveConfig() and cfg.tracking_config == TrackingConfig()
    assert cfg.control_period == 0.05 and cfg.robot.step == pytest.approx(0.025) and cfg.step == 0.1
    assert cfg.reach_radius == pytest.approx(0.025) and cfg.dwa_config is None and cfg.aim_distance == 0.5
    assert cfg.observation_space().shape == (96,)
    dwa = VirtualObstacleConfig(
        robot_model="diff-drive", controller="dwa", diameter=0.43, dwa={"vx_samples": 4}
    )
    assert dwa.dwa_config == DWAConfig.for_robot(DiffDriveConfig(), robot_radius=0.215, vx_samples=4)
    assert dwa.fixed_lam == 1.0 and dwa.reach_radius == pytest.approx(0.2)  # DWA's shortest trajectory
    assert dwa.aim_distance == dwa.dwa_config.local_goal_distance
    # a changed copy derives everything again (the period from the drive, the DWA from the new diameter)
    other = dataclasses.replace(dwa, diameter=0.3, drive={"period": 0.1, "max_speed": 1.0})
    assert other.control_period == 0.1 and other.robot.step == pytest.approx(0.1)
    assert other.dwa_config.robot_radius == 0.15 and other.dwa_config.controller_frequency == 10.0
    assert VirtualObstacleConfig(robot_model="diff-drive", dt=0.05).control_period == 0.05
    assert VirtualObstacleConfig(robot_model="diff-drive", goal_radius=1.0).reach_radius == 1.0
    holo = VirtualObstacleConfig()
    assert (
        holo.control_period == holo.dt == 0.1
        and not holo.diff_drive
        and holo.observation_space().shape == (94,)
    )


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"robot_model": "ackermann"}, "robot_model must be one of"),
        ({"controller": "dwa"}, "needs robot_model='diff-drive'"),
        ({"controller": "mpc", "robot_model": "diff-drive"}, "controller must be one of"),
        ({"drive": {"max_speed": 1.0}}, "drive applies to robot_model='diff-drive'"),
        ({"goal_radius": 1.0}, "goal_radius applies to robot_model='diff-drive'"),
        ({"robot_model": "diff-drive", "step": 0.05}, "step applies to the holonomic robot"),
        ({"robot_model": "diff-drive", "dt": 0.2}, "a step lasts drive.period"),
        ({"robot_model": "diff-drive", "drive": {"accel": -1}}, "accel must be > 0"),
        ({"robot_model": "diff-drive", "drive": {"speed": 1}}, "unknown field"),
        ({"robot_model": "diff-drive", "tracking": {"gain": 0}}, "gain must be > 0"),
        ({"robot_model": "diff-drive", "dwa": {"vx_samples": 3}}, "dwa applies to controller='dwa'"),
        ({"robot_model": "diff-drive", "controller": "dwa", "lam": 0.5}, "lam does not apply"),
        ({"robot_model": "diff-drive", "controller": "dwa", "tracking": {}}, "does not apply"),
        (
            {"robot_model": "diff-drive", "controller": "dwa", "virtual_obstacle": False},
            "virtual_obstacle=False .* does not apply",
        ),
        ({"robot_model": "diff-drive", "controller": "dwa", "dwa": {"samples": 3}}, "unknown field"),
        ({"robot_model": "diff-drive", "controller": "dwa", "dwa": "fast"}, "dwa must be a DWAConfig"),
        (
            {"robot_model": "diff-drive", "controller": "dwa", "dwa": {"vx_samples": 0}},
            "vx_samples must be > 0",
        ),
        ({"robot_model": "diff-drive", "goal_radius": 0.0}, "goal_radius must be > 0"),
    ],
)
def test_bad_options_are_refused_in_one_line(kwargs, words):
    with pytest.raises(ValueError, match=words) as exc:
        gym.make(ID, **kwargs)
    assert "\n" not in str(exc.value)


# -- the observation ------------------------------------------------------------------------------------


def test_the_observation_holds_the_heading_and_both_velocities():
    env = gym.make(ID, scenario="paper-a3", robot_model="diff-drive", lam=0.48)
    obs, info = env.reset(seed=0)
    n = 90
    assert obs.shape == (n + 6,) and env.observation_space.contains(obs)
    sc = env.unwrapped.scenario
    heading = math.atan2(*(sc.goal - sc.start)[::-1])
    assert obs[n + 2] == pytest.approx(heading) and obs[n + 4] == 0.0 and obs[n + 5] == 0.0
    np.testing.assert_array_equal(info["state"], [*sc.start, heading, 0.0, 0.0])
    for _ in range(30):
        obs, _, te, tr, info = env.step(np.array([0.5], np.float32))
        s = info["state"]
        assert env.observation_space.contains(obs)
        assert obs[n + 2] == pytest.approx(s[2], abs=1e-6) and obs[n + 4] == pytest.approx(s[3], abs=1e-6)
        assert obs[n + 5] == pytest.approx(s[4], abs=1e-6) and env.unwrapped.heading == s[2]
        assert np.array_equal(env.unwrapped.world.position, s[:2]) and info["steps"] == env.unwrapped.steps
    assert info["time"] == pytest.approx(30 * 0.05)


# -- the env against the core's rollout -------------------------------------------------------------------


def _against_core(kw, controller="apf", lam=None, field=None):
    env = gym.make(ID, robot_model="diff-drive", sensing="exact", controller=controller, **kw).unwrapped
    action = None if lam is None else np.array([lam], np.float32)
    info = _episode(env, action)
    ckw = {} if controller == "dwa" else {"lam": lam if lam is not None else np.inf}
    if controller == "apf":
        ckw["field"] = field or env.field_config
        ckw["tracking"] = env.config.tracking_config
    else:
        ckw["dwa"] = env.config.dwa_config
    r = drive_rollout(
        env.scenario, controller, robot=env.config.drive, radius=env.robot.radius, margin=env.robot.margin,
        guide=env.global_path, goal_radius=env.config.reach_radius, max_periods=env.budget, **ckw,
    )  # fmt: skip
    return env, info, r


@pytest.mark.parametrize(
    "kw, controller, lam",
    [
        (dict(scenario="paper-a3", lam=0.48), "apf", 0.48),
        (dict(scenario="paper-a3", lam=0.8, kernel="core", tracking={"speed_exponent": 2.0}), "apf", 0.8),
        (dict(scenario="paper-a2"), "dwa", None),
        (dict(scenario="barn:12", diameter=0.43, margin=0.05, guide="global-path", lam=0.45), "apf", 0.45),
        (
            dict(scenario="barn:66", diameter=0.43, margin=0.05, guide="global-path", dwa=SMALL_DWA),
            "dwa",
            None,
        ),
        (dict(scenario="barn:66", diameter=0.43, margin=0.05, max_steps=300, dwa=SMALL_DWA), "dwa", None),
    ],
)
def test_the_env_with_exact_sensing_equals_the_core_rollout(kw, controller, lam):
    field = FieldConfig(rho0=0.5) if str(kw["scenario"]).startswith("barn") and controller == "apf" else None
    if field is not None:
        kw = {**kw, "field": field}
    env, info, r = _against_core(kw, controller, lam, field)
    np.testing.assert_allclose(env.path, r.path(0), rtol=0, atol=1e-9)
    assert info["steps"] == r.steps[0] and info["reached"] == r.reached[0] and not info["collided"]
    if r.reached[0]:
        assert info["fitness"] == pytest.approx(r.fitness[0], rel=1e-9)
    assert info["min_safe"] == pytest.approx(r.min_safe[0], abs=1e-9)
    assert info["time"] == pytest.approx(r.time[0])
    np.testing.assert_allclose(info["state"], r.end[0], atol=1e-9)


def test_the_env_equals_the_core_until_a_contact():
    rng = np.random.default_rng(5)
    # DWA among moving-free random circles with walls, and the APF pushed into an obstacle at a small lam
    sc = random_scenario(rng, 10)
    env, info, r = _against_core({"scenario": sc, "dwa": SMALL_DWA, "diameter": 0.5}, "dwa")
    np.testing.assert_allclose(env.path, r.path(0), atol=1e-9)
    wall = Scenario(name="post", start=(0.0, 0.0), goal=(3.0, 0.02), centers=[(1.5, 0.0)], radii=[0.3])
    env, info, r = _against_core({"scenario": wall, "lam": 0.0}, "apf", 0.0)
    assert info["collided"] and r.collided[0] and info["steps"] == r.steps[0]
    np.testing.assert_allclose(env.path[:-1], r.path(0)[:-1], atol=1e-9)  # the last point: pymunk's


# -- DWA and the action --------------------------------------------------------------------------------


def test_dwa_ignores_the_action_and_keeps_the_keys():
    kw = dict(scenario="random", robot_model="diff-drive", controller="dwa", dwa=SMALL_DWA, max_steps=80)
    a, b = gym.make(ID, **kw), gym.make(ID, **kw)
    apf = gym.make(ID, scenario="random", robot_model="diff-drive", max_steps=80)
    _, ia = a.reset(seed=3)
    b.reset(seed=3)
    _, ip = apf.reset(seed=3)
    assert set(ia) == set(ip)
    rng = np.random.default_rng(0)
    for _ in range(80):
        oa, ra, ta, tra, ia = a.step(rng.uniform(0, 1, 1).astype(np.float32))
        ob, rb, tb, trb, ib = b.step(None)
        _, _, _, _, ip = apf.step(np.array([0.5], np.float32))
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb and ia["lam"] == 1.0 and set(ia) == set(ip)
        if ta or tra:
            break


def test_the_episodes_fitness_is_the_papers_on_its_positions_without_repeats():
    env = gym.make(ID, scenario="paper-a3", robot_model="diff-drive", sensing="exact", lam=0.48).unwrapped
    env.reset(seed=0)
    # start facing away from the goal: the first periods turn on the spot
    env.state[2] = math.pi
    env.heading = math.pi
    while True:
        _, _, te, tr, info = env.step(None)
        if te or tr:
            break
    assert info["reached"]
    pts = env.path
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(pts[1:] != pts[:-1], axis=1)
    assert keep.sum() < len(pts)  # it did stand still
    sc = env.scenario
    ref = path_fitness(
        pts[keep], sc.centers, sc.radii, robot_config(env.config.drive, env.robot.radius, 0.113)
    )
    assert info["fitness"] == pytest.approx(ref.fitness, rel=1e-9)
    assert info["alphapath"] == pytest.approx(ref.alphapath, rel=1e-9)


# -- rendering -----------------------------------------------------------------------------------------


def test_the_frame_draws_the_heading_of_the_wheeled_robot():
    pytest.importorskip("pygame")
    from vo_gym.sim.rendering import Renderer, view_of

    env = gym.make(ID, scenario="paper-a3", robot_model="diff-drive", lam=0.48, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(None)
    view = view_of(env)
    assert (
        view.wheeled and any(t.startswith("v ") for t in view.text) and view.heading == env.unwrapped.heading
    )
    r = Renderer(300, 300)
    with_nose = r.rgb_array(view).astype(int)
    without = r.rgb_array(dataclasses.replace(view, wheeled=False)).astype(int)
    changed = np.argwhere(np.abs(with_nose - without).sum(axis=2) > 0)  # (row, col) pixels
    assert len(changed) > 0
    # the nose lies ahead of the robot along its heading (image rows grow downwards)
    cx, cy = r._px(*view.robot)
    ahead = (changed[:, 1] - cx) * math.cos(view.heading) - (changed[:, 0] - cy) * math.sin(view.heading)
    assert np.all(ahead > 0)
    r.close()
    assert env.render().shape == (600, 600, 3)
