"""The envs' configurations (vo_gym/sim/envs/config.py): one frozen, validated dataclass per env, shared by
the single env and its native vector env, made HighwayEnv's way (``default_config()``, ``config=...``)."""

import copy
import dataclasses
import pickle

import gymnasium as gym
import numpy as np
import pytest

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.config import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig
from vo_gym.sim.envs.config import (
    FrozenMapping,
    LambdaTuningConfig,
    VirtualObstacleConfig,
    check_reset_options,
)
from vo_gym.sim.envs.lambda_tuning import LambdaTuningEnv, LambdaTuningVectorEnv
from vo_gym.sim.envs.native import lam_grid
from vo_gym.sim.envs.scene_lambda import SceneLambdaConfig
from vo_gym.sim.envs.vector import VirtualObstacleVectorEnv
from vo_gym.sim.envs.virtual_obstacle import VirtualObstacleEnv

VO = "vo_gym/VirtualObstacle-v0"
LT = "vo_gym/LambdaTuning-v0"
KW = {"scenario": "random", "n_obstacles": 6, "field": {"eta": 2.0}, "scenario_options": {"arena": 2.5}}


def _episodes(env, seeds=(3, 4), steps=40):
    """Observations and rewards of a few episodes under fixed actions (for comparing two envs)."""
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        out.append(obs)
        for k in range(steps):
            obs, r, te, tr, _ = env.step(np.array([0.1 + 0.02 * k], np.float32))
            out += [obs, np.array([r])]
            if te or tr:
                break
    return out


