"""Issue 17, item 3, the rest of its list: a negative seed, an empty ``--out``, a full disk, the actions
both envs take (no complex lam, no shape (1, N)), a fixed ``lam`` beyond the observation's float32, and
the RL configuration's schema (``config.yml``, ``--set``, a policy file's spaces). Each test fails on the
code before the fix."""

from __future__ import annotations

import errno
import math
import os

import gymnasium as gym
import numpy as np
import pytest
from _cli import error_line

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core import io
from vo_gym.core.config import shown


# -- CLI arguments ------------------------------------------------------------------------------------
def test_play_refuses_a_negative_seed_inerror_line(capsys, tmp_path):
    # was: gymnasium's "Seed must be greater or equal to zero" traceback, after the env was made
    out = tmp_path / "x.gif"
    error_line(
        capsys, ["play", "--seed", "-1", "--out", str(out)], "--seed must be a whole number in [0, 2**63)", 2
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--no-figures"],  # was: wrote table.md ... into the current directory
        ["table", "--diameters", "0.3", "--steps", "0.1", "--margins", "0.1"],  # was: "PosixPath('.')..."
        ["benchmark-tuners"],  # was: ran, to write into the current directory
        ["evaluate", "--run", "nowhere"],
        ["train"],  # was: trained into runs/... (the default), as if --out were not given
        ["play"],
    ],
)
def test_an_empty_out_is_refused_by_every_command(capsys, tmp_path, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    error_line(capsys, [*argv, "--out", ""], "--out must name a file or directory, got ''", 2)
    assert list(tmp_path.iterdir()) == []


def test_check_out_refuses_empty_names_only():
    assert io.check_out("a/b") == io.Path("a/b")
    for bad in ("", "  ", None, 3):
        with pytest.raises(ValueError, match="--out must name a file or directory"):
            io.check_out(bad)


def _full_disk(monkeypatch):
    """Every fsync of the atomic writer fails as on a full disk (ENOSPC carries no file name)."""

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(io.os, "fsync", full)


def test_a_full_disk_names_the_file_being_written(tmp_path, monkeypatch):
    _full_disk(monkeypatch)
    target = tmp_path / "t.txt"
    with pytest.raises(OSError) as info:
        io.write_text_atomic(target, "x")
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(target)
    assert list(tmp_path.iterdir()) == []  # no temporary left


def test_a_full_disk_is_one_cli_line_naming_the_file(capsys, tmp_path, monkeypatch):
    # was: "vo-gym reproduce: error: No space left on device", no file named
    _full_disk(monkeypatch)
    out = tmp_path / "r"
    line = error_line(
        capsys, ["reproduce", "--no-figures", "--no-readings", "--quiet", "--out", str(out)], "", 1
    )
    assert f"{str(out / 'table.md')!r}: No space left on device" in line, line


def test_shown_is_one_line_for_an_array():
    text = shown(np.ones((4, 1)) + 1j)
    assert "\n" not in text and text.startswith("array([[1.+1.j]")


# -- env actions ----------------------------------------------------------------------------------------
ENVS = ["vo_gym/VirtualObstacle-v0", "vo_gym/LambdaTuning-v0"]


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize(
    "action, match",
    [
        (np.array([0.5 + 1j]), "action must be"),  # was: accepted, the imaginary part dropped
        (0.5 + 1j, "action must be"),
        (np.array([[0.5]]), r"got shape \(1, 1\)"),  # was: accepted by VirtualObstacle-v0
        (np.array([True]), "action must be"),
        ([0.5, 0.5], r"got shape \(2,\)"),
    ],
)
def test_single_envs_refuse_complex_boolean_and_misshapen_actions(env_id, action, match):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(action)
    env.close()


@pytest.mark.parametrize("env_id", ENVS)
def test_single_envs_take_a_number_or_shape_one(env_id):
    for action in (np.array([0.5], dtype=np.float32), 0.5, np.float64(0.5)):
        env = gym.make(env_id)
        env.reset(seed=0)
        assert np.isfinite(env.unwrapped.step(action)[1])
        env.close()


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize(
    "shape, value, match",
    [
        ((1, 2), 0.5, r"got shape \(1, 2\)"),  # was: accepted by the native VirtualObstacle-v0
        ((2, 1, 1), 0.5, r"got shape \(2, 1, 1\)"),  # was: accepted too
        ((2, 1), 0.5 + 1j, "actions must be"),  # was: accepted by both, the imaginary part dropped
    ],
)
def test_native_vector_envs_refuse_what_the_single_env_refuses(env_id, shape, value, match):
    env = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(np.full(shape, value))
    assert np.isfinite(env.step(np.full((2, 1), 0.5))[1]).all()  # the shapes it takes
    assert np.isfinite(env.step(np.full(2, 0.5))[1]).all()
    env.close()


def test_a_fixed_lam_beyond_the_float32_observation_is_refused():
    from vo_gym.sim.envs.config import VirtualObstacleConfig

    # was: lam=1e300 gave inf as the observation's last entry
    with pytest.raises(ValueError, match=r"lam must be <= 1e\+06 \(VirtualObstacleConfig.MAX_LAM"):
        gym.make("vo_gym/VirtualObstacle-v0", lam=1e300)
    env = gym.make("vo_gym/VirtualObstacle-v0", lam=VirtualObstacleConfig.MAX_LAM)
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs).all() and obs[-1] == np.float32(1e6)
    env.close()


