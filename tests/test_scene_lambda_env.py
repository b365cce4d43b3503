"""``vo_gym/SceneLambda-v0``: spaces, checkers, seeding, vector = single, the reward, the first scan."""

from __future__ import annotations

import dataclasses
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.algorithm2 import failure_score, penalised_fitness
from vo_gym.core.config import FitnessConfig, PlannerConfig
from vo_gym.core.planner import rollout
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.envs.scene_lambda import (
    SCENE_SEEDS,
    SceneBatch,
    SceneLambdaConfig,
    SceneLambdaEnv,
    SceneLambdaVectorEnv,
    goal_frame,
)
from vo_gym.sim.sensing import Lidar, exact_geometry
from vo_gym.sim.wrappers import RescaleLambda

ENV_ID = "vo_gym/SceneLambda-v0"
BARN = {"scenario": "barn-train", "diameter": 0.43, "step": 0.1, "margin": 0.05, "guide": "global-path"}
KINDS = [{}, {"scenario": "moving"}, BARN]


def _far_scene(moving: bool = False) -> Scenario:
    """Start (0, 0), goal (2, 0) and one obstacle of radius 0.2 m at (-3, 0), behind the start (moving away
    from it): out of the field's reach, nearest to the path at its start."""
    return Scenario(
        name="far",
        start=np.array([0.0, 0.0]),
        goal=np.array([2.0, 0.0]),
        centers=np.array([[-3.0, 0.0]]),
        radii=np.array([0.2]),
        velocities=np.array([[-0.05, 0.0]]) if moving else None,
        bounds=(-5.0, -5.0, 5.0, 5.0),
    )


def test_spaces():
    env = SceneLambdaEnv()
    assert env.action_space == gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    obs = env.observation_space
    assert obs.shape == (95,) and obs.dtype == np.float32
    assert np.all(obs.low[:-1] == 0) and obs.low[-1] == -1 and np.all(obs.high == 1)
    assert SceneLambdaEnv(lidar_beams=36).observation_space.shape == (41,)
    v = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(v.unwrapped, SceneLambdaVectorEnv)
    assert v.single_observation_space == obs and v.observation_space.shape == (3, 95)


@pytest.mark.parametrize("kwargs", KINDS)
def test_gymnasium_checker(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_stable_baselines3_checker():
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(RescaleLambda(gym.make(ENV_ID)), warn=True)


@pytest.mark.parametrize("kwargs", KINDS)
def test_reset_seed_s_plays_virtual_obstacles_scene_s_and_later_seeds_are_drawn(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    world = gym.make("vo_gym/VirtualObstacle-v0", **{"scenario": "random", **kwargs})
    obs, info = env.reset(seed=21)
    world.reset(seed=21)
    assert info["scene_seed"] == 21 and env.unwrapped.scenario == world.unwrapped.scenario
    seeds = [env.reset()[1]["scene_seed"] for _ in range(3)]
    assert all(SCENE_SEEDS[0] <= k < SCENE_SEEDS[1] for k in seeds) and len(set(seeds)) == 3
    # the same seed again: the same observation and the same drawn scene seeds after it
    again, _ = env.reset(seed=21)
    np.testing.assert_array_equal(again, obs)
    assert [env.reset()[1]["scene_seed"] for _ in range(3)] == seeds
    world.reset(seed=seeds[0])  # a drawn scene is VirtualObstacle-v0's scene of that seed too
    env.reset(seed=21)
    env.reset()
    assert env.unwrapped.scenario == world.unwrapped.scenario
    assert env.reset(seed=22)[1]["scene_seed"] == 22


def _native(n, **kwargs):
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _sync(n, mode, **kwargs):
    return gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kwargs
    )


def _same(a, b, where=""):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{where}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            _same(a[k], b[k], f"{where}/{k}")
        return
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), f"{where}: {a!r} != {b!r}"
        for j, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{j}]")
        return
    a, b = np.asarray(a), np.asarray(b)
    assert (a.dtype, a.shape) == (b.dtype, b.shape), f"{where}: {a.dtype}{a.shape} != {b.dtype}{b.shape}"
    if a.dtype == object:
        for x, y in zip(a.tolist(), b.tolist()):
            if isinstance(x, (np.ndarray, tuple)) or isinstance(y, (np.ndarray, tuple)):
                _same(x, y, where)
            else:
                assert x == y, f"{where}: {x!r} != {y!r}"
    else:
        np.testing.assert_array_equal(a, b, err_msg=where)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"record_path": True},
        {"scenario": "moving", "record_path": True},
        {**BARN, "record_path": True},
        {"scenario": ["barn:3", "paper-a3", "barn:17"], "moving_sensing": "exact", "n_obstacles": 4},
    ],
)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_native_vector_env_equals_the_sync_env_of_single_envs(kwargs, mode):
    N = 5
    v, s = _native(N, autoreset_mode=mode, **kwargs), _sync(N, mode, **kwargs)
    assert v.metadata["autoreset_mode"] == mode
    assert v.observation_space == s.observation_space and v.action_space == s.action_space
    _same(v.reset(seed=40), s.reset(seed=40), "reset")
    rng = np.random.default_rng(3)
    for t in range(4):
        actions = rng.uniform(-0.2, 1.2, (N, 1)).astype(np.float32)  # clipped to [0, 1] by both
        got, want = v.step(actions), s.step(actions)
        for name, a, b in zip(("obs", "reward", "terminated", "truncated", "info"), got, want):
            _same(a, b, f"step {t} {name}")
    # a reset mask with a scenario option, then a step, as the sync env does them
    mask = np.array([True, False, True, False, False])
    opts = {"reset_mask": mask, "scenario": "barn:17" if "guide" in kwargs else "paper-a3"}
    _same(
        v.reset(seed=[7, None, 8, None, None], options=dict(opts)),
        s.reset(seed=[7, None, 8, None, None], options=dict(opts)),
    )
    actions = np.full((N, 1), 0.35, dtype=np.float32)
    for name, a, b in zip(
        ("obs", "reward", "terminated", "truncated", "info"), v.step(actions), s.step(actions)
    ):
        _same(a, b, f"masked {name}")


