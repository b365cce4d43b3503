"""vo_gym/VirtualObstacle-v0: API, the planner's path, sensing, termination, seeding, vectorisation."""

import copy
import dataclasses
import inspect
import math
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from _scenarios import WALLED
from gymnasium.wrappers import TimeLimit

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.config import FieldConfig, RobotConfig
from vo_gym.core.fitness import path_fitness
from vo_gym.core.forces import obstacle_geometry
from vo_gym.core.generators import random_scenario
from vo_gym.core.paper import DEFAULT_ROBOT
from vo_gym.core.planner import rollout
from vo_gym.core.scenarios import PAPER_SCENARIOS, Scenario
from vo_gym.sim.envs.config import VirtualObstacleConfig
from vo_gym.sim.envs.virtual_obstacle import ResetNeeded, VirtualObstacleEnv
from vo_gym.sim.sensing import Lidar, exact_directions, exact_geometry
from vo_gym.sim.wrappers import RescaleLambda

ENV_ID = "vo_gym/VirtualObstacle-v0"


def one_obstacle(name: str, start: list, goal: list, center: list, radius: float) -> Scenario:
    """A scenario with one obstacle (of radius 0: a point), coordinates in metres."""
    return Scenario(name=name, start=start, goal=goal, centers=[center], radii=[radius])


def run_episode(env, actions=None, seed=0, options=None):
    """Run one episode; return the observations, rewards, infos and the end flags."""
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards, infos = [obs], [], [info]
    k = 0
    while True:
        a = np.zeros(1, np.float32) if actions is None else actions(k)
        obs, r, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        infos.append(info)
        k += 1
        if terminated or truncated:
            return observations, rewards, infos, terminated, truncated


# -- registration and checkers -----------------------------------------------------------------------


def test_registered_and_made():
    assert ENV_ID in gym.registry
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, VirtualObstacleEnv)
    assert env.unwrapped.spec.id == ENV_ID
    assert env.action_space == gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    assert env.observation_space.dtype == np.float32
    assert env.observation_space.shape == (90 + 4,)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"scenario": "random"},
        {"scenario": "moving"},
        {"sensing": "exact", "lam": 0.5},
        {"sensing": "exact", "lidar_beams": 0, "scenario": "random"},
        pytest.param({"render_mode": "rgb_array", "scenario": "paper-a1"}, marks=pytest.mark.extra("render")),
    ],
)
def test_gymnasium_check_env(kwargs):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=kwargs.get("render_mode") is None)


@pytest.mark.parametrize("kwargs", [{"scenario": "random"}, {"lam": 0.48}])
def test_sb3_check_env_with_rescaled_action(kwargs):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    env = RescaleLambda(gym.make(ENV_ID, **kwargs))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)


@pytest.mark.integration
def test_make_in_a_fresh_subprocess(hang_timeout):
    code = (
        "import gymnasium as gym, numpy as np\n"
        "env = gym.make('vo_gym:vo_gym/VirtualObstacle-v0', scenario='random')\n"
        "obs, info = env.reset(seed=3)\n"
        "obs, r, te, tr, info = env.step(np.array([0.5], np.float32))\n"
        "print(type(env.unwrapped).__name__, obs.shape[0], np.isfinite(r))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=hang_timeout)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["VirtualObstacleEnv", "94", "True"]


def test_default_config_lists_the_arguments():
    cfg = VirtualObstacleEnv.default_config()
    assert isinstance(cfg, VirtualObstacleConfig)
    names = {f.name for f in dataclasses.fields(cfg) if f.init}
    for key in (
        "scenario",
        "diameter",
        "margin",
        "step",
        "sensing",
        "lam",
    ):
        assert key in names
    assert cfg.scenario == "paper-a3" and cfg.sensing == "lidar" and cfg.lam is None
    # the env's arguments are the configuration's fields, its render mode apart (as HighwayEnv's)
    params = set(inspect.signature(VirtualObstacleEnv.__init__).parameters) - {"self", "kwargs"}
    assert params == {"scenario", "config", "render_mode"}


# -- the planner's path ------------------------------------------------------------------------------


@pytest.mark.parametrize("kernel", ["fast", "core"])
@pytest.mark.parametrize("lam", [0.3, 0.48, 0.6, 0.78, 1.0, 1.5])
def test_exact_sensing_traces_the_planner_path_on_paper_a3(lam, kernel):
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=lam, kernel=kernel)
    _, _, infos, terminated, truncated = run_episode(env)
    res = rollout("paper-a3", RobotConfig(), lam)
    ref = res.path(0)
    path = np.asarray(infos[-1]["path"])
    assert not any(i["collided"] for i in infos)
    assert path.shape == ref.shape
    np.testing.assert_allclose(path, ref, rtol=0, atol=1e-9)
    assert infos[-1]["reached"] == bool(res.reached[0]) and terminated == bool(res.reached[0])
    assert infos[-1]["steps"] == int(res.steps[0])
    if res.reached[0]:
        assert infos[-1]["fitness"] == pytest.approx(float(res.fitness[0]), abs=1e-12)
        assert infos[-1]["alphapath"] == pytest.approx(float(res.alphapath[0]), abs=1e-12)
        assert infos[-1]["d"] == pytest.approx(float(res.d[0]), abs=1e-12)
    assert infos[-1]["min_safe"] == pytest.approx(float(res.min_safe[0]), abs=1e-12)


def test_exact_sensing_not_reached_is_truncated_at_the_planner_budget():
    lam = 3.0  # a weak virtual obstacle: the path circles and the budget runs out
    res = rollout("paper-a3", RobotConfig(), lam)
    assert not res.reached[0]
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=lam)
    _, _, infos, terminated, truncated = run_episode(env)
    assert truncated and not terminated
    np.testing.assert_allclose(infos[-1]["path"], res.path(0), atol=1e-9)
    assert infos[-1]["steps"] == int(res.steps[0]) == env.budget
    assert infos[-1]["fitness"] == math.inf and math.isfinite(infos[-1]["partial_fitness"])


@pytest.mark.parametrize("name, lam", [("paper-a1", 0.5), ("paper-a2", 0.4), ("paper-a2", 1.0)])
def test_exact_sensing_traces_the_planner_path_on_other_scenarios(name, lam):
    robot = RobotConfig(diameter=0.1, step=0.05, margin=0.02)
    env = VirtualObstacleEnv(name, sensing="exact", lam=lam, diameter=0.1, step=0.05, margin=0.02)
    _, _, infos, _, _ = run_episode(env)
    res = rollout(name, robot, lam)
    np.testing.assert_allclose(infos[-1]["path"], res.path(0), atol=1e-9)
    assert infos[-1]["reached"] == bool(res.reached[0])


def test_exact_sensing_random_scenario_static_matches_planner_until_contact():
    env = VirtualObstacleEnv("random", sensing="exact", lam=0.6)
    compared = 0
    for seed in range(8):
        _, _, infos, _, _ = run_episode(env, seed=seed)
        sc = env.scenario
        if any(i["collided"] for i in infos):
            continue
        res = rollout(sc, RobotConfig(), 0.6)
        np.testing.assert_allclose(infos[-1]["path"], res.path(0), atol=1e-9)
        compared += 1
    assert compared >= 3


def test_lidar_on_paper_a3_follows_the_planner_closely():
    """With the laser the distances are exact but the directions are quantised: the path stays close."""
    for lam in (0.48, 0.78):
        env = VirtualObstacleEnv("paper-a3", lam=lam)
        _, _, infos, terminated, _ = run_episode(env)
        assert terminated and infos[-1]["reached"] and not any(i["collided"] for i in infos)
        path = np.asarray(infos[-1]["path"])
        ref = rollout("paper-a3", RobotConfig(), lam).path(0)
        n = min(len(path), len(ref))
        assert np.abs(path[:n] - ref[:n]).max() < 0.05
        # and the laser's sensed distance of the point obstacle is its true distance at every point
        assert env.reading.obstacle_range[0] == pytest.approx(math.hypot(*(path[-1] - (0.0, 0.1))), abs=1e-12)