# -- the RL configuration -----------------------------------------------------------------------------
RL = pytest.mark.extra("rl")


@RL
@pytest.mark.parametrize(
    "override, match",
    [
        ("n_envs=100000", "n_envs must be <= 1024 with vec_env: native (vo_gym.agents.rl.config.MAX_N_ENVS)"),
        # was: "must be in [0, -99999999999999995697]", a negative range
        ("n_envs=99999999999999999999", "n_envs must be <= 1024"),
        (
            "hyperparams.buffer_size=100000000000",
            "hyperparams.buffer_size must be a whole number >= 1 and <=",
        ),
        ("device=foo", "device must be a torch device"),
        ("hyperparams.policy_kwargs.net_arch=[-5,64]", "hyperparams.policy_kwargs.net_arch must be a list"),
        ("hyperparams.policy_kwargs.net_arch=abc", "hyperparams.policy_kwargs.net_arch must be a list"),
        ("hyperparams.policy_kwargs.net_arch=[200000,200000]", "at most 16 layers of at most 4096 units"),
        ("hyperparams.learning_rate=abc", "hyperparams.learning_rate must be a finite number > 0"),
        ("hyperparams.learning_rate=1e400", "hyperparams.learning_rate must be a finite number > 0"),
        ("policy=CnnPolicy", "policy must be one of ['MlpPolicy']"),
        ("hyperparams.policy_kwargs.foo=1", "'hyperparams.policy_kwargs.foo' is not a keyword argument"),
        ("hyperparams.replay_buffer_class=HerReplayBuffer", "hyperparams.replay_buffer_class must be null"),
        ("hyperparams.policy_kwargs.optimizer_class=Adam", "optimizer_class must be null"),
        ("hyperparams.gamma=nan", "hyperparams.gamma must be a finite number >= 0 and <= 1"),
    ],
)
def test_train_refuses_a_bad_configuration_value_before_anything_is_made(capsys, tmp_path, override, match):
    out = tmp_path / "run"
    error_line(capsys, ["train", "--out", str(out), "--set", override], match, 2)
    assert not out.exists()


@RL
def test_train_refuses_a_buffer_beyond_its_memory_cap_before_writing_the_run(capsys, tmp_path):
    # within buffer_size's range, but 10.8 GiB for the env's spaces: refused before config.yml is written
    out = tmp_path / "run"
    error_line(
        capsys,
        ["train", "--out", str(out), "--set", "hyperparams.buffer_size=100000000"],
        "needs 10.8 GiB, beyond the cap of 4 GiB (vo_gym.agents.rl.schema.MAX_BUFFER_BYTES)",
        2,
    )
    assert not out.exists()


@RL
def test_train_on_an_env_without_a_configuration_speaks_of_config(capsys, tmp_path):
    line = error_line(capsys, ["train", "--env", "CartPole-v1", "--out", str(tmp_path / "r")], "--env", 2)
    assert "pass --config FILE.yml" in line


@RL
def test_the_schema_accepts_the_shipped_configurations():
    from vo_gym.agents.rl.config import config_names, load_config

    for name in config_names():
        assert load_config(name)["hyperparams"] is not None  # validated where read, no error


@RL
@pytest.mark.parametrize(
    "data",
    [
        {"type": "Discrete", "n": 10**12},  # was: accepted, SB3 built a 10**12-unit output layer
        {"type": "Box", "shape": [10**6, 10**6], "dtype": "float32", "low": [], "high": []},
        {"type": "Box", "shape": [True], "dtype": "float32", "low": [0.0], "high": [1.0]},
        {"type": "Box", "shape": [1], "dtype": "int64", "low": [0], "high": [1]},
        {"type": "Dict"},
    ],
)
def test_a_policy_files_space_is_bounded_before_it_is_built(data):
    from vo_gym.agents.rl.policy_files import space_from_json

    with pytest.raises(ValueError, match=r"expected a Box or Discrete space .*MAX_SPACE_SIZE"):
        space_from_json(data, "observation_space")
    assert space_from_json({"type": "Discrete", "n": 5}).n == 5


