"""The native vector env of vo_gym/VirtualObstacle-v0 against N single envs in Gymnasium's SyncVectorEnv,
its vector wrappers, and its stable-baselines3 adapter."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core.config import FieldConfig
from vo_gym.core.geometry import outside_box, segment_hits_circle
from vo_gym.core.scenarios import Scenario
from vo_gym.sim.envs.vector import VirtualObstacleVectorEnv
from vo_gym.sim.wrappers import FitnessReward, FitnessRewardVector, RescaleLambda, RescaleLambdaVector

ID = "vo_gym/VirtualObstacle-v0"


def _native(n, **kwargs):
    return gym.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _sync(n, wrappers=(), autoreset_mode=None, **kwargs):
    vector_kwargs = {} if autoreset_mode is None else {"autoreset_mode": autoreset_mode}
    return gym.make_vec(
        ID,
        num_envs=n,
        vectorization_mode="sync",
        wrappers=list(wrappers),
        vector_kwargs=vector_kwargs,
        **kwargs,
    )


def _same(a, b, where, skip=()):
    """Equal infos/observations: the same keys, masks and dtypes; floats to 1e-6 (observations) or 1e-9."""
    if isinstance(a, dict):
        keys_a = set(a) - set(skip) - {"_" + k for k in skip}
        keys_b = set(b) - set(skip) - {"_" + k for k in skip}
        assert keys_a == keys_b, (where, keys_a ^ keys_b)
        for k in keys_a:
            _same(a[k], b[k], f"{where}/{k}", skip)
        return
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype == object:
        assert a.shape == b.shape, where
        for x, y in zip(a, b):
            assert (x is None) == (y is None), where
            if x is not None:
                if isinstance(x, dict):
                    _same(x, y, where, skip)
                else:
                    np.testing.assert_allclose(
                        np.asarray(x, dtype=float), np.asarray(y, dtype=float), atol=1e-9, err_msg=where
                    )
        return
    assert a.dtype == b.dtype, (where, a.dtype, b.dtype)
    assert a.shape == b.shape, (where, a.shape, b.shape)
    if a.dtype.kind == "f":
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 if a.dtype == np.float32 else 1e-9, err_msg=where)
    else:
        np.testing.assert_array_equal(a, b, err_msg=where)


def _compare(n, steps, seed=3, native=None, sync=None, policy=None, skip=(), options=None, **kwargs):
    """Step the native and the sync vector env side by side with the same actions; return event counts."""
    native = native or _native(n, **kwargs)
    sync = sync or _sync(n, **kwargs)
    rng = np.random.default_rng(seed)
    o1, i1 = native.reset(seed=seed, options=options)
    o2, i2 = sync.reset(seed=seed, options=options)
    _same(o1, o2, "reset obs")
    _same(i1, i2, "reset info", skip)
    counts = {"ended": 0, "collided": 0, "reached": 0, "truncated": 0, "stuck": 0, "autoreset": 0}
    for t in range(steps):
        a = policy(rng, n) if policy else rng.uniform(0.0, 1.0, (n, 1)).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        for k, name in enumerate(("obs", "reward", "terminated", "truncated", "info")):
            _same(r1[k], r2[k], f"step {t} {name}", skip)
        info = r1[4]
        counts["ended"] += int((r1[2] | r1[3]).sum())
        counts["truncated"] += int(r1[3].sum())
        for key in ("collided", "reached", "stuck"):
            counts[key] += int((info[key] & info["_" + key]).sum())
            if "final_info" in info:  # same-step autoreset: the ended episodes' last step
                counts[key] += int((info["final_info"][key] & info["final_info"]["_" + key]).sum())
    return counts


# -- construction -------------------------------------------------------------------------------------


def test_make_vec_gives_the_native_vector_env_with_batched_spaces():
    env = _native(4, scenario="random")
    assert isinstance(env, VectorEnv) and isinstance(env.unwrapped, VirtualObstacleVectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    single = gym.make(ID, scenario="random")
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    assert env.observation_space == batch_space(single.observation_space, 4)
    assert env.action_space == batch_space(single.action_space, 4)
    obs, info = env.reset(seed=0)
    assert obs.shape == (4, 94) and obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert info["_reached"].all() and info["reached"].dtype == np.bool_ and info["steps"].dtype == np.int64


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"terminate_on_collision": False}, "terminate_on_collision=False is not supported"),
        ({"render_mode": "rgb_array"}, "render_mode"),
        ({"loops": {0: [[0.0, 0.0]]}}, "loops"),
        ({"num_envs": 0}, "num_envs"),
        ({"autoreset_mode": "Disabled"}, "autoreset_mode"),
        ({"sensing": "sonar"}, "sensing"),
        ({"lidar_beams": 2}, "lidar_beams"),
    ],
)
def test_bad_arguments_are_refused_in_one_line(kwargs, match):
    kwargs = dict(kwargs)
    n = kwargs.pop("num_envs", 2)
    with pytest.raises(ValueError, match=match) as exc:
        VirtualObstacleVectorEnv(n, **kwargs)
    assert "\n" not in str(exc.value)


def test_bad_actions_seeds_and_options_are_refused():
    env = _native(3, scenario="random")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(seed=0, options={"bogus": 1})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([[0.5], [np.nan], [0.5]]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((2, 1)))


# -- equality with the single env ---------------------------------------------------------------------


@pytest.mark.parametrize("sensing", ["lidar", "exact"])
def test_random_scenarios_equal_the_single_env(sensing):
    counts = _compare(6, 160, scenario="random", sensing=sensing)
    assert counts["reached"] > 0 and counts["ended"] > 6  # episodes ended and were autoreset


@pytest.mark.parametrize("sensing", ["lidar", "exact"])
def test_moving_obstacles_and_collisions_equal_the_single_env(sensing):
    counts = _compare(6, 160, scenario="moving", sensing=sensing)
    assert counts["collided"] > 0 and counts["reached"] > 0


def test_paper_scenario_collisions_equal_the_single_env():
    # small lam drives the robot into the paper's obstacles
    counts = _compare(4, 120, scenario="paper-a3", policy=lambda rng, n: rng.uniform(0.0, 0.15, (n, 1)))
    assert counts["collided"] > 0


def test_budget_truncation_and_fixed_lam_equal_the_single_env():
    counts = _compare(4, 60, scenario="random", max_steps=12, lam=0.4)
    assert counts["truncated"] > 0


def test_classic_apf_equals_the_single_env():
    counts = _compare(2, 100, scenario="paper-a1", virtual_obstacle=False, sensing="exact", max_steps=40)
    assert counts["ended"] > 0


def test_wall_contacts_equal_the_single_env():
    # the arena is a corridor: the robot goes round the obstacle and into a wall
    sc = Scenario(
        name="corridor",
        start=(-2.0, 0.0),
        goal=(2.0, 0.0),
        centers=[(0.0, 0.05)],
        radii=[0.3],
        bounds=(-3.0, -0.45, 3.0, 0.6),
    )
    counts = _compare(3, 80, scenario=sc, policy=lambda rng, n: np.full((n, 1), 1.0, dtype=np.float32))
    assert counts["collided"] > 0


def test_same_step_autoreset_equals_gymnasiums():
    counts = _compare(
        4,
        120,
        native=_native(4, scenario="moving", autoreset_mode="SameStep"),
        sync=_sync(4, autoreset_mode=AutoresetMode.SAME_STEP, scenario="moving"),
    )
    assert counts["ended"] > 0


def test_reset_with_a_scenario_option_and_seed_lists():
    native, sync = _native(3, scenario="random"), _sync(3, scenario="random")
    o1, i1 = native.reset(seed=[5, None, 7], options={"scenario": "paper-a2"})
    o2, i2 = sync.reset(seed=[5, None, 7], options={"scenario": "paper-a2"})
    _same(o1, o2, "obs")
    _same(i1, i2, "info")


# -- vector wrappers ----------------------------------------------------------------------------------


def test_vector_wrappers_equal_the_single_env_wrappers():
    kw = dict(scenario="moving")
    native = RescaleLambdaVector(FitnessRewardVector(_native(5, **kw), unreached_penalty=50.0))
    sync = _sync(5, wrappers=[lambda e: FitnessReward(e, unreached_penalty=50.0), RescaleLambda], **kw)
    assert native.single_action_space == sync.single_action_space
    counts = _compare(
        5, 150, native=native, sync=sync, policy=lambda rng, n: rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    )
    assert counts["ended"] > 0 and counts["collided"] > 0


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_vector_wrappers_equal_the_single_env_wrappers_in_both_autoreset_modes(mode):
    kw = dict(scenario="moving")
    native = RescaleLambdaVector(FitnessRewardVector(_native(4, autoreset_mode=mode, **kw)))
    sync = _sync(4, wrappers=[FitnessReward, RescaleLambda], autoreset_mode=AutoresetMode(mode), **kw)
    assert native.single_action_space == sync.single_action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    counts = _compare(
        4,
        150,
        native=native,
        sync=sync,
        policy=lambda rng, n: rng.uniform(-1.5, -0.5, (n, 1)).astype(np.float32),
    )
    assert counts["collided"] > 0 and counts["ended"] > 0


def test_fitness_reward_vector_same_step_matches_and_returns_minus_the_fitness():
    native = FitnessRewardVector(_native(4, scenario="random", autoreset_mode="SameStep"))
    sync = _sync(4, wrappers=[FitnessReward], autoreset_mode=AutoresetMode.SAME_STEP, scenario="random")
    _compare(4, 120, native=native, sync=sync)
    # a reached episode's return is minus its fitness
    env = FitnessRewardVector(_native(2, scenario="paper-a3", lam=0.48, sensing="exact"))
    env.reset(seed=0)
    total = np.zeros(2)
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.zeros((2, 1)))
        total += r
        if (term | trunc).all():
            break
    assert info["reached"].all()
    np.testing.assert_allclose(total, -info["fitness"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(info["fitness_return"], total, rtol=0, atol=1e-12)


def test_vector_wrappers_refuse_bad_input():
    with pytest.raises(ValueError, match="unreached_penalty"):
        FitnessRewardVector(_native(2), unreached_penalty=-1.0)
    cart = gym.make_vec("CartPole-v1", num_envs=2, vectorization_mode="sync")
    with pytest.raises(ValueError, match="RescaleLambdaVector"):
        RescaleLambdaVector(cart)
    wrapped = FitnessRewardVector(cart)
    wrapped.reset(seed=0)
    with pytest.raises(ValueError, match="partial_fitness"):
        wrapped.step(np.zeros(2, dtype=np.int64))


def test_infinite_safe_without_obstacles_matches():
    sc = Scenario(name="empty", start=(0.0, 0.0), goal=(1.0, 0.5))
    counts = _compare(2, 20, scenario=sc, sensing="exact", lidar_beams=0)
    assert counts["reached"] == 2 * counts["ended"] // 2 and counts["reached"] > 0
    env = _native(2, scenario=sc, sensing="exact", lidar_beams=0)
    _, info = env.reset(seed=0)
    assert np.all(info["safe"] == math.inf)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["random", "moving", "paper-a2"])
@pytest.mark.parametrize("sensing", ["lidar", "exact"])
@pytest.mark.parametrize("seed", [0, 1])
def test_long_rollouts_equal_the_single_env(scenario, sensing, seed):
    counts = _compare(16, 400, seed=seed, scenario=scenario, sensing=sensing)
    assert counts["ended"] > 16


def test_time_limit_and_growing_scenarios_equal_the_single_env():
    # gym.make's TimeLimit (sync) against the native env's max_episode_steps (as gym.make_vec passes it to a
    # vector_entry_point): the same episodes,
    # without info["path"] on the time limit's steps in the sync env (nor "TimeLimit.truncated", which
    # rl_zoo3's gym_patches add to gymnasium's TimeLimit once imported)
    counts = _compare(3, 40, scenario="random", max_episode_steps=9, skip=("path", "TimeLimit.truncated"))
    assert counts["truncated"] >= 3
    # an episode with more obstacles than the env was made for (paper-a3 has one)
    native = _native(2, scenario="paper-a3")
    counts = _compare(2, 150, seed=1, native=native, options={"scenario": "random"}, scenario="paper-a3")
    assert counts["ended"] > 0 and native.unwrapped._slots == 10


def test_pymunk_resolves_only_the_moves_that_touch(monkeypatch):
    """The closed-form screen hands pymunk the contact moves only, also with empty obstacle slots."""
    calls = []
    original = VirtualObstacleVectorEnv._pymunk_move

    def counting(self, i, tx, ty):
        out = original(self, i, tx, ty)
        calls.append(out[0])
        return out

    monkeypatch.setattr(VirtualObstacleVectorEnv, "_pymunk_move", counting)
    counts = _compare(6, 120, scenario="paper-a3", options={"scenario": "moving"})
    assert counts["collided"] > 0
    assert len(calls) == counts["collided"] and all(calls)


def test_obstacles_moving_without_walls_equal_the_single_env():
    sc = Scenario(
        name="drift",
        start=(0.0, 0.0),
        goal=(4.0, 0.5),
        centers=[(2.0, -1.0), (3.0, 1.5)],
        radii=[0.3, 0.2],
        velocities=[(0.0, 0.5), (0.1, -0.6)],
    )
    counts = _compare(
        3, 80, scenario=sc, policy=lambda rng, n: rng.uniform(0.0, 0.3, (n, 1)).astype(np.float32)
    )
    assert counts["ended"] > 0


@pytest.mark.parametrize(
    "options, first_bad_seed",
    [({"wall_clearance": 0.05}, 17), ({"clearance": 0.0}, 5)],
)
def test_a_start_the_robot_does_not_fit_raises_the_single_envs_error(options, first_bad_seed):
    """The starts of a reset are checked together; the first robot whose start fails raises its error."""
    single = gym.make(ID, scenario="random", scenario_options=options)
    for seed in range(first_bad_seed):
        single.reset(seed=seed)
    with pytest.raises(ValueError) as expected:
        single.reset(seed=first_bad_seed)
    env = _native(first_bad_seed + 3, scenario="random", scenario_options=options)
    with pytest.raises(ValueError) as got:
        env.reset(seed=0)
    assert str(got.value) == str(expected.value)
    assert "overlaps obstacle" in str(got.value) or "does not fit inside the bounds" in str(got.value)


def test_reset_budgets_fields_and_obstacle_slots_equal_the_single_envs():
    """Per-robot budgets, field configurations (the env's, a scenario's own gains, the defaults) and
    obstacle slots (fewer obstacles than slots padded) after a reset with mixed scenarios."""
    own = Scenario(
        name="own-gains",
        start=(0.0, 0.0),
        goal=(2.0, 1.0),
        centers=[(1.0, 1.5)],
        radii=[0.2],
        gains=FieldConfig(eta=2.0, rho0=1.5),
    )
    env = _native(4, scenario="random")
    env.reset(seed=0)
    venv = env.unwrapped
    venv.reset(seed=[0, 1, None, 2], options={"scenario": own})
    fields = [venv._fields[k] for k in venv._field_of.tolist()]
    assert fields == [FieldConfig(eta=2.0, rho0=1.5)] * 4
    single = gym.make(ID, scenario="random").unwrapped
    single.reset(seed=3)
    venv.reset(seed=3)
    for i in range(4):
        single.reset(seed=3 + i)
        assert venv.budget[i] == single.budget
        assert venv._fields[venv._field_of[i]] == single.field_config == FieldConfig()
        k = single.scenario.n_obstacles
        np.testing.assert_array_equal(venv.radii[i, :k], single.scenario.radii)
    fixed = _native(2, scenario="random", field={"eta": 3.0}).unwrapped
    fixed.reset(seed=0)
    assert [fixed._fields[k] for k in fixed._field_of.tolist()] == [FieldConfig(eta=3.0)] * 2
    # one scenario, with fewer obstacles than the slots: the empty slots are padded
    venv.reset(seed=0, options={"scenario": "paper-a3"})
    assert np.all(venv.pad[:, 1:] == math.inf) and np.all(venv.pad[:, 0] == 0.0)


def _check_the_contact_screen(monkeypatch, swept) -> dict[str, int]:
    """Check every call of the env's contact screen against the swept test on every robot: leaving the
    bounds, or ``swept(env, px, py, tx, ty, ncx, ncy, grow)`` (per robot: the move hits an obstacle). The
    counts of the calls and of the robots flagged, filled as the env steps."""
    original = VirtualObstacleVectorEnv._maybe_contact
    seen = {"flagged": 0, "checked": 0}

    def checked(self, px, py, tx, ty, ncx, ncy, moving):
        out = original(self, px, py, tx, ty, ncx, ncy, moving)
        grow = self.config.robot.radius + self.CONTACT_TOLERANCE
        b = self.bounds
        full = outside_box(tx, ty, (b[:, 0] + grow, b[:, 1] + grow, b[:, 2] - grow, b[:, 3] - grow))
        full |= swept(self, px, py, tx, ty, ncx, ncy, grow)
        np.testing.assert_array_equal(out, full & moving)
        seen["flagged"] += int(out.sum())
        seen["checked"] += 1
        return out

    monkeypatch.setattr(VirtualObstacleVectorEnv, "_maybe_contact", checked)
    return seen


def test_the_contact_screen_flags_exactly_the_moves_the_swept_test_flags(monkeypatch):
    """The screen skips robots farther from every obstacle than their move and their obstacles' moves
    allow; it flags the same robots as the swept test run on every robot and obstacle."""

    def swept(env, px, py, tx, ty, ncx, ncy, grow):
        reach = np.where(env.pad == 0.0, env.radii + grow, 0.0)
        bx, by = tx[:, None] - (ncx - env.cx), ty[:, None] - (ncy - env.cy)
        return segment_hits_circle(px[:, None], py[:, None], bx, by, env.cx, env.cy, reach).any(axis=1)

    seen = _check_the_contact_screen(monkeypatch, swept)
    rng = np.random.default_rng(0)
    for scenario in ("random", "moving"):
        env = _native(
            64, scenario=scenario, scenario_options={"max_speed": 0.8} if scenario == "moving" else None
        )
        env.reset(seed=1)
        for _ in range(120):
            env.step(rng.uniform(0.0, 0.2, (64, 1)).astype(np.float32))
    assert seen["checked"] == 240 and seen["flagged"] > 20


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_paths_equal_the_single_envs_at_every_step_as_the_buffer_grows(mode):
    """env.paths() (the path buffer grown past 64 points) against each single env's path, at every step."""
    n = 4
    native = _native(n, scenario="random", autoreset_mode=mode)
    sync = _sync(n, autoreset_mode=mode, scenario="random")
    native.reset(seed=5)
    sync.reset(seed=5)
    rng = np.random.default_rng(0)
    longest = 0
    for t in range(260):
        a = rng.uniform(0.3, 1.0, (n, 1)).astype(np.float32)
        info1, info2 = native.step(a)[4], sync.step(a)[4]
        if mode == "SameStep":
            info1, info2 = info1.get("final_info", {}), info2.get("final_info", {})
        if "path" in info2:  # the ended episodes' paths: the single env's tuples of (x, y), exactly
            for i in np.flatnonzero(info2["_path"]).tolist():
                assert type(info1["path"][i]) is tuple and info1["path"][i] == info2["path"][i]
                assert all(type(p) is tuple and len(p) == 2 for p in info1["path"][i])
        for i, (mine, env) in enumerate(zip(native.unwrapped.paths(), sync.envs)):
            np.testing.assert_array_equal(
                mine, np.array(env.unwrapped._path).reshape(-1, 2), err_msg=f"step {t} env {i}"
            )
            longest = max(longest, len(mine))
    assert longest > 64 and native.unwrapped._pbuf.shape[1] >= 128