def test_lidar_sensed_nearest_distance_is_within_a_centimetre_along_episodes():
    env = VirtualObstacleEnv("random", lam=0.6)
    for seed in range(4):
        env.reset(seed=seed)
        for _ in range(60):
            rho = env._rho
            sensed = env.reading.obstacle_range
            i = int(np.argmin(rho))
            if rho[i] < env.lidar.max_range:
                assert abs(sensed[i] - rho[i]) <= 0.01
            _, _, te, tr, _ = env.step(None)
            if te or tr:
                break


def test_kernels_give_the_same_episodes():
    rng = np.random.default_rng(0)
    acts = rng.uniform(0, 1, (400, 1)).astype(np.float32)
    out = []
    for kernel in ("fast", "core"):
        env = VirtualObstacleEnv("random", kernel=kernel)
        out.append(run_episode(env, actions=lambda k: acts[k], seed=11))
    (o1, r1, i1, *_), (o2, r2, i2, *_) = out
    assert len(o1) == len(o2)
    np.testing.assert_allclose(np.array(o1), np.array(o2), atol=1e-6)
    np.testing.assert_allclose(r1, r2, atol=1e-9)
    np.testing.assert_allclose(i1[-1]["path"], i2[-1]["path"], atol=1e-12)


# -- actions -----------------------------------------------------------------------------------------


def test_fixed_lam_ignores_the_action():
    runs = []
    for act in (None, np.array([0.0], np.float32), np.array([np.nan]), "garbage"):
        env = VirtualObstacleEnv("paper-a3", lam=0.48, sensing="exact")
        _, _, infos, _, _ = run_episode(env, actions=lambda k, a=act: a)
        runs.append(infos[-1]["path"])
        assert all(i["lam"] == 0.48 for i in infos)
    for p in runs[1:]:
        np.testing.assert_array_equal(p, runs[0])


def test_action_is_lam_and_is_clipped():
    env = VirtualObstacleEnv("paper-a3", sensing="exact")
    paths = {}
    for lam_in, lam_eff in ((1.7, 1.0), (1.0, 1.0), (-0.3, 0.0), (0.0, 0.0), (0.48, 0.48)):
        a = np.array([lam_in], np.float32)
        obs, _, infos, _, _ = run_episode(env, actions=lambda k, a=a: a)
        assert all(i["lam"] == pytest.approx(lam_eff) for i in infos[1:])
        assert obs[-1][-1] == pytest.approx(lam_eff)
        paths[lam_in] = infos[-1]["path"]
    np.testing.assert_array_equal(paths[1.7], paths[1.0])
    np.testing.assert_array_equal(paths[-0.3], paths[0.0])
    # the action-driven path at a constant action is the fixed-lam path
    fixed = run_episode(VirtualObstacleEnv("paper-a3", sensing="exact", lam=float(np.float32(0.48))))[2][-1][
        "path"
    ]
    np.testing.assert_array_equal(paths[0.48], fixed)


@pytest.mark.parametrize("bad", [np.array([np.nan], np.float32), np.array([np.inf]), [float("-inf")]])
def test_non_finite_action_raises(bad):
    env = VirtualObstacleEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)


@pytest.mark.parametrize("bad", [np.array([0.1, 0.2]), "x", None, np.zeros((0,))])
def test_malformed_action_raises(bad):
    env = VirtualObstacleEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_step_before_reset_and_after_the_end():
    env = VirtualObstacleEnv(lam=0.48)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(None)
    run_episode(env)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(None)


# -- observations ------------------------------------------------------------------------------------


def test_observation_components(paper_a3):
    env = VirtualObstacleEnv("paper-a3", lam=0.7)
    obs, _ = env.reset(seed=0)
    n = env.lidar.n_beams
    goal, start = paper_a3.goal, paper_a3.start
    assert obs[n] == pytest.approx(2.5)  # distance to the goal
    assert obs[n + 1] == pytest.approx(0.0)  # the goal straight ahead
    assert obs[n + 2] == pytest.approx(0.0)  # heading east, at the goal
    assert obs[n + 3] == pytest.approx(0.7)
    np.testing.assert_allclose(obs[:n], env.reading.ranges / env.lidar.max_range, rtol=1e-6)
    for _ in range(12):
        obs, *_ = env.step(None)
    q = env.world.position
    dg = goal - np.array(q)
    assert obs[n] == pytest.approx(np.hypot(*dg), rel=1e-6)
    heading = math.atan2(*(env.path[-1] - env.path[-2])[::-1])
    assert obs[n + 2] == pytest.approx(heading, abs=1e-6)
    bearing = math.remainder(math.atan2(dg[1], dg[0]) - heading, 2 * math.pi)
    assert obs[n + 1] == pytest.approx(bearing, abs=1e-6)
    assert start is not None


def test_observation_without_lidar():
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lidar_beams=0, lam=0.5)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,) and env.observation_space.shape == (4,)
    assert env.observation_space.contains(obs)


def test_goal_distance_is_clipped_to_the_observation_bound():
    env = VirtualObstacleEnv("paper-a3", max_goal_distance=1.0, lam=0.5)
    obs, _ = env.reset(seed=0)
    assert obs[-4] == 1.0 and env.observation_space.contains(obs)


def test_random_episodes_observations_always_finite_and_in_the_space():
    """A few hundred random-scenario episodes with random (also out-of-range) actions."""
    env = gym.make(ENV_ID, scenario="random", max_episode_steps=25)
    space = env.observation_space
    rng = np.random.default_rng(0)
    episodes = 0
    for ep in range(300):
        obs, info = env.reset(seed=ep)
        assert obs.dtype == np.float32 and space.contains(obs) and np.all(np.isfinite(obs))
        while True:
            obs, r, te, tr, info = env.step(rng.uniform(-0.5, 1.5, 1).astype(np.float32))
            assert space.contains(obs) and np.all(np.isfinite(obs))
            assert isinstance(r, float) and math.isfinite(r)
            assert type(te) is bool and type(tr) is bool
            for key in ("safe", "min_safe", "alphapath", "d", "partial_fitness", "distance_to_goal", "time"):
                assert math.isfinite(info[key]), key
            if te or tr:
                break
        episodes += 1
    assert episodes == 300


def test_moving_scenarios_move_and_stay_in_the_space():
    env = VirtualObstacleEnv("moving", n_obstacles=8)
    obs, _ = env.reset(seed=4)
    c0 = np.array(env.world.centers)
    for _ in range(30):
        obs, r, te, tr, info = env.step(np.array([0.5], np.float32))
        assert env.observation_space.contains(obs)
        if te or tr:
            break
    assert not np.allclose(np.array(env.world.centers), c0)
    moving = env.world.motion.moving
    assert len(moving) == 4
    lo, hi = np.array(env.scenario.bounds[:2]), np.array(env.scenario.bounds[2:])
    r = env.scenario.radii[:, None]
    assert np.all(env.world.centers >= lo + r - 1e-9) and np.all(env.world.centers <= hi - r + 1e-9)