# -- the frames of a recording, the counts of an evaluation -------------------------------------------
@pytest.mark.parametrize(
    "extra, match",
    [
        # was: 251 frames of 4096² pixels kept before the GIF was refused, frame by frame
        (["--size", "4096"], "up to 251 frames (the episodes' step budgets) of 4096x4096 pixels, 3.92 GiB"),
        (["--scenario", "random", "--max-steps", "1000000"], "up to 1000001 frames"),
    ],
)
def test_play_refuses_a_recording_beyond_its_frame_memory(capsys, tmp_path, monkeypatch, extra, match):
    import vo_gym.app.commands.play as play

    def refuse(*args, **kwargs):
        raise AssertionError("the episode was played before the recording was refused")

    monkeypatch.setattr(play, "_play", refuse)
    line = error_line(capsys, ["play", "--out", str(tmp_path / "p.gif"), *extra], match, 2)
    assert "vo_gym.app.commands.play.MAX_GIF_BYTES" in line
    assert not list(tmp_path.iterdir())


def test_check_gif_frames_is_exact_at_the_cap(monkeypatch):
    import vo_gym.app.commands.play as play

    monkeypatch.setattr(play, "MAX_GIF_BYTES", 10 * 4 * 4)
    play.check_gif_frames(10, 4)
    with pytest.raises(ValueError, match="up to 11 frames"):
        play.check_gif_frames(11, 4)


def test_max_budget_is_the_largest_episode_budget():
    from vo_gym.sim.envs.config import VirtualObstacleConfig

    assert VirtualObstacleConfig().max_budget() == 250  # paper-a3: 2.5 m at 0.1 m, budget factor 10
    assert VirtualObstacleConfig(max_steps=7).max_budget() == 7
    # a generated scenario: the arena's diagonal (2 sqrt(2) x 3 m) at 0.1 m, factor 10
    assert VirtualObstacleConfig(scenario="random").max_budget() == math.ceil(10 * 6 * math.sqrt(2) / 0.1)


@RL
@pytest.mark.parametrize(
    "option, value, match",
    [
        ("--episodes", "1000001", "--episodes must be <= 100000 (vo_gym.agents.rl.evaluate.MAX_EPISODES)"),
        ("--static-seeds", "100000000", "--static-seeds must be <= 10000"),
        ("--configs", "1000001", "--configs must be <= 100000"),
        ("--resolution", "1e-9", "more than the cap of 1000001"),
        ("--resolution", "nan", "--resolution must be finite"),
    ],
)
def test_evaluate_refuses_its_counts_before_loading_the_run(capsys, tmp_path, option, value, match):
    error_line(capsys, ["evaluate", "--run", str(tmp_path / "nowhere"), option, value], match, 2)


def test_play_refuses_an_unwritable_out_before_the_episode(capsys, tmp_path, monkeypatch):
    import vo_gym.app.commands.play as play

    def refuse(*args, **kwargs):
        raise AssertionError("the episode was played before --out was refused")

    monkeypatch.setattr(play, "_play", refuse)
    (tmp_path / "afile").write_text("")
    # was: the episode played, then "File exists" (and imageio's "Exception ignored" traceback)
    error_line(capsys, ["play", "--out", str(tmp_path / "afile" / "x.gif")], "is a file, not a directory", 2)
    ro = tmp_path / "ro"
    ro.mkdir()
    monkeypatch.setattr(io.os, "access", lambda path, mode: str(path) != str(ro))  # as for a non-root user
    error_line(
        capsys, ["play", "--out", str(ro / "d" / "x.gif")], f"the directory {str(ro)!r} is not writable", 2
    )
    assert list(ro.iterdir()) == []