def test_a_refused_action_changes_nothing_even_with_autoresets_due():
    """A bad action raises before the due autoresets happen: the trajectories go on as the single envs'."""
    n = 3
    native, sync = _native(n, scenario="random"), _sync(n, scenario="random")
    native.reset(seed=2)
    sync.reset(seed=2)
    rng = np.random.default_rng(1)
    refused = 0
    for t in range(150):
        if native.unwrapped.done.any() and refused < 3:
            with pytest.raises(ValueError, match="finite"):
                native.step(np.full((n, 1), np.nan, dtype=np.float32))
            refused += 1
        a = rng.uniform(0.0, 1.0, (n, 1)).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        for k, name in enumerate(("obs", "reward", "terminated", "truncated", "info")):
            _same(r1[k], r2[k], f"step {t} {name}")
    assert refused == 3


@pytest.mark.parametrize("lidar_range", [3.0, 4.0, 0.5, 2.5])
def test_lidar_ranges_of_any_max_range_equal_the_single_env(lidar_range):
    """The scaled ranges (a product for a power-of-two range, else a quotient) are the single env's."""
    native = _native(4, scenario="random", lidar_range=lidar_range)
    sync = _sync(4, scenario="random", lidar_range=lidar_range)
    assert (native.unwrapped._inv_range is None) == (lidar_range in (3.0, 2.5))
    beams = native.unwrapped._n_beams
    o1, _ = native.reset(seed=4)
    o2, _ = sync.reset(seed=4)
    np.testing.assert_array_equal(o1[:, :beams], o2[:, :beams])
    rng = np.random.default_rng(0)
    for t in range(40):
        a = rng.uniform(0.0, 1.0, (4, 1)).astype(np.float32)
        o1, o2 = native.step(a)[0], sync.step(a)[0]
        np.testing.assert_array_equal(o1[:, :beams], o2[:, :beams])  # the ranges: exactly
        _same(o1, o2, f"step {t} obs")