def test_waypoint_loops_in_the_env():
    sc = one_obstacle("loop", [-2.0, 0.0], [2.0, 0.0], [0.0, 1.5], 0.2)
    env = VirtualObstacleEnv(sc, loops={0: [[0.0, -1.5]]}, loop_speed=0.5, lam=0.5)
    env.reset(seed=0)
    for _ in range(10):
        env.step(None)
    np.testing.assert_allclose(env.world.centers[0], [0.0, 1.0], atol=1e-12)  # 0.5 m in 1 s


# -- rewards, termination and info -------------------------------------------------------------------


def test_reward_terms_and_reaching(paper_a3):
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=0.48)
    _, rewards, infos, terminated, truncated = run_episode(env)
    assert terminated and not truncated and infos[-1]["reached"]
    progress = sum(i["reward_terms"]["progress"] for i in infos[1:])
    assert progress == pytest.approx(2.5 / 0.1)  # from 2.5 m to 0 m, in steps
    assert sum(rewards) == pytest.approx(progress + 10.0)
    assert infos[-1]["reward_terms"]["reach"] == 10.0
    assert np.array_equal(infos[-1]["path"][-1], paper_a3.goal)
    assert all("path" not in i for i in infos[:-1])
    keys = {
        "reached",
        "collided",
        "stuck",
        "contacts",
        "safe",
        "min_safe",
        "alphapath",
        "d",
        "partial_fitness",
        "fitness",
        "lam",
        "steps",
        "distance_to_goal",
        "time",
        "reward_terms",
    }
    assert all(keys <= set(i) for i in infos)


def test_collision_terminates():
    """lam = 0 heads straight for the goal: the robot (radius 0.15) meets the point 0.1 m off its line."""
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=0.0)
    _, rewards, infos, terminated, truncated = run_episode(env)
    assert terminated and not truncated
    last = infos[-1]
    assert last["collided"] and not last["reached"] and last["contacts"] >= 1
    assert last["reward_terms"]["collision"] == -10.0
    assert last["fitness"] == math.inf
    assert rollout("paper-a3", RobotConfig(), 0.0).collided[0]


def test_collision_without_termination_goes_on():
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=0.0, terminate_on_collision=False)
    _, _, infos, terminated, truncated = run_episode(env)
    assert any(i["collided"] for i in infos[:-1])
    assert terminated or truncated
    assert len(infos) > 20


def test_stuck_terminates():
    """An exact zero of the force at the start: attraction 6 against a repulsion of 6."""
    sc = one_obstacle("stuck", [0.0, 0.0], [6.0, 0.0], [0.5, 0.0], 0.0)
    env = VirtualObstacleEnv(sc, sensing="exact", lam=0.5)
    _, _, infos, terminated, truncated = run_episode(env)
    assert terminated and infos[-1]["stuck"] and len(infos) == 2
    assert np.asarray(infos[-1]["path"]).shape == (1, 2)
    assert rollout(sc, RobotConfig(), 0.5).stuck[0]


def test_budget_and_max_episode_steps_truncate():
    env = VirtualObstacleEnv("paper-a3", lam=0.48, max_steps=5)
    _, _, infos, terminated, truncated = run_episode(env)
    assert truncated and not terminated and len(infos) == 6 and infos[-1]["steps"] == 5
    env = TimeLimit(VirtualObstacleEnv("paper-a3", lam=0.48), 7)  # the time limit is gymnasium's
    _, _, infos, terminated, truncated = run_episode(env)
    assert truncated and len(infos) == 8 and "path" not in infos[-1] and env.unwrapped.path.shape == (8, 2)
    env = gym.make(ENV_ID, lam=0.48, max_episode_steps=4)  # gymnasium's TimeLimit
    _, _, infos, terminated, truncated = run_episode(env)
    assert truncated and len(infos) == 5
    hint = r"unknown argument\(s\) \['max_episode_steps'\].*gym.make\(\.\.\., max_episode_steps=n\)"
    with pytest.raises(ValueError, match=hint):
        VirtualObstacleEnv(max_episode_steps=7)


def test_reached_needs_the_final_move_inside_the_budget():
    """With a budget of exactly the planner's steps the goal is still reached (the final move is free)."""
    res = rollout("paper-a3", RobotConfig(), 0.48)
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=0.48, max_steps=int(res.steps[0]))
    _, _, infos, terminated, _ = run_episode(env)
    assert terminated and infos[-1]["reached"]


# -- seeding, scenarios, copies ----------------------------------------------------------------------


def test_same_seed_same_episode():
    def episode(seed):
        env = gym.make(ENV_ID, scenario="random")
        env.action_space.seed(seed)
        obs, rewards, infos, *_ = run_episode(env, actions=lambda k: env.action_space.sample(), seed=seed)
        return np.array(obs), np.array(rewards), infos[-1]["path"], env.unwrapped.scenario

    a, b, c = episode(5), episode(5), episode(6)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])
    assert a[3] == b[3] and a[3] != c[3]


def test_reset_without_seed_draws_new_random_scenarios():
    env = VirtualObstacleEnv("random")
    env.reset(seed=1)
    first = env.scenario
    env.reset()
    assert env.scenario != first
    env.reset(seed=1)
    assert env.scenario == first


def test_random_scenarios_have_n_obstacles_and_free_start(tmp_path):
    env = VirtualObstacleEnv("random", n_obstacles=6, scenario_options={"radius_range": (0.2, 0.3)})
    for seed in range(5):
        env.reset(seed=seed)
        sc = env.scenario
        assert sc.n_obstacles == 6 and np.all((sc.radii >= 0.2) & (sc.radii <= 0.3))
        assert min(env._rho) > env.robot.radius
        assert sc.distance >= 3.0


def test_scenario_through_reset_options(tmp_path):
    f = tmp_path / "one.toml"
    f.write_text("start = [0.0, 0.0]\ngoal = [2.0, 0.0]\n[[obstacles]]\ncenter = [1.0, 0.6]\nradius = 0.2\n")
    env = VirtualObstacleEnv("paper-a3", lam=0.5)
    env.reset(seed=0, options={"scenario": str(f)})
    assert env.scenario.goal.tolist() == [2.0, 0.0]
    env.reset(seed=0, options={"scenario": "paper-a1"})
    assert env.scenario.name == "paper-a1"
    env.reset(seed=0, options={"scenario": PAPER_SCENARIOS["paper-a2"]})
    assert env.scenario.name == "paper-a2"
    env.reset(seed=0)  # options apply to one episode only
    assert env.scenario.name == "paper-a3"
    env.reset(seed=0, options={"scenario": "random"})
    assert env.scenario.name == "random"