def test_rows_of_a_step_are_the_single_envs_seeded_seed_plus_i():
    N = 6
    v = SceneLambdaVectorEnv(N, scenario="moving", autoreset_mode="SameStep")
    singles = [SceneLambdaEnv(scenario="moving") for _ in range(N)]
    obs, info = v.reset(seed=100)
    lam = np.linspace(0.05, 0.9, N)[:, None]
    for t in range(2):
        want = [e.reset(seed=100 + i) if t == 0 else e.reset() for i, e in enumerate(singles)]
        np.testing.assert_array_equal(obs, np.stack([w[0] for w in want]))
        assert info["scene_seed"].tolist() == [w[1]["scene_seed"] for w in want]
        obs, reward, term, trunc, info = v.step(lam)
        assert term.all() and not trunc.any()
        for i, e in enumerate(singles):
            _, r, _, _, one = e.step(lam[i])
            assert reward[i] == r
            for key, value in one.items():
                assert info["final_info"][key][i] == value, key


def test_reward_is_minus_the_failure_score_on_hand_checked_scenes():
    # straight to the goal: no turn, and d is the closest approach's share alone, at the start:
    # ((3 - 0.2 - R_r - margin) / S)^2 for the paper's robot (R_r 0.15 m, margin 0.113 m)
    f = ((3.0 - 0.2 - 0.15 - 0.113) / FitnessConfig().S) ** 2
    for moving in (False, True):
        env = SceneLambdaEnv(scenario=_far_scene(moving), moving_sensing="exact")
        env.reset(seed=0)
        _, reward, term, trunc, info = env.step(np.array([0.4], np.float32))
        assert (
            info["moving"] is moving and info["reached"] and info["success"] and info["steps"] == 19
        )  # the move onto the goal is not counted
        assert math.isclose(reward, -f, rel_tol=1e-12) and info["fitness"] == -reward and term and not trunc
        # a budget of 5 steps: the robot stops 1.5 m short of the 2 m, a failure scored 1000 (1 + 1.5 / 2)
        short = SceneLambdaEnv(
            scenario=_far_scene(moving), moving_sensing="exact", planner=PlannerConfig(max_steps=5)
        )
        short.reset(seed=0)
        _, reward, *_, info = short.step(np.array([0.4], np.float32))
        assert not info["reached"] and info["steps"] == 5 and info["penalised"]
        assert math.isclose(info["remaining"], 1.5, abs_tol=1e-12)
        assert math.isclose(reward, -1750.0, abs_tol=1e-9)


@pytest.mark.parametrize("lam", [0.0, 0.2, 0.5, 1.0])
def test_reward_on_static_scenes_is_minus_the_penalised_fitness_of_the_core_rollout(lam):
    env = SceneLambdaEnv()
    for seed in range(4):
        env.reset(seed=seed)
        res = rollout(env.unwrapped.scenario, env.unwrapped.robot, np.array([np.float32(lam)], np.float64))
        _, reward, *_, info = env.step(np.array([lam], np.float32))
        assert reward == -penalised_fitness(res)[0]
        assert info["reached"] == bool(res.reached[0]) and info["collided"] == bool(res.collided[0])