# -- real worlds: BARN's worlds and sets, ROS maps, groups, the global path -----------------------------


def _low_lam(rng, n):
    return rng.uniform(0.0, 0.25, (n, 1)).astype(np.float32)


#: a weak repulsion: BARN's robots then run into the cylinders (with the default gains they stop in front)
WEAK = {"eta": 0.02, "rho0": 0.5}


@pytest.mark.parametrize("sensing", ["lidar", "exact"])
def test_barn_sets_equal_the_single_env(sensing):
    counts = _compare(
        6, 150, scenario="barn-train", sensing=sensing, max_steps=120, field=WEAK, policy=_low_lam
    )
    assert counts["collided"] > 0 and counts["ended"] > 6


def test_a_barn_world_with_a_fixed_lam_equals_the_single_env():
    counts = _compare(3, 140, scenario="barn:17", lam=0.5, sensing="lidar")
    assert counts["reached"] > 0


@pytest.mark.parametrize("sensing", ["lidar", "exact"])
def test_maps_with_drawn_starts_and_goals_equal_the_single_env(sensing):
    counts = _compare(
        4, 120, scenario="map:tb3_sandbox", scenario_options={"min_distance": 1.0}, sensing=sensing,
        max_steps=40, policy=_low_lam,
    )  # fmt: skip
    assert counts["ended"] > 4 and counts["collided"] > 0


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_the_global_path_mode_equals_the_single_env(mode):
    kw = dict(scenario="barn-test", guide="global-path", lookahead=0.8, max_steps=100)
    native = _native(4, autoreset_mode=mode, **kw)
    sync = _sync(4, autoreset_mode=AutoresetMode(mode), **kw)
    counts = _compare(4, 130, native=native, sync=sync)
    assert counts["ended"] > 0
    _, info = native.reset(seed=0)
    assert info["lookahead"].shape == (4, 2) and info["_lookahead"].all()