@pytest.mark.parametrize(
    "options, match",
    [({"scenario": "nope"}, "options\\['scenario'\\]"), ({"speed": 1}, "unknown key"), ("x", "options")],
)
def test_bad_reset_options(options, match):
    env = VirtualObstacleEnv()
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_start_overlapping_an_obstacle_is_refused():
    sc = one_obstacle("tight", [0.0, 0.0], [2.0, 0.0], [0.2, 0.0], 0.1)
    with pytest.raises(ValueError, match="overlaps obstacle 0"):  # when the env is made (issue 17)
        VirtualObstacleEnv(sc)
    env = VirtualObstacleEnv()
    with pytest.raises(ValueError, match="overlaps obstacle 0"):  # a scenario given to reset
        env.reset(seed=0, options={"scenario": sc})
    sc2 = Scenario(name="wall", start=np.array([0.9, 0.0]), goal=np.array([0.0, 0.0]), bounds=(-1, -1, 1, 1))
    with pytest.raises(ValueError, match="does not fit inside the bounds"):
        VirtualObstacleEnv(sc2)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(diameter=-1.0), "diameter"),
        (dict(step=0.0), "step"),
        (dict(margin=-0.1), "margin"),
        (dict(sensing="radar"), "sensing"),
        (dict(lam=-0.1), "lam"),
        (dict(lam=float("nan")), "lam"),
        (dict(lam="0.5"), "lam"),
        (dict(render_mode="rgb"), "render_mode"),
        (dict(max_episode_steps=0), "max_episode_steps"),
        (dict(bogus=1), "bogus"),
        (dict(max_steps=0), "max_steps"),
        (dict(max_steps=2.5), "max_steps"),
        (dict(n_obstacles=-1), "n_obstacles"),
        (dict(scenario="random", scenario_options={"bogus": 1}), "scenario_options"),
        (dict(scenario="random", scenario_options={"radius_range": (0.5, 0.1)}), "radius_range"),
        (dict(scenario_options=[1, 2]), "scenario_options"),
        (dict(field={"zeta": -1.0}), "zeta"),
        (dict(field={"nope": 1.0}), "field"),
        (dict(field=3), "field"),
        (dict(fitness={"w": -1.0}), "w"),
        (dict(planner={"budget_factor": 0}), "budget_factor"),
        (dict(lidar_beams=2), "lidar_beams"),
        (dict(lidar_beams=0), "lidar_beams"),
        (dict(lidar_range=0.0), "lidar_range"),
        (dict(sensing="exact", lidar_beams=0, lidar_range=-1.0), "lidar_range"),
        (dict(dt=0.0), "dt"),
        (dict(substeps=0), "substeps"),
        (dict(scenario="random", scenario_options={"wall_clearance": 3.0}), "wall_clearance"),
        (dict(loop_speed=0.0), "loop_speed"),
        (dict(loops=[1]), "loops"),
        (dict(progress_weight=float("nan")), "progress_weight"),
        (dict(reach_bonus=float("inf")), "reach_bonus"),
        (dict(collision_penalty="x"), "collision_penalty"),
        (dict(terminate_on_collision="yes"), "terminate_on_collision"),
        (dict(max_goal_distance=0.0), "max_goal_distance"),
        (dict(kernel="gpu"), "kernel"),
        (dict(render_size=10), "render_size"),
        (dict(scenario="nope"), "scenario"),
        (dict(scenario=42), "scenario"),
    ],
)
def test_bad_configuration_raises_naming_it(kwargs, name):
    with pytest.raises(ValueError, match=name):
        env = VirtualObstacleEnv(**kwargs)
        env.reset(seed=0)


def test_bad_configuration_through_gym_make():
    with pytest.raises(ValueError, match="diameter"):
        gym.make(ENV_ID, diameter=0.0)


def test_bad_loops_are_reported_at_reset():
    env = VirtualObstacleEnv("paper-a3", loops={5: [[0, 0]]})
    with pytest.raises(ValueError, match="loops"):
        env.reset(seed=0)


def test_config_objects_and_dicts():
    env = VirtualObstacleEnv(
        "paper-a3", field=FieldConfig(rho0=1.5), fitness={"w": 10.0}, planner={"budget_factor": 2.0}
    )
    env.reset(seed=0)
    assert env.field_config.rho0 == 1.5 and env.config.fitness.w == 10.0
    assert env.budget == math.ceil(2.0 * 2.5 / 0.1)
    assert env.lidar.max_range == 3.0  # 2 rho0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"scenario": "random"},
        {"scenario": "barn-train", "guide": "global-path"},
        {"scenario": "map:tb3_sandbox", "scenario_options": {"min_distance": 1.0}},
    ],
)
def test_pickle_and_deepcopy_mid_episode(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step(rng.uniform(0, 1, 1).astype(np.float32))
    clones = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    acts = rng.uniform(0, 1, (20, 1)).astype(np.float32)
    ref = [env.step(a) for a in acts]
    for clone in clones:
        out = [clone.step(a) for a in acts]
        for (o1, r1, *_), (o2, r2, *_) in zip(ref, out):
            np.testing.assert_array_equal(o1, o2)
            assert r1 == r2


@pytest.mark.integration
def test_async_vector_env():
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make("vo_gym:vo_gym/VirtualObstacle-v0", scenario="random", max_episode_steps=30)] * 2,
        context="spawn",
    )
    try:
        obs, infos = envs.reset(seed=[1, 2])
        assert obs.shape == (2, 94) and obs.dtype == np.float32
        for _ in range(40):
            obs, r, te, tr, infos = envs.step(envs.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
        assert not np.array_equal(obs[0], obs[1])
    finally:
        envs.close()


@pytest.mark.integration
def test_sb3_subproc_vec_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(
        "vo_gym:vo_gym/VirtualObstacle-v0",
        n_envs=2,
        seed=0,
        vec_env_cls=SubprocVecEnv,
        vec_env_kwargs={"start_method": "spawn"},
        wrapper_class=RescaleLambda,
        env_kwargs={"scenario": "random", "max_episode_steps": 20},
    )
    try:
        obs = venv.reset()
        assert obs.shape == (2, 94)
        for _ in range(30):
            obs, r, done, infos = venv.step(np.random.uniform(-1, 1, (2, 1)).astype(np.float32))
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))
    finally:
        venv.close()


@pytest.mark.extra("render")
def test_human_render_mode_headless():
    env = VirtualObstacleEnv("paper-a3", lam=0.48, render_mode="human")
    env.reset(seed=0)
    assert env.step(None)[0] is not None
    assert env.render() is None
    env.close()


def test_fitness_in_info_matches_the_core_on_lidar_paths(paper_a3):
    env = VirtualObstacleEnv("paper-a3", lam=0.6)
    _, _, infos, _, _ = run_episode(env)
    sc = paper_a3
    terms = path_fitness(infos[-1]["path"], sc.centers, sc.radii, env.robot, reached=infos[-1]["reached"])
    assert infos[-1]["fitness"] == pytest.approx(terms.fitness, abs=1e-12)
    assert infos[-1]["min_safe"] == pytest.approx(terms.min_safe, abs=1e-12)


def test_blocked_final_move_still_ends_the_episode():
    """A goal the robot cannot occupy (a point 0.1 m from it, robot radius 0.15) without termination on
    contact: the failed final moves count against the budget, so the episode is truncated."""
    sc = one_obstacle("blocked", [0.0, 0.0], [1.0, 0.0], [1.1, 0.0], 0.0)
    env = VirtualObstacleEnv(sc, sensing="exact", lam=0.0, terminate_on_collision=False, max_steps=40)
    _, _, infos, terminated, truncated = run_episode(env)
    assert truncated and not terminated and not infos[-1]["reached"]
    assert any(i["collided"] for i in infos) and infos[-1]["steps"] >= 40


def test_classic_apf_without_the_virtual_obstacle_equals_the_planner():
    """``virtual_obstacle=False`` is the core planner's ``lam=None``: on the GNRON line it stalls."""
    import gymnasium as gym

    env = gym.make(
        "vo_gym/VirtualObstacle-v0",
        scenario="paper-a1",
        sensing="exact",
        virtual_obstacle=False,
        diameter=0.2,
        step=0.1,
        margin=0.05,
    )
    env.reset(seed=0)
    while True:
        _, _, term, trunc, info = env.step(np.array([0.0], dtype=np.float32))  # the action is ignored
        if term or trunc:
            break
    ref = rollout("paper-a1", RobotConfig(0.2, 0.1, 0.05), None)
    assert not info["reached"] and not ref.reached[0]
    np.testing.assert_allclose(info["path"], ref.path(0), atol=1e-9)
    with pytest.raises(ValueError, match="virtual_obstacle"):
        gym.make("vo_gym/VirtualObstacle-v0", virtual_obstacle="no")