def test_moving_reward_is_the_failure_score_of_the_pymunk_episode():
    env = SceneLambdaEnv(scenario="moving")
    world = gym.make("vo_gym/VirtualObstacle-v0", scenario="moving")
    for seed, lam in ((0, 0.1), (1, 0.3), (2, 0.0)):
        env.reset(seed=seed)
        _, reward, *_, info = env.step(np.array([lam], np.float32))
        world.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, last = world.step(np.array([lam], np.float32))
            done = term or trunc
        robot = env.unwrapped.robot
        want = failure_score(
            np.array([last["fitness"]]), np.array([last["reached"]]), np.array([last["collided"]]),
            np.array([last["distance_to_goal"]]), world.unwrapped.scenario.distance,
            np.array([last["min_safe"] + robot.margin]), robot.radius,
        )  # fmt: skip
        assert info["reached"] == last["reached"] and info["collided"] == last["collided"]
        assert math.isclose(reward, -want[0], rel_tol=1e-9, abs_tol=1e-9)


@pytest.mark.parametrize("kwargs", KINDS)
def test_the_first_scan_is_the_lidar_at_the_start_in_the_goals_frame(kwargs):
    env = SceneLambdaEnv(**kwargs)
    cfg = env.config
    lidar = Lidar(cfg.lidar_beams, cfg.world.lidar_max_range)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        sc = env.scenario
        lidar.set_walls(sc.bounds)
        px, py = sc.start.tolist()
        ex, ey, dist, rho = exact_geometry(px, py, sc.centers[:, 0], sc.centers[:, 1], sc.radii)
        ranges = lidar.scan(ex, ey, dist, rho, sc.radii.tolist(), lidar.wall_ranges(px, py)).ranges
        scan = np.asarray(ranges) / lidar.max_range
        _, shift, rest, d = goal_frame(scan[None, :], [sc])
        n = cfg.lidar_beams
        np.testing.assert_allclose(obs[3 : 3 + n], np.roll(scan, -int(shift[0])), rtol=0, atol=1e-6)
        theta = math.atan2(*(sc.goal - sc.start)[::-1])
        axis = 2 * math.pi * int(shift[0]) / n
        assert abs(math.remainder(theta - axis, 2 * math.pi)) <= math.pi / n + 1e-12
        assert obs[4 + n] == pytest.approx(
            math.remainder(theta - axis, 2 * math.pi) / (math.pi / n), abs=1e-6
        )
        assert obs[3 + n] == pytest.approx(min(sc.distance, 10.0) / 10.0, abs=1e-7)
        np.testing.assert_allclose(obs[:3], [cfg.diameter, cfg.step / 0.5, cfg.margin / 0.5], atol=1e-7)


def test_a_scene_turned_by_whole_beams_observes_the_same():
    base = Scenario(
        "b",
        start=np.array([0.0, 0.0]),
        goal=np.array([3.0, 1.0]),
        centers=np.array([[1.0, 0.5], [2.0, -0.6]]),
        radii=np.array([0.2, 0.3]),
    )
    k = 7  # beams of 4 degrees
    a = 2 * math.pi * k / 90
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    turned = Scenario(
        "t", start=base.start, goal=rot @ base.goal, centers=base.centers @ rot.T, radii=base.radii
    )
    b = SceneBatch.from_scenarios(SceneLambdaConfig(), [base, turned])
    np.testing.assert_allclose(b.obs[0], b.obs[1], atol=1e-6)