def _same_episodes(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


# -- one configuration, three ways to give it ---------------------------------------------------------


def test_keywords_a_config_dict_and_a_config_object_make_the_same_env():
    a = gym.make(VO, **KW)
    b = gym.make(VO, config=KW)
    c = VirtualObstacleEnv(config=VirtualObstacleConfig(**KW))
    assert a.unwrapped.config == b.unwrapped.config == c.config == VirtualObstacleConfig(**KW)
    assert c.config.field == FieldConfig(eta=2.0) and c.config.scenario_options == {"arena": 2.5}
    ref = _episodes(a)
    _same_episodes(_episodes(b), ref)
    _same_episodes(_episodes(c), ref)


def test_keyword_arguments_update_the_config_they_are_given_with():
    env = VirtualObstacleEnv(config={"lam": 0.3, "sensing": "exact"}, lam=0.6)
    assert env.config.lam == 0.6 and env.config.sensing == "exact"
    base = VirtualObstacleConfig(scenario="paper-a1", lam=0.4)
    env = VirtualObstacleEnv("paper-a2", config=base)
    assert env.config == dataclasses.replace(base, scenario="paper-a2")
    assert VirtualObstacleEnv(config=base).config is base  # nothing to change: the very object


def test_a_subclass_changes_the_defaults_through_default_config():
    class RandomExact(VirtualObstacleEnv):
        @classmethod
        def default_config(cls):
            return dataclasses.replace(super().default_config(), scenario="random", sensing="exact")

    env = RandomExact(lam=0.5)
    assert (env.config.scenario, env.config.sensing, env.config.lam) == ("random", "exact", 0.5)
    assert env.observation_space.shape == (94,)


def test_the_config_is_frozen_and_a_replaced_copy_is_checked_and_derived_again():
    cfg = VirtualObstacleConfig(scenario="random", scenario_options={"arena": 2.5}, loops={0: [[0.0, 0.0]]})
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.lam = 0.5
    assert isinstance(cfg.scenario_options, FrozenMapping) and isinstance(cfg.loops, FrozenMapping)
    with pytest.raises(TypeError):
        cfg.scenario_options["arena"] = 3.0
    with pytest.raises(AttributeError):
        cfg.scenario_options._data = {}
    with pytest.raises(ValueError, match="lam must be >= 0"):
        dataclasses.replace(cfg, lam=-1.0)
    big = dataclasses.replace(cfg, diameter=0.8)
    assert big.robot == RobotConfig(0.8, 0.1, 0.113) and cfg.robot == RobotConfig(0.3, 0.1, 0.113)
    # the generator's defaults follow the robot: start and goal a radius off the walls
    assert big.generator_options == {"arena": 2.5, "clearance": 0.5, "wall_clearance": 0.4}
    assert cfg.generator_options == {"arena": 2.5, "clearance": 0.5, "wall_clearance": 0.25}
    assert dataclasses.replace(cfg, max_steps=7).episode_planner == PlannerConfig(max_steps=7)
    assert cfg.episode_planner == cfg.planner == PlannerConfig()
    for clone in (pickle.loads(pickle.dumps(cfg)), copy.deepcopy(cfg)):
        assert clone == cfg and clone.generator_options == cfg.generator_options


def test_values_are_stored_checked():
    cfg = VirtualObstacleConfig(
        n_obstacles=4.0, lidar_beams=36.0, substeps=3.0, fitness={"w": 10.0}, planner={"budget_factor": 2.0}
    )
    assert (type(cfg.n_obstacles), type(cfg.lidar_beams), type(cfg.substeps)) == (int, int, int)
    assert cfg.fitness == FitnessConfig(w=10.0) and cfg.planner == PlannerConfig(budget_factor=2.0)
    assert cfg.lidar_max_range == 4.0 and VirtualObstacleConfig(field={"rho0": 1.5}).lidar_max_range == 3.0
    assert (
        VirtualObstacleConfig(virtual_obstacle=False).fixed_lam == 1.0
    )  # the classic APF ignores the action
    assert VirtualObstacleConfig(lam=0.4).fixed_lam == 0.4 and VirtualObstacleConfig().fixed_lam is None


def test_bad_configs_are_refused_in_one_line():
    cases = [
        (
            lambda: VirtualObstacleEnv(config={"bogus": 1}),
            r"VirtualObstacleEnv: unknown argument\(s\) \['bogus'\]",
        ),
        (
            lambda: VirtualObstacleEnv(config=3),
            "config must be a VirtualObstacleConfig, a dict of its fields or None",
        ),
        (lambda: LambdaTuningEnv(config=VirtualObstacleConfig()), "config must be a LambdaTuningConfig"),
        (lambda: VirtualObstacleVectorEnv(2, config={"lam": "x"}), "lam must be a real number"),
        (
            lambda: LambdaTuningVectorEnv(2, bogus=1),
            r"LambdaTuningVectorEnv: unknown argument\(s\) \['bogus'\]",
        ),
        (
            lambda: VirtualObstacleConfig(dt=1e-310),
            r"dt must be large enough for 1 / dt to be finite, got 1e-310",
        ),
        (
            lambda: LambdaTuningEnv(scenario="random", n_obstacles=10**9),
            r"vo_gym\.core\.generators\.MAX_OBSTACLES",
        ),
        (lambda: VirtualObstacleVectorEnv(2, max_episode_steps=0), "max_episode_steps must be > 0"),
        (lambda: LambdaTuningVectorEnv(2, max_episode_steps=1.5), "max_episode_steps must be a whole number"),
    ]
    for make, match in cases:
        with pytest.raises(ValueError, match=match) as exc:
            make()
        assert "\n" not in str(exc.value)


def test_a_tiny_dt_changes_only_the_time():
    """dt is the time of a control step: with exact sensing on a static scenario the path does not need it."""
    paths = {}
    for dt in (0.1, 1e-300):
        env = VirtualObstacleEnv("paper-a3", sensing="exact", lam=0.48, dt=dt)
        env.reset(seed=0)
        while True:
            _, _, te, tr, info = env.step(None)
            if te or tr:
                break
        paths[dt] = np.asarray(info["path"])
        assert info["reached"] and info["time"] == pytest.approx(dt * (len(paths[dt]) - 1), rel=1e-12)
    np.testing.assert_array_equal(paths[0.1], paths[1e-300])


# -- the native vector envs share the configuration and never make a single env -----------------------


def test_the_native_vector_envs_never_make_a_single_env(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a single env was made")

    monkeypatch.setattr(VirtualObstacleEnv, "__init__", refuse)
    monkeypatch.setattr(LambdaTuningEnv, "__init__", refuse)
    v = VirtualObstacleVectorEnv(3, scenario="random")
    v.reset(seed=0)
    v.step(np.full((3, 1), 0.5, np.float32))
    lt = LambdaTuningVectorEnv(3, randomize=True)
    lt.reset(seed=0)
    lt.step(np.full((3, 1), 0.5, np.float32))
    assert v.config == VirtualObstacleConfig(scenario="random") and lt.config == LambdaTuningConfig(
        randomize=True
    )


def test_the_native_vector_envs_take_the_config_as_the_single_envs_do():
    for env_id, kw in ((VO, KW), (LT, {"randomize": True, "scenario": "random", "n_obstacles": 3})):
        by_kwargs = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kw)
        by_config = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", config=kw)
        assert (
            by_kwargs.unwrapped.config
            == by_config.unwrapped.config
            == gym.make(env_id, **kw).unwrapped.config
        )
        np.testing.assert_array_equal(by_kwargs.reset(seed=5)[0], by_config.reset(seed=5)[0])
        a = np.full((3, 1), 0.4, np.float32)
        np.testing.assert_array_equal(by_kwargs.step(a)[1], by_config.step(a)[1])


@pytest.mark.parametrize(
    "env_id, kw", [(VO, {"scenario": "paper-a3", "sensing": "exact", "lam": 0.48}), (LT, {})]
)
def test_the_native_time_limit_is_gymnasiums_time_limit_also_on_a_step_that_terminates(env_id, kw):
    """``gym.make_vec(..., max_episode_steps=n)``: the native env's truncation is TimeLimit's in the sync env,
    including the step where the episode terminates at the limit (both flags true)."""
    single = gym.make(env_id, **kw)
    single.reset(seed=0)
    n = 1
    while not single.step(np.array([0.48], np.float32))[2]:
        n += 1
    for limit in (n - 1, n, n + 1) if n > 1 else (1, 2):
        native = gym.make_vec(
            env_id, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=limit, **kw
        )
        sync = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync", max_episode_steps=limit, **kw)
        native.reset(seed=0)
        sync.reset(seed=0)
        flags = []
        for _ in range(n + 2):
            a = np.full((2, 1), 0.48, np.float32)
            r1, r2 = native.step(a), sync.step(a)
            np.testing.assert_array_equal(r1[0], r2[0])
            for k in (1, 2, 3):
                np.testing.assert_array_equal(r1[k], r2[k])
            flags.append((bool(r1[2][0]), bool(r1[3][0])))
        if limit == n:
            assert (True, True) in flags  # terminated at the limit: truncated too, as TimeLimit says
        assert any(tr for _, tr in flags) == (limit <= n)


# -- LambdaTuning-v0 ------------------------------------------------------------------------------------


def test_lambda_tuning_keywords_config_and_positional_arguments_make_the_same_env():
    kw = {"randomize": True, "scenario": ["paper-a1", "random"], "n_obstacles": 4}
    envs = [gym.make(LT, **kw), gym.make(LT, config=kw), LambdaTuningEnv(config=LambdaTuningConfig(**kw))]
    assert envs[0].unwrapped.config == envs[1].unwrapped.config == envs[2].config
    for seed in range(5):
        ref_obs, ref_info = envs[0].reset(seed=seed)
        for env in envs[1:]:
            obs, info = env.reset(seed=seed)
            np.testing.assert_array_equal(obs, ref_obs)
            assert info == ref_info
    assert LambdaTuningEnv("paper-a2", 0.4, 0.2, 0.4).config == LambdaTuningConfig(
        scenario="paper-a2", diameter=0.4, step=0.2, margin=0.4
    )


def test_lambda_tuning_config_is_frozen_and_derives_its_ranges_again():
    cfg = LambdaTuningConfig(randomize=True, scenario=["paper-a1", "random"], step=[0.05, 0.1])
    assert cfg.scenario == ("paper-a1", "random") and cfg.step == (0.05, 0.1)
    assert (
        cfg.ranges == {"diameter": (0.2, 0.8), "step": (0.05, 0.1), "margin": (0.0, 0.4)}
        and cfg.fixed_robot is None
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.randomize = False
    fixed = dataclasses.replace(cfg, randomize=False, step=None)
    assert fixed.ranges == {"diameter": 0.3, "step": 0.1, "margin": 0.113}
    assert fixed.fixed_robot == RobotConfig(0.3, 0.1, 0.113)
    assert (
        LambdaTuningConfig(collision_blind=True).collisions == "allow"
        and LambdaTuningConfig().collisions == "fail"
    )
    assert pickle.loads(pickle.dumps(cfg)) == cfg


def test_lam_grid_gives_the_lams_and_each_ones_row():
    arr, rows = lam_grid([[0.1, 0.2], [0.3, 0.4]], 2)
    assert arr.tolist() == [[0.1, 0.2], [0.3, 0.4]] and rows.tolist() == [0, 0, 1, 1]
    arr, rows = lam_grid((0.5, 0.6, 0.7), 3)
    assert arr.dtype == np.float64 and arr.tolist() == [0.5, 0.6, 0.7] and rows.tolist() == [0, 1, 2]
    for bad, match in (
        ("ab", r"lams must be an array of shape \(2,\) or \(2, K\), got 'ab'"),
        ([0.1], r"lams must be finite numbers of shape \(2,\) or \(2, K\), got shape \(1,\)"),
        ([[0.1, np.nan], [0.2, 0.3]], r"finite numbers .* got shape \(2, 2\)"),
        (np.zeros((2, 0)), r"got shape \(2, 0\)"),
        (np.zeros((2, 1, 1)), r"got shape \(2, 1, 1\)"),
    ):
        with pytest.raises(ValueError, match=match):
            lam_grid(bad, 2)


@pytest.mark.parametrize("cls", [LambdaTuningConfig, SceneLambdaConfig])
def test_the_one_step_envs_take_the_scorings_configurations_as_objects_or_dicts(cls):
    """fitness, field and planner: a config object, a dict of its fields (as VirtualObstacle-v0 takes them),
    or None; anything else is refused naming the field."""
    by_dict = cls(fitness={}, field={"eta": 2.0}, planner={"max_steps": 300})
    by_object = cls(fitness=FitnessConfig(), field=FieldConfig(eta=2.0), planner=PlannerConfig(max_steps=300))
    for name in ("fitness", "field", "planner"):
        assert getattr(by_dict, name) == getattr(by_object, name)
    assert cls().fitness == FitnessConfig() and cls().field is None and cls().planner == PlannerConfig()
    for name in ("fitness", "field", "planner"):
        with pytest.raises(ValueError, match=f"^{name} must be a "):
            cls(**{name: 3})


def test_reset_options_are_none_or_a_dict_of_scenario_and_scenario_options():
    for ok in (None, {}, {"scenario": "paper-a1"}, {"scenario": "map:x", "scenario_options": {}}):
        assert check_reset_options(ok) is None
    with pytest.raises(ValueError, match=r"options must be a dict or None, got \[\('scenario', 1\)\]"):
        check_reset_options([("scenario", 1)])
    with pytest.raises(
        ValueError, match=r"reset options: unknown key\(s\) \['lam', 'speed'\]; expected 'scenario'"
    ):
        check_reset_options({"speed": 1, "lam": 2, "scenario": "paper-a1"})
    env = VirtualObstacleEnv()
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['speed'\]"):
        env.reset(options={"speed": 1})


def test_caps_are_refused_with_the_cap_and_how_to_raise_it():
    raise_it = "to go beyond, raise vo_gym.sim.envs.config.VirtualObstacleConfig"
    with pytest.raises(ValueError) as err:
        VirtualObstacleConfig(lam=2 * 10**6)
    assert str(err.value) == (
        "lam must be <= 1e+06 (VirtualObstacleConfig.MAX_LAM: the observation holds lam as a float32), got "
        f"2000000; {raise_it}.MAX_LAM"
    )
    with pytest.raises(ValueError) as err:
        VirtualObstacleConfig(substeps=1001)
    assert str(err.value) == (
        f"substeps must be <= 1000 (VirtualObstacleConfig.MAX_SUBSTEPS), got 1001; {raise_it}.MAX_SUBSTEPS"
    )
    assert VirtualObstacleConfig(lam=10**6, substeps=1000, render_size=4096).lam == 1e6


def test_lambda_tuning_plans_with_its_field_fitness_and_planner():
    field, planner = FieldConfig(eta=2.0), PlannerConfig(max_steps=50)
    cfg = LambdaTuningConfig(field=field, planner=planner)
    assert cfg.planning() == {"field": field, "fitness": FitnessConfig(), "planner": planner}