# -- bounded work, one-line errors, resets -----------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, cap",
    [
        (dict(step=1e-300), "VirtualObstacleConfig.MAX_BUDGET"),
        (dict(scenario="random", step=1e-300), "VirtualObstacleConfig.MAX_BUDGET"),
        (dict(max_steps=10**7), "VirtualObstacleConfig.MAX_BUDGET"),
        (dict(substeps=1e9), "VirtualObstacleConfig.MAX_SUBSTEPS"),
        (dict(lidar_beams=1e7), "VirtualObstacleConfig.MAX_LIDAR_BEAMS"),
        (dict(scenario="random", n_obstacles=10**9), "vo_gym.core.generators.MAX_OBSTACLES"),
        (dict(render_size=10**6), "VirtualObstacleConfig.MAX_RENDER_SIZE"),
    ],
)
def test_requests_beyond_a_cap_are_refused_at_construction_in_one_line(kwargs, cap):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # step < radius warnings are not the point here
        with pytest.raises(ValueError) as exc:
            gym.make(ENV_ID, **kwargs)
    msg = str(exc.value)
    assert cap in msg and "to go " in msg and "\n" not in msg
    assert list(kwargs)[-1] in msg


def test_the_budget_cap_names_the_smallest_step():
    """paper-a3's start-goal distance is 2.5 m: budget 10 * 2.5 / step <= 1e6 needs step >= 2.5e-5 m."""
    with pytest.raises(
        ValueError, match=r"the step must be >= 2\.5e-05 m for a start-goal distance of 2\.5 m;"
    ):
        VirtualObstacleEnv("paper-a3", step=2e-5)
    env = VirtualObstacleEnv("paper-a3", step=2.5e-5)  # exactly at the cap
    env.reset(seed=0)
    assert env.budget == VirtualObstacleConfig.MAX_BUDGET


def test_caps_can_be_raised(monkeypatch):
    monkeypatch.setattr(VirtualObstacleConfig, "MAX_SUBSTEPS", 5000)
    assert VirtualObstacleEnv(substeps=5000).config.substeps == 5000
    with pytest.raises(ValueError, match="MAX_SUBSTEPS"):
        VirtualObstacleEnv(substeps=5001)


def test_the_budget_is_checked_for_a_scenario_passed_at_reset():
    big = Scenario(
        name="far",
        start=np.array([0.0, 0.0]),
        goal=np.array([1e5, 0.0]),
        centers=np.zeros((0, 2)),
        radii=np.zeros(0),
    )
    env = VirtualObstacleEnv("paper-a3", sensing="exact")
    with pytest.raises(ValueError, match="scenario 'far'.*MAX_BUDGET"):
        env.reset(seed=0, options={"scenario": big})


def test_step_none_with_the_action_as_lam_says_what_was_expected():
    env = VirtualObstacleEnv()
    env.reset(seed=0)
    with pytest.raises(
        ValueError, match=r"action must be an array of shape \(1,\) holding lam in \[0, 1\], got None"
    ):
        env.step(None)


def test_step_after_a_failed_reset_needs_a_reset():
    from gymnasium.error import ResetNeeded as GymResetNeeded

    bad = one_obstacle("blocked", [0.0, 0.0], [3.0, 0.0], [0.1, 0.0], 0.05)
    env = VirtualObstacleEnv("paper-a3", lam=0.5)
    env.reset(seed=0)
    env.step(None)
    with pytest.raises(ValueError, match="overlaps"):
        env.reset(seed=0, options={"scenario": bad})
    with pytest.raises(
        ResetNeeded, match="the last reset\\(\\) raised an error: call reset\\(\\) first"
    ) as exc:
        env.step(None)
    assert isinstance(exc.value, GymResetNeeded) and isinstance(exc.value, RuntimeError)
    env.reset(seed=0)  # a good reset makes it usable again
    env.step(None)


def test_unknown_scenario_lists_every_valid_name():
    with pytest.raises(ValueError) as exc:
        VirtualObstacleEnv("nope")
    assert str(exc.value) == (
        "scenario must be one of ['paper-a1', 'paper-a2', 'paper-a3', 'random', 'moving', 'barn-test', "
        "'barn-train'], barn:0..barn:299, map:<name> (depot, warehouse, tb3_sandbox, turtlebot3_world), a "
        ".toml/.json/.yaml file, a Scenario or a list of them, got 'nope'"
    )


def test_defaults_are_the_paper_robot():
    env = VirtualObstacleEnv()
    assert env.robot == DEFAULT_ROBOT
    cfg = VirtualObstacleEnv.default_config()
    assert (cfg.diameter, cfg.step, cfg.margin) == (0.3, 0.1, 0.113)


def test_virtual_obstacle_position_is_the_cores():
    """At the start of paper-a3 with exact sensing: rho_vo = (rho_g + min rho) / 2 behind the robot."""
    env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=0.5)
    env.reset(seed=0)
    sc = env.scenario
    rho, _ = obstacle_geometry(sc.start, sc.centers, sc.radii)
    dg = sc.goal - sc.start
    rho_g = np.hypot(*dg)
    expected = sc.start - 0.5 * (rho_g + rho.min()) * dg / rho_g
    np.testing.assert_allclose(env.virtual_obstacle(), expected, rtol=0, atol=1e-12)


def test_the_reward_is_the_sum_of_its_named_terms():
    env = VirtualObstacleEnv("random", lam=0.3, terminate_on_collision=False)
    env.reset(seed=4)
    for _ in range(60):
        _, reward, terminated, truncated, info = env.step(None)
        assert reward == sum(info["reward_terms"].values())
        assert set(info["reward_terms"]) == {"progress", "reach", "collision"}
        if terminated or truncated:
            break


def test_info_entries_keep_one_type_and_the_path_is_a_tuple_of_points():
    env = VirtualObstacleEnv("moving", terminate_on_collision=False)
    types = None
    rng = np.random.default_rng(0)
    for ep in range(3):
        _, info = env.reset(seed=ep)
        while True:
            t = {k: type(v) for k, v in info.items() if k != "path"}
            t.update({("reward_terms", k): type(v) for k, v in info["reward_terms"].items()})
            types = types or t
            assert t == types
            _, _, terminated, truncated, info = env.step(rng.uniform(0, 1, 1).astype(np.float32))
            if terminated or truncated:
                break
        assert isinstance(info["path"], tuple) and all(
            isinstance(p, tuple) and len(p) == 2 for p in info["path"]
        )
        np.testing.assert_array_equal(np.asarray(info["path"]), env.path)
    assert types["reached"] is bool and types["steps"] is int and types["safe"] is float
    assert types[("reward_terms", "progress")] is float


# -- random scenarios fit every documented robot ---------------------------------------------------