def test_robots_on_indexed_and_on_slotted_scenarios_together_equal_the_single_env():
    """A reset option puts every robot on paper-a3 (its obstacle in the slots); the autoresets bring BARN's
    worlds (through the index): both kinds in one step, and the controller's rows wider than the slots."""
    counts = _compare(
        5, 150, scenario="barn-train", options={"scenario": "paper-a3"}, max_steps=25, sensing="exact",
        field=WEAK, policy=_low_lam,
    )  # fmt: skip
    assert counts["ended"] > 5


def test_the_contact_screen_of_indexed_robots_flags_exactly_the_swept_test(monkeypatch):
    def swept(env, px, py, tx, ty, ncx, ncy, grow):
        hits = np.zeros(env.num_envs, dtype=bool)
        for i in range(env.num_envs):
            sc = env._scenarios[i]
            c, r = sc.centers, sc.radii
            hits[i] = segment_hits_circle(px[i], py[i], tx[i], ty[i], c[:, 0], c[:, 1], r + grow).any()
        return hits

    seen = _check_the_contact_screen(monkeypatch, swept)
    rng = np.random.default_rng(0)
    env = _native(32, scenario="barn-train", max_steps=60, field=WEAK)
    env.reset(seed=1)
    for _ in range(80):
        env.step(_low_lam(rng, 32))
    assert seen["checked"] == 80 and seen["flagged"] > 10


