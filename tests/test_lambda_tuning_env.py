"""``vo_gym/LambdaTuning-v0``: checkers, seeding, reward == -F (collisions fail), options, robustness."""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import RescaleAction

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.algorithm2 import DEFAULT_FAILURE_PENALTY
from vo_gym.core.config import RobotConfig
from vo_gym.core.generators import random_scenario, random_scenarios
from vo_gym.core.paper import PAPER_ROBOTS as _PAPER
from vo_gym.core.planner import rollout
from vo_gym.sim.envs.lambda_tuning import (
    OBSERVATION_NAMES,
    LambdaTuningEnv,
    scenario_features,
)

ENV_ID = "vo_gym/LambdaTuning-v0"
PAPER_ROBOTS = [(p.diameter, p.step, p.margin) for p in _PAPER]


@pytest.mark.extra("plot")
@pytest.mark.parametrize(
    "kwargs", [{}, {"randomize": True, "scenario": "random"}, {"scenario": ["paper-a3", "paper-a2"]}]
)
def test_gymnasium_checker(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings count as failures
        check_env(env.unwrapped)


@pytest.mark.parametrize("kwargs", [{}, {"randomize": True, "scenario": "random"}])
def test_stable_baselines3_checker(kwargs):
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    env = RescaleAction(gym.make(ENV_ID, **kwargs), np.float32(-1.0), np.float32(1.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(env, warn=True)


@pytest.mark.parametrize("diameter, step, margin", PAPER_ROBOTS)
def test_reward_is_minus_f_of_the_core_rollout(diameter, step, margin):
    env = gym.make(ENV_ID, diameter=diameter, step=step, margin=margin)
    blind = gym.make(ENV_ID, diameter=diameter, step=step, margin=margin, collision_blind=True)
    robot = RobotConfig(diameter=diameter, step=step, margin=margin)
    for lam in (0.0, 0.25, 0.46, 0.78, 1.0):
        env.reset(seed=0)
        blind.reset(seed=0)
        action = np.array([lam], dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        f = rollout("paper-a3", robot, [float(action[0])])
        assert f.reached[0] and info["reached"] and info["collided"] == f.collided[0]
        assert info["fitness"] == f.fitness[0] and info["lam"] == float(action[0])
        assert terminated is True and truncated is False and isinstance(reward, float)
        assert blind.step(action)[1] == -f.fitness[0]  # the paper's collision-blind reward
        if f.collided[0]:  # a path through the obstacle is a failure
            depth = -f.min_clearance[0] / robot.radius
            assert reward == pytest.approx(-DEFAULT_FAILURE_PENALTY * (1 + min(depth, 1.0)))
            assert info["penalised"]
        else:
            assert reward == -f.fitness[0] and not info["penalised"]


def test_failure_reward_is_finite_and_announced():
    sc = random_scenarios(0, 2, 10)[1]  # lam = 1 never reaches this goal with the large robot
    env = LambdaTuningEnv(scenario=sc, diameter=0.7, step=0.35, margin=0.245)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([1.0], dtype=np.float32))
    assert not info["reached"] and info["fitness"] == math.inf and info["penalised"]
    assert -2 * DEFAULT_FAILURE_PENALTY <= reward <= -DEFAULT_FAILURE_PENALTY
    expected = -DEFAULT_FAILURE_PENALTY * (1 + min(info["remaining"] / sc.distance, 1))
    assert reward == pytest.approx(expected)
    grid = np.round(np.arange(0.0, 1.0, 0.01), 2)
    rewards, res = env.evaluate(grid)
    ok = res.reached & ~res.collided
    assert ok.any() and (~ok).any()
    assert np.array_equal(rewards[ok], -res.fitness[ok]) and np.all(rewards[~ok] <= -DEFAULT_FAILURE_PENALTY)
    assert env.evaluate([1.0])[0][0] == reward


def test_a_step_after_the_episode_or_a_failed_reset_is_refused():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.step(np.array([0.5], dtype=np.float32))
    with pytest.raises(ResetNeeded, match="episode has ended"):
        env.step(np.array([0.5], dtype=np.float32))
    env.reset()
    assert env.step(np.array([0.5], dtype=np.float32))[2] is True
    with pytest.raises(ValueError, match="diameter must be > 0"):
        env.reset(options={"diameter": -1.0})
    with pytest.raises(ResetNeeded, match="call reset"):
        env.step(np.array([0.5], dtype=np.float32))
    with pytest.raises(ValueError, match="collision_blind must be True or False"):
        LambdaTuningEnv(collision_blind="yes")


def test_reset_is_deterministic_under_seed():
    env = gym.make(ENV_ID, randomize=True, scenario="random")
    a = [env.reset(seed=11) for _ in range(2)]
    assert np.array_equal(a[0][0], a[1][0]) and a[0][1] == a[1][1]
    r1 = env.step(np.array([0.3], dtype=np.float32))[1]
    env.reset(seed=11)
    assert env.step(np.array([0.3], dtype=np.float32))[1] == r1
    b = env.reset(seed=12)[0]
    assert not np.array_equal(a[0][0], b)
    # a sequence of unseeded resets after a seeded one repeats too
    env.reset(seed=5)
    seq1 = [env.reset()[1]["diameter"] for _ in range(3)]
    env.reset(seed=5)
    assert [env.reset()[1]["diameter"] for _ in range(3)] == seq1


def test_random_configurations_respect_ranges_and_step_le_radius():
    env = LambdaTuningEnv(diameter=(0.2, 0.8), step=(0.05, 0.4), margin=(0.0, 0.3))
    env.reset(seed=0)
    for _ in range(50):
        _, info = env.reset()
        assert 0.2 <= info["diameter"] <= 0.8 and 0.0 <= info["margin"] <= 0.3
        assert 0.05 <= info["step"] <= 0.5 * info["diameter"] + 1e-12


def test_observation_is_the_documented_features(paper_a3, paper_robot):
    env = LambdaTuningEnv()
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (len(OBSERVATION_NAMES),)
    f = scenario_features(paper_a3, paper_robot)
    assert obs[0] == np.float32(0.3) and obs[1] == np.float32(0.1 / 0.5) and obs[2] == np.float32(0.113 / 0.5)
    assert f["line_safe"] == pytest.approx(0.1 - 0.15 - 0.113)
    assert f["line_position"] == pytest.approx(0.8) and f["n_obstacles"] == 1
    assert f["goal_safe"] == pytest.approx(np.hypot(0.5, 0.1) - 0.15 - 0.113)


def test_reset_options_set_one_episode():
    env = gym.make(ENV_ID)
    obs, info = env.reset(
        seed=0, options={"diameter": 0.4, "step": 0.2, "margin": 0.4, "scenario": "paper-a2"}
    )
    assert (info["diameter"], info["step"], info["margin"], info["scenario"]) == (0.4, 0.2, 0.4, "paper-a2")
    assert obs[0] == np.float32(0.4)
    _, info = env.reset()
    assert (info["diameter"], info["scenario"]) == (0.3, "paper-a3")
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"lam": 0.5})
    with pytest.raises(ValueError, match="diameter must be > 0"):
        env.reset(options={"diameter": -1.0})


def test_actions_are_clipped_and_nan_refused():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    assert env.step(np.array([1.7], dtype=np.float32))[4]["lam"] == 1.0
    env.reset()
    assert env.step(np.array([-0.2], dtype=np.float32))[4]["lam"] == 0.0
    env.reset()
    with pytest.raises(ValueError, match="finite lam"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([0.1, 0.2], dtype=np.float32))


def test_bad_configuration_raises_naming_it():
    with pytest.raises(ValueError, match="diameter"):
        LambdaTuningEnv(diameter=-0.3)
    with pytest.raises(ValueError, match="step range"):
        LambdaTuningEnv(step=(0.0, 0.1))
    with pytest.raises(ValueError, match="low <= high"):
        LambdaTuningEnv(margin=(0.3, 0.1))
    with pytest.raises(ValueError, match="failure_penalty"):
        LambdaTuningEnv(failure_penalty=math.inf)
    with pytest.raises(ValueError, match="scenario must be one of"):
        LambdaTuningEnv(scenario="paper-z9")
    with pytest.raises(ValueError, match="render_mode"):
        LambdaTuningEnv(render_mode="human")
    with pytest.raises(ResetNeeded):
        LambdaTuningEnv().step(np.array([0.5], dtype=np.float32))


def fails(call) -> str:
    """The message of the ValueError that ``call()`` raises."""
    with pytest.raises(ValueError) as exc:
        call()
    return str(exc.value)


def test_a_step_whose_rollout_budget_is_too_large_is_refused_when_the_env_is_made():
    """The rollouts' cap (WorkLimits.max_budget, 10,000,000 steps at the budget factor 10) refused a tiny step
    only at the first env.step; now the worst episode is checked when the env is made, and an episode given
    to reset when it is reset. paper-a3 is 2.5 m from start to goal: the step must be >= 2.5e-6 m."""
    expected = (
        "step 2.23e-313 m with planner.max_steps=None on scenario 'paper-a3' (2.5 m from start to goal) "
        "exceeds the rollouts' step budget of 10,000,000 (vo_gym.core.planner.WorkLimits.max_budget): the "
        "step must be >= 2.5e-06 m"
    )
    assert fails(lambda: gym.make(ENV_ID, step=2.2250738585e-313)) == expected
    # a range: its smallest step (and with step_le_radius, a radius below it) is what a draw can give
    assert "step 1e-09 m" in fails(lambda: LambdaTuningEnv(step=(1e-9, 0.1)))
    assert "step 1e-07 m" in fails(lambda: LambdaTuningEnv(step=(0.05, 0.1), diameter=(2e-7, 0.5)))
    random = fails(lambda: LambdaTuningEnv(scenario="random", step=1e-6))
    assert "random scenarios (at most) (7.778 m" in random
    assert "planner.max_steps must be <= 10,000,000" in fails(
        lambda: LambdaTuningEnv(planner={"max_steps": 10**8})
    )
    LambdaTuningEnv(step=2.5e-6)  # the smallest step accepted (its budget is the cap)
    env = LambdaTuningEnv()
    assert "step 1e-09 m" in fails(lambda: env.reset(seed=0, options={"step": 1e-9}))
    env.reset(seed=0, options={"step": 0.05})


def test_observations_stay_in_the_space_over_random_episodes():
    env = gym.make(ENV_ID, randomize=True, scenario="random", n_obstacles=12)
    env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(120):
        obs, _ = env.reset()
        assert env.observation_space.contains(obs) and np.all(np.isfinite(obs))
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert math.isfinite(reward) and -2 * DEFAULT_FAILURE_PENALTY <= reward <= 0
        assert term and not trunc


@pytest.mark.extra("plot")
def test_pickle_deepcopy_and_render():
    env = LambdaTuningEnv(randomize=True, render_mode="rgb_array")
    env.reset(seed=4)
    clone = pickle.loads(pickle.dumps(env))
    twin = copy.deepcopy(env)
    a = np.array([0.5], dtype=np.float32)
    r = env.step(a)[1]
    assert clone.step(a)[1] == r and twin.step(a)[1] == r
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.reset()
    assert "path" in env.step(a)[4]


@pytest.mark.integration
def test_make_in_a_fresh_subprocess(hang_timeout):
    code = (
        "import gymnasium as gym, numpy as np\n"
        "env = gym.make('vo_gym:vo_gym/LambdaTuning-v0')\n"
        "env.reset(seed=0)\n"
        "print(env.step(np.array([0.46], dtype=np.float32))[1])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=hang_timeout
    )
    assert float(out.stdout.strip()) < 0


def test_vector_env_batches_episodes():
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", randomize=True)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, len(OBSERVATION_NAMES))
    _, rewards, term, _, _ = envs.step(np.full((3, 1), 0.5, dtype=np.float32))
    assert rewards.shape == (3,) and term.all()
    envs.close()


@pytest.mark.filterwarnings("ignore::vo_gym.core.config.StepSizeWarning")
def test_random_scenarios_keep_start_and_goal_a_robot_radius_off_the_walls():
    env = LambdaTuningEnv(diameter=(0.2, 0.8), scenario="random")
    radii = []
    for seed in range(300):
        _, info = env.reset(seed=seed)
        sc, R = env.scenario, env.robot.radius
        radii.append(R)
        lo, hi = sc.bounds[0] + R, sc.bounds[2] - R
        assert np.all((lo <= sc.start) & (sc.start <= hi) & (lo <= sc.goal) & (sc.goal <= hi)), seed
    assert max(radii) > 0.39  # diameters near 0.8 m were drawn
    # a small robot's scenarios are those of random_scenario's default wall clearance (0.25 m)

    small = LambdaTuningEnv(diameter=0.3, scenario="random")
    small.reset(seed=4)
    want = random_scenario(np.random.Generator(np.random.PCG64(4)), 10)
    np.testing.assert_array_equal(small.scenario.start, want.start)
    np.testing.assert_array_equal(small.scenario.centers, want.centers)


@pytest.mark.filterwarnings("ignore::vo_gym.core.config.StepSizeWarning")
def test_recorded_paths_survive_the_sync_vector_envs_info_stacking():
    envs = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="sync", randomize=True, scenario="random",
                        record_path=True)  # fmt: skip
    envs.reset(seed=3)
    lengths = set()
    for t in range(40):  # 20 episodes per env (every other step starts new ones)
        lam = np.full((4, 1), (t % 7) / 6, dtype=np.float32)
        _, _, term, _, info = envs.step(lam)
        if not term.any():
            assert "path" not in info
            continue
        assert info["path"].dtype == object and info["_path"].all()
        for i in range(4):
            path = info["path"][i]
            assert isinstance(path, tuple) and all(len(p) == 2 for p in path)
            assert len(path) >= info["steps"][i] + 1
            lengths.add(len(path))
    assert len(lengths) > 5  # paths of many lengths were stacked
    envs.close()


def test_the_recorded_path_is_the_rollouts_path_as_points(paper_robot):
    env = LambdaTuningEnv(record_path=True)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.46], dtype=np.float32))
    res = rollout("paper-a3", paper_robot, [np.float32(0.46)])
    assert info["path"] == tuple(map(tuple, res.path(0).tolist()))
    assert info["path"][0] == tuple(res.scenario.start.tolist()) and info["path"][-1] == tuple(
        res.scenario.goal.tolist()
    )