@pytest.mark.parametrize("kind", ["random", "moving"])
def test_random_and_moving_scenarios_fit_robots_up_to_a_metre(kind):
    failures = []
    for diameter in np.round(np.arange(0.2, 1.01, 0.1), 2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = VirtualObstacleEnv(kind, diameter=float(diameter), step=float(diameter) / 2)
        R = env.robot.radius
        for seed in range(150):
            try:
                env.reset(seed=seed)
            except ValueError as exc:
                failures.append((diameter, seed, str(exc)))
                continue
            sc = env.scenario
            lo, hi = np.array(sc.bounds[:2]) + R, np.array(sc.bounds[2:]) - R
            assert np.all(sc.start >= lo) and np.all(sc.start <= hi)
            assert np.all(sc.goal >= lo) and np.all(sc.goal <= hi)
    assert failures == []


def test_the_default_robot_keeps_its_random_scenarios():
    """wall_clearance 0.25 m for robots up to 0.5 m across: the same draws as before it existed."""
    env = VirtualObstacleEnv("random")
    env.reset(seed=7)
    ref = random_scenario(np.random.default_rng(7), 10, clearance=0.5)  # what the env drew so far
    np.testing.assert_array_equal(env.scenario.start, ref.start)
    np.testing.assert_array_equal(env.scenario.centers, ref.centers)


def test_generator_wall_clearance():
    for seed in range(50):
        sc = random_scenario(np.random.default_rng(seed), 5, wall_clearance=1.0)
        assert np.all(np.abs(sc.start) <= 2.0) and np.all(np.abs(sc.goal) <= 2.0)
    with pytest.raises(ValueError, match="wall_clearance must be below the arena's half width 3.0"):
        random_scenario(np.random.default_rng(0), wall_clearance=3.0)
    with pytest.raises(ValueError, match="could not draw a start and a goal"):
        random_scenario(np.random.default_rng(0), min_distance=7.7, max_tries=50)


# -- no passing through walls or obstacles --------------------------------------------------------------


def _run_fixed(env, seed):
    env.reset(seed=seed)
    infos = []
    while True:
        _, _, terminated, truncated, info = env.step(None)
        infos.append(info)
        if terminated or truncated:
            return env.unwrapped.path, infos


def test_the_robot_pushed_into_a_wall_stays_in_the_arena():
    """Seed 61: the goal lies near the top wall; the robot used to sink through it and 'reach' the goal."""
    env = VirtualObstacleEnv("random", diameter=0.3, step=0.15, lam=0.5, terminate_on_collision=False)
    path, infos = _run_fixed(env, 61)
    assert path[:, 1].max() <= 3.0 - 0.15
    assert any(i["collided"] for i in infos) and not infos[-1]["reached"]


@pytest.mark.parametrize("kind", ["random", "moving"])
def test_step_equal_to_the_radius_never_leaves_the_arena_nor_enters_an_obstacle(kind):
    for seed in range(25):
        lam = [0.0, 0.1, 0.5][seed % 3]
        env = VirtualObstacleEnv(
            kind,
            diameter=0.3,
            step=0.15,
            lam=lam,
            terminate_on_collision=False,
            sensing="exact",
            max_steps=300,
        )
        env.reset(seed=seed)
        R = env.robot.radius
        lo, hi = np.array(env.scenario.bounds[:2]) + R, np.array(env.scenario.bounds[2:]) - R
        while True:
            _, _, terminated, truncated, _ = env.step(None)
            q = np.array(env.world.position)
            assert np.all(q >= lo) and np.all(q <= hi), (seed, q)
            centres = env.world.centers
            assert np.all(np.hypot(*(q - centres).T) >= env.scenario.radii), seed
            if terminated or truncated:
                break


def test_a_robot_squeezed_against_a_wall_by_a_moving_obstacle_is_moved_clear():
    """A moving scenario where an obstacle presses the robot (diameter 0.5) against the wall x = 3 with a
    second obstacle below it: the robot used to be run over (its centre inside the obstacle). Now it
    ends every step clear of every obstacle and inside the arena."""
    env = VirtualObstacleEnv("moving", diameter=0.5, step=0.1, terminate_on_collision=False, lam=0.0578)
    env.reset(seed=7079)
    R = env.robot.radius
    lo, hi = np.array(env.scenario.bounds[:2]) + R, np.array(env.scenario.bounds[2:]) - R
    contacts = 0
    while True:
        _, _, terminated, truncated, info = env.step(None)
        contacts += info["collided"]
        q = np.array(env.world.position)
        assert np.all(q >= lo) and np.all(q <= hi)
        assert np.all(np.hypot(*(q - env.world.centers).T) >= env.scenario.radii + R)
        if terminated or truncated:
            break
    assert contacts > 20


def test_env_and_core_planner_agree_on_collided():
    """Exact sensing on static random scenarios: the env's contact (its first one ends the episode) is
    flagged exactly when the core planner flags its path as colliding (both use vo_gym.core.geometry)."""
    agree = collided = 0
    for seed in range(8):
        sc = random_scenario(np.random.default_rng(seed), 10, clearance=0.5)
        lams = [0.0, 0.2, 0.5, 1.0]
        res = rollout(sc, RobotConfig(), np.array(lams))
        for i, lam in enumerate(lams):
            env = VirtualObstacleEnv(sc, sensing="exact", lam=lam)
            _, _, infos, _, _ = run_episode(env)
            env_collided = any(info["collided"] for info in infos)
            assert env_collided == bool(res.collided[i]), (seed, lam)
            agree += 1
            collided += env_collided
    assert agree == 32 and 0 < collided < 32


@pytest.mark.parametrize(
    "kwargs",
    [
        {"scenario": "random"},
        {"scenario": "moving"},
        {"scenario": "random", "sensing": "exact"},
        {"scenario": "moving", "lidar_beams": 7, "lidar_range": 1.0, "terminate_on_collision": False},
        {"scenario": "paper-a3"},  # no walls
    ],
)
def test_sensing_along_episodes_is_the_separate_pieces_and_observations_are_new_arrays(kwargs):
    """At every position the env's one compiled sensing call equals exact_geometry, wall_ranges and
    Lidar.sense (the observation's beams bit for bit); an observation is never changed by later steps."""
    env = VirtualObstacleEnv(**kwargs)
    u = env
    ref = Lidar(u.lidar.n_beams, u.lidar.max_range)
    rng = np.random.default_rng(0)
    for ep in range(4):
        obs, info = env.reset(seed=ep)
        kept = [(obs, obs.copy())]
        ref.set_walls(env.scenario.bounds)
        while True:
            w = env.world
            g = exact_geometry(w.px, w.py, w.cx, w.cy, env.scenario.radii.tolist())
            walls = ref.wall_ranges(w.px, w.py) if env.scenario.bounds is not None else None
            reading, srho, ux, uy = ref.sense(*g, env.scenario.radii.tolist(), walls)
            if env.config.sensing == "exact":
                srho, (ux, uy) = g[3], exact_directions(*g[:3])
            n = ref.n_beams
            beams = np.empty(n, dtype=np.float32)
            np.divide(reading.ranges, ref.max_range, out=beams, casting="unsafe")
            assert obs[:n].tobytes() == beams.tobytes()
            assert env.reading.ranges.tobytes() == reading.ranges.tobytes()
            assert env.reading.obstacle_beam == reading.obstacle_beam
            assert env._rows == (srho, ux, uy)
            assert info["safe"] == (min(g[3]) - (env.robot.radius + env.robot.margin) if g[3] else math.inf)
            obs, _, te, tr, info = env.step(rng.uniform(0, 1, 1).astype(np.float32))
            kept.append((obs, obs.copy()))
            if te or tr:
                break
        assert len({id(o) for o, _ in kept}) == len(kept)
        assert all(o.tobytes() == c.tobytes() for o, c in kept)


def test_the_observation_of_a_stuck_step_is_a_new_array():
    """The robot cannot move (no new sensing): the observation is still a new array, the last one intact."""
    sc = one_obstacle("stuck", [0.0, 0.0], [6.0, 0.0], [0.5, 0.0], 0.0)
    env = VirtualObstacleEnv(sc, lam=0.5)  # the lidar sees the point straight ahead, exactly
    obs0, _ = env.reset(seed=0)
    copy0 = obs0.copy()
    obs1, _, terminated, _, info = env.step(None)
    assert terminated and info["stuck"]
    assert obs1 is not obs0 and obs0.tobytes() == copy0.tobytes()
    n = env.lidar.n_beams
    assert obs1[:n].tobytes() == obs0[:n].tobytes() and obs1[n + 3] == np.float32(0.5)


# -- real worlds: BARN, ROS maps, groups, the global path -------------------------------------------------


def _reference_loop(sc, robot, lam, field, guide="direct", distance=1.0, search=2.0, budget=None):
    """The paper's planner step by step from the reference functions: reference_direction (with the
    scenario's groups) towards the goal, or towards the core's lookahead point on the global path; the
    final move onto the goal, the budget; positions until the end (no contacts looked at)."""
    from vo_gym.core.forces import reference_direction
    from vo_gym.core.global_path import lookahead, plan_global_path

    path = plan_global_path(sc, robot.radius, margin=robot.margin) if guide == "global-path" else None
    q, progress, points = sc.start.copy(), 0.0, [sc.start.copy()]
    for t in range(budget + 1):
        if math.hypot(*(sc.goal - q)) <= robot.step:
            return np.array([*points, sc.goal])
        if t >= budget:
            break
        aim = sc.goal
        if path is not None:
            aim, progress = lookahead(path, q, progress, distance, search=search)
        d, stuck = reference_direction(
            q[None], aim, sc.centers, sc.radii, np.array([lam]), field, groups=sc.groups
        )
        if stuck[0]:
            break
        q = q + robot.step * d[0]
        points.append(q)
    return np.array(points)


def test_barn_worlds_and_sets_are_scenarios_drawn_with_the_envs_seed():
    from vo_gym.core.barn import BARN_TEST_WORLDS, BARN_TRAIN_WORLDS, barn_world

    env = VirtualObstacleEnv("barn:17", lam=0.5)
    env.reset(seed=0)
    assert env.scenario is barn_world(17)
    for name, worlds in (("barn-test", BARN_TEST_WORLDS), ("barn-train", BARN_TRAIN_WORLDS)):
        env = VirtualObstacleEnv(name, lam=0.5)
        drawn = []
        for seed in range(40):
            env.reset(seed=seed)
            drawn.append(env.scenario.name)
        assert {int(n.split(":")[1]) for n in drawn} <= set(worlds) and len(set(drawn)) > 15
        again = VirtualObstacleEnv(name, lam=0.5)
        assert [again.reset(seed=s)[1] is not None and again.scenario.name for s in range(40)] == drawn


def test_maps_draw_their_start_and_goal_from_the_envs_seed():
    env = VirtualObstacleEnv("map:tb3_sandbox", lam=0.5)
    ends = []
    for seed in (0, 1, 2, 0):
        env.reset(seed=seed)
        sc = env.scenario
        ends.append((*sc.start.tolist(), *sc.goal.tolist()))
        assert sc.name == "map:tb3_sandbox" and sc.groups is not None and sc.occupancy is not None
        assert np.hypot(*(sc.goal - sc.start)) >= 2.0  # map_scenario's min_distance
        clear = max(0.3, env.robot.radius + env.robot.margin)  # the env's min_clearance
        for p in (sc.start, sc.goal):
            assert (np.hypot(*(sc.centers - p).T) - sc.radii).min() >= clear - 1e-9
    assert ends[0] == ends[3] and len(set(ends)) == 3
    given = {"start": [-1.125, 1.625], "goal": [1.975, -0.475]}
    fixed = VirtualObstacleEnv("map:tb3_sandbox", lam=0.5, scenario_options=given)
    for seed in (0, 5):
        fixed.reset(seed=seed)
        assert (
            fixed.scenario.start.tolist() == given["start"] and fixed.scenario.goal.tolist() == given["goal"]
        )
    half = VirtualObstacleEnv(
        "map:tb3_sandbox", lam=0.5, scenario_options={"start": given["start"], "min_distance": 1.0}
    )
    half.reset(seed=3)
    assert half.scenario.start.tolist() == given["start"] and half.scenario.goal.tolist() != given["goal"]


def test_a_maps_yaml_file_and_reset_options_with_a_map():
    from importlib import resources

    yaml_path = str(resources.files("vo_gym").joinpath("data/maps/turtlebot3_world.yaml"))
    env = VirtualObstacleEnv(yaml_path, lam=0.5)
    env.reset(seed=1)
    assert env.scenario.name == "turtlebot3_world" and env.scenario.occupancy is not None
    env = VirtualObstacleEnv("paper-a3", lam=0.5)
    opts = {"start": [1.225, 1.575], "goal": [0.675, -0.425]}
    env.reset(seed=0, options={"scenario": "map:turtlebot3_world", "scenario_options": opts})
    assert env.scenario.start.tolist() == opts["start"]
    env.reset(seed=0)
    assert env.scenario.name == "paper-a3"
    env.reset(seed=0, options={"scenario": ["barn:4", "paper-a2"]})
    assert env.scenario.name in ("barn:4", "paper-a2")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"scenario": "barn:300"}, "BARN world index must be an integer in 0..299, got 300"),
        ({"scenario": "barn:x"}, "expected barn:<index>"),
        ({"scenario": "map:nope"}, "map must be one of"),
        ({"scenario": "/nonexistent/map.yaml"}, "does not exist"),
        (
            {"scenario": "map:tb3_sandbox", "scenario_options": {"origin": 1}},
            r"unknown key\(s\) \['origin'\]",
        ),
        ({"scenario": "map:tb3_sandbox", "scenario_options": {"start": [50.0, 50.0]}}, "outside the map"),
        ({"scenario": "map:tb3_sandbox", "scenario_options": {"start": [-1.1, -1.1]}}, "inside an obstacle"),
        ({"scenario": "map:tb3_sandbox", "scenario_options": {"min_clearance": 9.0}}, "found no"),
        ({"scenario": []}, "must not be an empty list"),
        ({"scenario": ["paper-a3", "random"]}, r"scenario\[1\] is 'random'"),
        ({"scenario": ["map:depot"]}, "give a map as the scenario itself"),
        ({"guide": "path"}, "guide must be one of"),
        ({"lookahead": 0.0}, "lookahead must be > 0"),
        ({"lookahead_search": -1.0}, "lookahead_search must be >= 0"),
        ({"guide": "global-path", "scenario": "moving"}, "needs static obstacles"),
    ],
)
def test_bad_real_world_arguments_are_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as exc:
        VirtualObstacleEnv(**kwargs)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"scenario": "paper-a3", "scenario_options": {"start": [0, 0]}}, "scenario_options apply to a map"),
        ({"scenario_options": {"start": [0, 0]}}, "scenario_options apply to a map"),
        ({"scenario": "map:tb3_sandbox", "scenario_options": {"goal": [99, 0]}}, "outside the map"),
        ({"scenario": "barn:-1"}, "expected barn:<index>"),
    ],
)
def test_bad_real_world_reset_options_are_one_line(options, match):
    env = VirtualObstacleEnv("paper-a3", lam=0.5)
    with pytest.raises(ValueError, match=match) as exc:
        env.reset(seed=0, options=options)
    assert "\n" not in str(exc.value)