def test_evaluate_scores_many_lam_as_steps_would():
    v = SceneLambdaVectorEnv(3, scenario="moving")
    v.reset(seed=5)
    grid = np.array([[0.0, 0.3, 0.6]] * 3)
    rewards, res = v.evaluate(grid)
    assert rewards.shape == (3, 3) and res.score.shape == (3, 3)
    for k in range(3):
        v.reset(seed=5)
        _, r, *_ = v.step(grid[:, k : k + 1])
        np.testing.assert_array_equal(r, rewards[:, k])
    single = SceneLambdaEnv(scenario="moving")
    single.reset(seed=6)
    r1, _ = single.evaluate([0.0, 0.3, 0.6])
    np.testing.assert_array_equal(r1, rewards[1])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lidar_beams": 0}, "lidar_beams"),
        ({"moving_sensing": "sonar"}, "moving_sensing"),
        ({"failure_penalty": -1}, "failure_penalty"),
        ({"scenario": "nowhere"}, "scenario"),
        ({"scenario": "moving", "guide": "global-path"}, "global-path"),
        ({"lam": 0.3}, "unknown argument"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_arguments_are_one_line_errors(kwargs, match):
    with pytest.raises(ValueError, match=match) as err:
        SceneLambdaEnv(**kwargs)
    assert "\n" not in str(err.value)


def test_bad_actions_and_calls():
    env = SceneLambdaEnv()
    with pytest.raises(ResetNeeded):
        env.step(np.array([0.2], np.float32))
    env.reset(seed=0)
    for bad in (np.array([np.nan]), np.array([0.1, 0.2]), "x"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    # the single env refuses what its vector env refuses (one check, vo_gym.sim.envs.native.lam_action)
    for bad, match in (
        (True, "a boolean is not a number"), (np.array([True]), "a boolean is not a number"),
        ("0.5", "got '0.5'"), ([[0.5]], r"shape \(1, 1\)"),
    ):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            env.step(bad)
    env.step(np.array([0.2], np.float32))
    with pytest.raises(ResetNeeded, match="one step"):
        env.step(np.array([0.2], np.float32))
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"lam": 1})
    v = SceneLambdaVectorEnv(2)
    v.reset(seed=0)
    with pytest.raises(ValueError, match=r"finite lam in \[0, 1\], got inf \(env 1\)"):
        v.step(np.array([[0.1], [np.inf]]))
    for bad, match in (([[True], [False]], "a boolean is not a number"), (np.zeros(3), r"shape \(2, 1\)")):
        with pytest.raises(ValueError, match=match):  # as LambdaTuning-v0's vector env (one check)
            v.step(bad)
    with pytest.raises(ValueError, match="shape"):
        v.evaluate(np.zeros((3, 2)))
    big = SceneBatch.from_seeds(SceneLambdaConfig(), [0])
    with pytest.raises(ValueError, match="MAX_ROWS"):
        big.evaluate(np.zeros((1, SceneLambdaConfig.MAX_ROWS + 1)))
    with pytest.raises(ValueError, match="scene seed"):
        SceneBatch.from_seeds(SceneLambdaConfig(), [-1])


def test_the_three_native_vector_envs_take_gym_make_vecs_arguments_alike():
    """One constructor (vo_gym.sim.envs.native.NativeVectorEnv): the same arguments and checks."""
    from vo_gym.sim.envs.lambda_tuning import LambdaTuningVectorEnv
    from vo_gym.sim.envs.vector import VirtualObstacleVectorEnv

    for cls in (VirtualObstacleVectorEnv, LambdaTuningVectorEnv, SceneLambdaVectorEnv):
        env = cls(3, autoreset_mode="SameStep", max_episode_steps=1, config={"n_obstacles": 4})
        assert (env.num_envs, env.autoreset_mode, env.max_episode_steps) == (3, AutoresetMode.SAME_STEP, 1)
        assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP and env.render_mode is None
        assert env.config == dataclasses.replace(cls.default_config(), n_obstacles=4)
        assert env.observation_space.shape == (3,) + env.single_observation_space.shape
        for kwargs, match in (
            ({"num_envs": 0}, "num_envs must be > 0"),
            ({"autoreset_mode": "Disabled"}, "autoreset_mode must be 'NextStep' or 'SameStep'"),
            ({"render_mode": "human"}, "render_mode='human' is not supported"),
            ({"max_episode_steps": 0}, "max_episode_steps must be > 0"),
            ({"nonsense": 1}, f"{cls.__name__}: unknown argument"),
        ):
            with pytest.raises(ValueError, match=match):
                cls(**kwargs)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("which", ["LambdaTuning", "SceneLambda"])
def test_a_failed_autoreset_leaves_either_one_step_vector_env_needing_a_reset(which, mode, monkeypatch):
    from vo_gym.sim.envs.lambda_tuning import LambdaTuningVectorEnv

    v = (LambdaTuningVectorEnv if which == "LambdaTuning" else SceneLambdaVectorEnv)(2, autoreset_mode=mode)
    v.reset(seed=0)

    def fail(*args, **kwargs):
        raise RuntimeError("no episode")

    monkeypatch.setattr(v, "_reset_rows", fail)
    lam = np.full((2, 1), 0.5)
    with pytest.raises(RuntimeError, match="no episode"):  # the autoreset: this step (same) or the next
        for _ in range(2):
            v.step(lam)
    with pytest.raises(ResetNeeded, match="reset"):
        v.step(lam)
    monkeypatch.undo()
    v.reset(seed=0)
    assert v.step(lam)[2].all()