# -- found by tests/test_fuzz.py -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        # was: accepted when the env was made, a ValueError at its first reset (the robot drawn then)
        ({"randomize": True, "diameter": 2**31}, "diameter must be at most 10 m"),
        ({"diameter": (0.1, 1e9)}, r"diameter must be at most 10 m .*got \(0.1, 1000000000.0\)"),
        ({"margin": (0.0, 11)}, "margin must be at most 10 m"),
        # was: bool(value), so randomize="no" drew random robots
        ({"randomize": "no"}, "randomize must be True or False, got 'no'"),
        ({"randomize": 1}, "randomize must be True or False, got 1"),
        ({"step_le_radius": "false"}, "step_le_radius must be True or False"),
        ({"record_path": None}, "record_path must be True or False"),
    ],
)
def test_lambda_tuning_checks_its_ranges_and_flags_when_made(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("vo_gym/LambdaTuning-v0", **kwargs)
    with pytest.raises(ValueError, match=match):
        gym.make_vec("vo_gym/LambdaTuning-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)


def test_max_goal_distance_fits_the_float32_observation_space():
    # was: accepted, and the observation space's bound overflowed to inf (numpy's cast warning)
    with pytest.raises(ValueError, match=r"max_goal_distance must be <= 3.403e\+38"):
        gym.make("vo_gym/VirtualObstacle-v0", max_goal_distance=1e300)
    env = gym.make("vo_gym/VirtualObstacle-v0", max_goal_distance=3e38)
    assert np.isfinite(env.observation_space.high).all()
    env.close()


def test_a_robot_too_large_for_the_scenarios_start_is_refused_when_the_env_is_made():
    # was (found by the fuzzer): gym.make(..., diameter=5) accepted, a ValueError at the first reset
    for make in (
        lambda: gym.make("vo_gym/VirtualObstacle-v0", diameter=5),
        lambda: gym.make_vec(
            "vo_gym/VirtualObstacle-v0", num_envs=2, vectorization_mode="vector_entry_point", diameter=5
        ),
    ):
        with pytest.raises(ValueError, match=r"scenario 'paper-a3': the robot \(radius 2.5 m\) at the start"):
            make()


@pytest.mark.parametrize(
    "kwargs", [{"diameter": 4}, {"diameter": (0.2, 4.0), "scenario": ["paper-a3", "random"]}]
)
def test_lambda_tuning_refuses_a_robot_too_large_for_its_random_scenarios_when_made(kwargs):
    # was (found by the fuzzer): accepted, then the generator's min_distance error at the first reset
    kwargs = {"scenario": "random", **kwargs}
    with pytest.raises(ValueError, match=r"a robot of radius 2 m does not fit the random scenarios"):
        gym.make("vo_gym/LambdaTuning-v0", **kwargs)
    env = gym.make("vo_gym/LambdaTuning-v0", scenario="random", diameter=(0.2, 1.0))  # the largest fits
    env.reset(seed=0)
    env.close()


@pytest.mark.parametrize(
    "noise, ok",
    [
        (None, True),
        ({"normal": 0.2}, True),
        ({"ornstein_uhlenbeck": 1}, True),
        ({"normal": 0.0}, False),
        ({"normal": float("nan")}, False),
        ({"normal": True}, False),
        ({"gaussian": 0.2}, False),
        ({"normal": 0.2, "ornstein_uhlenbeck": 0.2}, False),
        ("NormalActionNoise", False),
    ],
)
def test_action_noise_is_a_kind_and_its_sigma_never_a_class(noise, ok):
    from vo_gym.agents.rl.schema import check_hyperparams

    if ok:
        check_hyperparams("td3", {"action_noise": noise})
    else:
        with pytest.raises(ValueError, match="hyperparams.action_noise"):
            check_hyperparams("td3", {"action_noise": noise})


_SCHEDULE = "a finite number > 0, or a linear schedule lin_<number > 0> such as lin_3e-4"
_ENTROPY = "a finite number >= 0, 'auto' or 'auto_<number > 0>' (SAC's learned entropy and its start)"


@pytest.mark.parametrize(
    "key, good, bad",
    [
        (
            "learning_rate",
            [3e-4, 1, "lin_3e-4", "lin_1"],
            [0.0, -1e-3, "lin_0", "lin_-1", "lin_x", "lin_inf", "3e-4"],
        ),
        (
            "ent_coef",
            [0.0, 0.1, "auto", "auto_0.1"],
            [-0.1, "auto_0", "auto_", "auto_nan", "auto0.1", "lin_1"],
        ),
    ],
)
def test_schedules_and_sacs_entropy_take_a_positive_number_after_their_prefix(key, good, bad):
    from vo_gym.agents.rl.schema import check_hyperparams

    for v in good:
        check_hyperparams("sac", {key: v})
    rule = _SCHEDULE if key == "learning_rate" else _ENTROPY
    for v in bad:
        with pytest.raises(ValueError) as exc:
            check_hyperparams("sac", {key: v}, "run.yml")
        assert str(exc.value) == f"run.yml: hyperparams.{key} must be {rule}, got {v!r}"