def test_no_global_path_is_refused_at_reset_in_one_line():
    with pytest.raises(ValueError, match="guide='global-path' on scenario 'walled': no path") as exc:
        VirtualObstacleEnv(WALLED, guide="global-path", lam=0.5)
    assert "\n" not in str(exc.value)
    env = VirtualObstacleEnv("paper-a3", guide="global-path", lam=0.5)
    with pytest.raises(ValueError, match="no path"):
        env.reset(options={"scenario": WALLED})


@pytest.mark.parametrize("name, lam", [("barn:17", 0.5), ("barn:40", 0.3), ("barn:121", 0.8)])
def test_exact_sensing_traces_the_planner_path_on_barn_worlds(name, lam):
    """Through the index (a BARN world's hundreds of circles), the planner's path to 1e-9, until a contact."""
    env = VirtualObstacleEnv(name, sensing="exact", lam=lam)
    assert env.reset(seed=0) and env.world.index is not None
    _, _, infos, _, _ = run_episode(env)
    res = rollout(name, env.robot, lam)
    path, ref = np.asarray(infos[-1]["path"]), res.path(0)
    if any(i["collided"] for i in infos):
        ref = ref[: len(path)]
    else:
        assert infos[-1]["reached"] == bool(res.reached[0]) and infos[-1]["steps"] == int(res.steps[0])
    np.testing.assert_allclose(path[: len(ref)], ref, rtol=0, atol=1e-9)
    assert len(path) == len(ref)