# -- the differential-drive robot ---------------------------------------------------------------------

DRIVE = {"robot_model": "diff-drive"}
#: a faster robot (0.075 m a period): episodes of random scenes within a test's steps
FAST = {"robot_model": "diff-drive", "drive": {"max_speed": 1.5, "max_turn_rate": 3.0, "turn_accel": 40.0}}
SMALL_DWA = {"vx_samples": 3, "vtheta_samples": 6}


@pytest.mark.parametrize("sensing", ["lidar", "exact"])
def test_the_diff_drive_robot_with_the_apf_equals_the_single_env(sensing):
    counts = _compare(6, 200, scenario="random", sensing=sensing, max_steps=90, **FAST)
    assert counts["reached"] > 0 and counts["truncated"] > 0 and counts["ended"] > 6


def test_the_diff_drive_robot_among_moving_obstacles_equals_the_single_env():
    counts = _compare(6, 160, scenario="moving", max_steps=90, policy=_low_lam, **FAST)
    assert counts["collided"] > 0 and counts["ended"] > 6


@pytest.mark.parametrize("scenario", ["random", "moving"])
def test_dwa_equals_the_single_env(scenario):
    dwa = {**SMALL_DWA, "sim_granularity": 0.05}
    counts = _compare(4, 300, scenario=scenario, controller="dwa", dwa=dwa, max_steps=220, **DRIVE)
    assert counts["ended"] >= 4 and counts["reached"] > 0
    if scenario == "moving":
        assert counts["collided"] > 0  # DWA reads the obstacles where they are, not where they go