#: Worlds of grouped obstacles (maps' regions of cells, BARN's touching cylinders), straight to the goal and
#: along the global path: both the reference loop and the planner are traced on these.
GROUPED_WORLDS = [
    ("map:tb3_sandbox", "direct", 0.6),
    ("map:tb3_sandbox", "global-path", 0.6),
    ("barn:17", "global-path", 0.5),
    ("barn:0", "global-path", 0.45),
]


@pytest.mark.parametrize("name, guide, lam", GROUPED_WORLDS)
def test_exact_sensing_traces_the_reference_loop_with_groups_and_the_global_path(name, guide, lam):
    """The env's path against the reference functions step by step (reference_direction with the groups;
    the core's lookahead), until a contact (the env stops there)."""
    opts = {"start": [-1.125, 1.625], "goal": [1.975, -0.475]} if name.startswith("map:") else None
    env = VirtualObstacleEnv(
        name, sensing="exact", lam=lam, guide=guide, lookahead=0.8, scenario_options=opts
    )
    _, _, infos, _, _ = run_episode(env)
    sc = env.scenario
    ref = _reference_loop(sc, env.robot, lam, sc.field_config, guide, 0.8, 2.0, env.budget)
    path = np.asarray(infos[-1]["path"])
    assert len(path) > 20
    if not any(i["collided"] for i in infos):
        assert len(path) == len(ref) and infos[-1]["reached"] == bool(np.all(ref[-1] == sc.goal))
    np.testing.assert_allclose(path, ref[: len(path)], rtol=0, atol=1e-9)


def test_the_global_path_mode_aims_at_the_lookahead_point_and_observes_the_real_goal():
    from vo_gym.core.global_path import lookahead

    env = VirtualObstacleEnv("barn:60", lam=0.5, guide="global-path", lookahead=0.7, lookahead_search=1.5)
    obs, info = env.reset(seed=0)
    gp = env.global_path
    assert (
        gp is not None
        and np.array_equal(gp.points[0], env.scenario.start)
        and np.array_equal(gp.points[-1], env.scenario.goal)
    )
    progress = 0.0
    for _ in range(60):
        q = np.array(env.world.position)
        point, progress = lookahead(gp, q, progress, 0.7, search=1.5)
        assert info["lookahead"].dtype == np.float64 and info["lookahead"].tolist() == point.tolist()
        n = env.lidar.n_beams
        assert obs[n] == pytest.approx(min(10.0, float(np.hypot(*(env.scenario.goal - q)))), abs=1e-5)
        obs, _, te, tr, info = env.step(None)
        if te or tr:
            break
    direct = VirtualObstacleEnv("barn:60", lam=0.5)
    assert "lookahead" not in direct.reset(seed=0)[1] and direct.global_path is None


def test_indexed_sensing_gives_the_episodes_of_the_per_obstacle_arrays(monkeypatch):
    """A static random scene of 80 circles is sensed through an index (INDEX_MIN_CIRCLES = 64); with the index
    switched off the env's per-obstacle arrays give the very same episodes."""
    import vo_gym.sim.index as index_module

    rng = np.random.default_rng(0)
    acts = rng.uniform(0, 1, (300, 1)).astype(np.float32)
    for sensing in ("lidar", "exact"):
        runs = []
        for threshold in (64, 10**9):
            monkeypatch.setattr(index_module, "INDEX_MIN_CIRCLES", threshold)
            env = VirtualObstacleEnv(
                "random", n_obstacles=80, sensing=sensing, scenario_options={"arena": 5.0}, max_steps=250
            )
            out = []
            for seed in range(3):
                out.append(run_episode(env, actions=lambda k: acts[k % 300], seed=seed))
                assert (env.world.index is not None) == (threshold == 64)
            runs.append(out)
        for (o1, r1, i1, *_), (o2, r2, i2, *_) in zip(*runs):
            np.testing.assert_array_equal(np.array(o1), np.array(o2))
            assert r1 == r2
            for a, b in zip(i1, i2):
                assert {k: v for k, v in a.items() if k != "path"} == {
                    k: v for k, v in b.items() if k != "path"
                }
            assert i1[-1]["path"] == i2[-1]["path"]


def test_a_maps_world_is_restarted_across_episodes_with_the_episodes_of_new_worlds():
    kw = dict(scenario="map:tb3_sandbox", scenario_options={"min_distance": 1.0})
    rng = np.random.default_rng(1)
    acts = rng.uniform(0.0, 0.3, (400, 1)).astype(np.float32)
    kw["max_steps"] = 350
    reused = VirtualObstacleEnv(**kw)
    worlds, collided = set(), 0
    for seed in range(6):
        _, _, infos, *_ = run_episode(reused, actions=lambda k: acts[k], seed=seed)
        worlds.add(id(reused.world))
        fresh = VirtualObstacleEnv(**kw)
        _, _, ref, *_ = run_episode(fresh, actions=lambda k: acts[k], seed=seed)
        assert infos[-1]["path"] == ref[-1]["path"] and infos[-1]["contacts"] == ref[-1]["contacts"]
        collided += infos[-1]["collided"]
    assert len(worlds) == 1 and collided > 0  # one pymunk world for every episode, contacts included


@pytest.mark.parametrize(
    "name, guide, lam",
    [
        *GROUPED_WORLDS,
        ("barn:17", "direct", 0.5),
        ("barn:121", "global-path", 0.8),
        ("map:turtlebot3_world", "global-path", 0.4),
    ],
)
def test_exact_sensing_traces_the_planner_with_groups_and_along_the_global_path(name, guide, lam):
    """BARN's worlds (touching cylinders grouped) and maps (regions of cells), straight to the goal and along
    the global path: the env's path is the core planner's (rollout with the same global path, lookahead and
    search), point for point, until a contact."""
    opts = None
    if name == "map:tb3_sandbox":
        opts = {"start": [-1.125, 1.625], "goal": [1.975, -0.475]}
    elif name == "map:turtlebot3_world":
        opts = {"start": [1.225, 1.575], "goal": [0.675, -0.425]}
    env = VirtualObstacleEnv(
        name,
        sensing="exact",
        lam=lam,
        guide=guide,
        lookahead=0.6,
        lookahead_search=1.5,
        scenario_options=opts,
    )
    _, _, infos, _, _ = run_episode(env)
    sc = env.scenario
    assert sc.groups is not None and len(np.unique(sc.groups)) < sc.n_obstacles
    res = rollout(sc, env.robot, lam, guide=env.global_path, lookahead=0.6, search=1.5)
    path, ref = np.asarray(infos[-1]["path"]), res.path(0)
    assert len(path) > 20
    if any(i["collided"] for i in infos):
        ref = ref[: len(path)]
    else:
        assert infos[-1]["reached"] == bool(res.reached[0]) and infos[-1]["steps"] == int(res.steps[0])
        assert infos[-1]["min_safe"] == pytest.approx(float(res.min_safe[0]), abs=1e-9)
    assert len(path) == len(ref)
    np.testing.assert_allclose(path, ref, rtol=0, atol=1e-9)