@pytest.mark.parametrize("controller", ["apf", "dwa"])
@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_the_diff_drive_robot_on_barn_along_the_global_path_equals_the_single_env(controller, mode):
    kw = dict(scenario="barn-test", guide="global-path", diameter=0.43, margin=0.05, max_steps=60, **DRIVE)
    kw.update({"controller": "dwa", "dwa": SMALL_DWA} if controller == "dwa" else {"field": WEAK})
    native = _native(4, autoreset_mode=mode, **kw)
    sync = _sync(4, autoreset_mode=AutoresetMode(mode), **kw)
    counts = _compare(4, 130, native=native, sync=sync)
    assert counts["ended"] >= 4


def test_diff_drive_robots_on_indexed_and_slotted_scenarios_and_a_wall_equal_the_single_env():
    counts = _compare(
        5, 140, scenario="barn-train", options={"scenario": "paper-a3"}, max_steps=40, controller="dwa",
        dwa=SMALL_DWA, **DRIVE,
    )  # fmt: skip
    assert counts["ended"] > 5
    sc = Scenario(
        name="corridor", start=(-2.0, 0.0), goal=(2.0, 0.0), centers=[(0.0, 0.05)], radii=[0.3],
        bounds=(-3.0, -0.45, 3.0, 0.6),
    )  # fmt: skip
    counts = _compare(3, 120, scenario=sc, policy=lambda rng, n: np.full((n, 1), 1.0, np.float32), **DRIVE)
    assert counts["collided"] > 0


def test_the_diff_drive_observation_and_state_info_of_the_vector_env():
    env = _native(3, scenario="random", **DRIVE)
    obs, info = env.reset(seed=0)
    assert obs.shape == (3, 96) and env.observation_space.contains(obs)
    assert info["state"].shape == (3, 5) and np.all(info["state"][:, 3:] == 0.0)
    np.testing.assert_array_equal(obs[:, 92], info["state"][:, 2].astype(np.float32))
