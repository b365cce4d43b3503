"""Training with stable-baselines3 (vo_gym.agents.rl.training, ``vo-gym train``), run configurations,
loading policies without pickles, and the amortised tuner (vo_gym.agents.rl.amortised)."""

import inspect
import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.agents.rl.amortised import AmortisedTuner, evaluate_amortised, held_out_configs, summarise_regret
from vo_gym.agents.rl.config import (
    DEFAULTS,
    apply_overrides,
    config_names,
    load_config,
    validate_config,
    zoo_file,
)
from vo_gym.agents.rl.policy_files import (
    PickleRefused,
    export_policy,
    latest_checkpoint,
    load_policy,
    load_run,
)
from vo_gym.agents.rl.training import default_run_dir, make_env, make_vec, resolve_run, train
from vo_gym.agents.rl.vec_env import native_vec_env
from vo_gym.agents.tuning.objective import Objective
from vo_gym.app.cli import main
from vo_gym.core.config import RobotConfig
from vo_gym.core.planner import rollout
from vo_gym.core.scenarios import get_scenario


def tiny_ppo(**changes):
    """PPO on LambdaTuning-v0 with a fixed robot: a few hundred steps take a second or two."""
    cfg = load_config("vo_gym/LambdaTuning-v0")
    cfg.update(
        algo="ppo",
        n_envs=1,
        vec_env="dummy",
        total_timesteps=256,
        eval_freq=128,
        n_eval_episodes=4,
        checkpoint_freq=128,
        env_kwargs={"scenario": "paper-a3"},
        hyperparams={"n_steps": 64, "batch_size": 32, "n_epochs": 1},
    )
    cfg.update(changes)
    return cfg


@pytest.mark.extra("rl")
def test_training_runs_end_to_end_and_saves_a_loadable_model(tmp_path):
    cfg = tiny_ppo()
    res = train(cfg, tmp_path, command="vo-gym train --test")
    assert res.num_timesteps == 256 and res.resumed_from is None
    # the run directory
    saved = yaml.safe_load((tmp_path / "config.yml").read_text())
    assert saved["algo"] == "ppo" and saved["env_id"] == "vo_gym/LambdaTuning-v0"
    assert saved["total_timesteps"] == 256 and saved["hyperparams"]["n_steps"] == 64
    assert set(saved) == set(DEFAULTS)
    assert (tmp_path / "command.txt").read_text() == "vo-gym train --test\n"
    import stable_baselines3
    import torch

    versions = json.loads((tmp_path / "versions.json").read_text())
    assert versions["stable_baselines3"] == stable_baselines3.__version__
    assert versions["torch"] == torch.__version__ and versions["gymnasium"] == gym.__version__
    assert latest_checkpoint(tmp_path).name == "model_256_steps.zip"
    ev = np.load(tmp_path / "eval" / "evaluations.npz")
    assert ev["timesteps"].tolist() == [128, 256] and ev["results"].shape == (2, 4)
    assert ev["successes"].all()  # paper-a3: every lambda reaches the goal
    assert list((tmp_path / "tb").iterdir())
    # the policy loads from policy.safetensors (no pickle) and acts as the trained one
    assert (tmp_path / "policy.safetensors").is_file() and (tmp_path / "model.zip").is_file()
    assert (tmp_path / "checkpoints" / "policy_256_steps.safetensors").is_file()
    assert (tmp_path / "eval" / "best_policy.safetensors").is_file()
    model, cfg2 = load_run(tmp_path)
    assert cfg2 == saved and model.num_timesteps == 256
    env = gym.make("vo_gym/LambdaTuning-v0")
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1,) and -1 <= action[0] <= 1
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], res.model.predict(obs, deterministic=True)[0]
    )
    # the same weights as the pickled model, tensor for tensor
    trusted, _ = load_run(tmp_path / "model.zip", trust_pickle=True)
    mine, theirs = model.policy.state_dict(), trusted.policy.state_dict()
    assert set(mine) == set(theirs)
    for k in mine:
        assert np.array_equal(mine[k].numpy(), theirs[k].numpy()), k
    latest, _ = load_run(tmp_path, "latest")
    best, _ = load_run(tmp_path, "best")
    assert latest.num_timesteps == 256 and best.num_timesteps in (128, 256)


@pytest.mark.extra("rl")
def test_resuming_continues_the_step_count(tmp_path):
    train(tiny_ppo(), tmp_path, command="first")
    # resuming unpickles the checkpoint: refused unless the caller trusts the run
    with pytest.raises(PickleRefused, match="trust-pickle"):
        train(tiny_ppo(total_timesteps=512), tmp_path, command="refused")
    res = train(tiny_ppo(total_timesteps=512), tmp_path, command="second", trust_pickle=True)
    assert res.resumed_from is not None and res.resumed_from.name == "model_256_steps.zip"
    assert res.num_timesteps == 512 and res.session_steps == 256
    assert (tmp_path / "command.txt").read_text().splitlines() == ["first", "second"]
    assert load_run(tmp_path)[0].num_timesteps == 512
    sessions = json.loads((tmp_path / "summary.json").read_text())
    assert [s["started_at_step"] for s in sessions] == [0, 256]
    assert [s["num_timesteps"] for s in sessions] == [256, 512]
    # the evaluation history is kept, not restarted
    ev = np.load(tmp_path / "eval" / "evaluations.npz")
    assert ev["timesteps"].tolist() == [128, 256, 384, 512]
    # a budget already reached trains no further
    again = train(tiny_ppo(total_timesteps=512), tmp_path, command="third", trust_pickle=True)
    assert again.num_timesteps == 512 and again.session_steps == 0
    # another algorithm cannot resume this run
    with pytest.raises(ValueError, match="algo"):
        train(tiny_ppo(algo="a2c", hyperparams={"n_steps": 64}), tmp_path, trust_pickle=True)


@pytest.mark.extra("rl")
def test_an_incomplete_checkpoint_is_skipped(tmp_path):
    train(tiny_ppo(), tmp_path)
    (tmp_path / "checkpoints" / "model_999_steps.zip").write_bytes(b"cut short")
    with pytest.warns(UserWarning, match="incomplete"):
        assert latest_checkpoint(tmp_path).name == "model_256_steps.zip"


@pytest.mark.extra("rl")
def test_off_policy_resume_restores_the_replay_buffer(tmp_path):
    cfg = load_config("vo_gym/LambdaTuning-v0")
    cfg.update(total_timesteps=120, eval_freq=0, checkpoint_freq=60, env_kwargs={"scenario": "paper-a3"})
    cfg["hyperparams"] = {**cfg["hyperparams"], "learning_starts": 50, "batch_size": 16}
    first = train({**cfg, "n_envs": 1, "vec_env": "dummy"}, tmp_path / "one")
    assert first.model.replay_buffer.size() == 120
    assert (tmp_path / "one" / "checkpoints" / "model_replay_buffer_120_steps.pkl").is_file()
    res = train(
        {**cfg, "n_envs": 1, "vec_env": "dummy", "total_timesteps": 180}, tmp_path / "one", trust_pickle=True
    )
    assert res.num_timesteps == 180 and res.model.replay_buffer.size() == 180
    # the shipped config's 8 native envs: the buffer holds 8 transitions per vector step
    first = train({**cfg, "total_timesteps": 160}, tmp_path / "native")
    assert first.model.replay_buffer.size() == 20 and first.model.replay_buffer.n_envs == 8
    res = train({**cfg, "total_timesteps": 240}, tmp_path / "native", trust_pickle=True)
    assert res.resumed_from.name == "model_160_steps.zip"
    assert res.num_timesteps == 240 and res.model.replay_buffer.size() == 30


@pytest.mark.extra("rl")
@pytest.mark.integration
def test_subproc_vec_env_workers_make_the_envs(tmp_path):
    cfg = load_config("vo_gym/VirtualObstacle-v0")
    cfg.update(n_envs=2, vec_env="subproc")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec(cfg)
    try:
        assert isinstance(venv, SubprocVecEnv) and venv.num_envs == 2
        obs = venv.reset()
        assert obs.shape == (2, 94) and np.isfinite(obs).all()
        # env k is seeded seed + k: two different scenarios
        assert not np.array_equal(obs[0], obs[1])
        obs, rew, done, info = venv.step(np.zeros((2, 1), dtype=np.float32))
        assert rew.shape == (2,) and np.isfinite(rew).all()
    finally:
        venv.close()


@pytest.mark.extra("rl")
def test_vo_gym_train_cli_and_its_command_line(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            *"train --env vo_gym/LambdaTuning-v0 --algo ppo --timesteps 128 --n-envs 1 --seed 3".split(),
            "--set",
            "env_kwargs={scenario: paper-a3}",
            "--set",
            "hyperparams={n_steps: 64, batch_size: 32}",
            *"--set eval_freq=0 --out".split(),
            str(out),
        ]
    )
    assert rc == 0
    assert "128 steps" in capsys.readouterr().out
    saved = yaml.safe_load((out / "config.yml").read_text())
    assert (
        saved["seed"] == 3
        and saved["algo"] == "ppo"
        and saved["hyperparams"] == {"n_steps": 64, "batch_size": 32}
    )
    line = (out / "command.txt").read_text().strip()
    assert line.startswith("vo-gym train --env vo_gym/LambdaTuning-v0") and "--timesteps 128" in line
    assert "--set 'hyperparams={n_steps: 64, batch_size: 32}'" in line


@pytest.mark.parametrize(
    "options, folder",
    [
        ({"env": "vo_gym/LambdaTuning-v0"}, "runs/LambdaTuning-v0/sac-seed0"),
        ({"env": "vo_gym/VirtualObstacle-v0"}, "runs/VirtualObstacle-v0/ppo-seed0"),
        ({"config": "VirtualObstacle-v0-moving"}, "runs/VirtualObstacle-v0-moving/ppo-seed0"),
        (
            {"env": "vo_gym/VirtualObstacle-v0", "config": "VirtualObstacle-v0-moving"},
            "runs/VirtualObstacle-v0-moving/ppo-seed0",
        ),
        ({"config": "VirtualObstacle-v0-discrete", "seed": 7}, "runs/VirtualObstacle-v0-discrete/ppo-seed7"),
        (
            {"config": "VirtualObstacle-v0", "algo": "a2c", "overrides": ["hyperparams={n_steps: 64}"]},
            "runs/VirtualObstacle-v0/a2c-seed0",
        ),
        ({"config": "vo_gym/VirtualObstacle-v0"}, "runs/VirtualObstacle-v0/ppo-seed0"),
        ({"config": "MINE"}, "runs/my-run/ppo-seed0"),
        ({"config": "vo_gym/VirtualObstacle-v0", "out": "elsewhere"}, "elsewhere"),
    ],
)
def test_each_configuration_trains_in_its_own_folder(options, folder, tmp_path):
    """Without --out a run goes to runs/<configuration>/<algo>-seed<seed> (issue 17: --config
    VirtualObstacle-v0-moving wrote into runs/VirtualObstacle-v0/ppo-seed0, the --env run's folder)."""
    if options.get("config") == "MINE":
        mine = tmp_path / "my-run.yml"
        mine.write_text("env_id: vo_gym/VirtualObstacle-v0\n")
        options = {"config": str(mine)}
    cfg, out = resolve_run(**options)
    assert out == Path(folder)
    if "out" not in options:
        assert default_run_dir(cfg, options.get("config")) == out


def test_train_from_options_gives_the_runs_keywords_to_resolve_run_and_the_others_to_train(
    tmp_path, monkeypatch
):
    from vo_gym.agents.rl import training

    seen = {}
    monkeypatch.setattr(
        training, "train", lambda cfg, out, **kw: seen.update(cfg=cfg, out=out, kw=kw) or "done"
    )
    options = {
        "config": "VirtualObstacle-v0-moving",
        "seed": 3,
        "overrides": ["n_envs=2"],
        "out": tmp_path / "r",
    }
    assert training.train_from_options(**options, resume=False, verbose=1) == "done"
    cfg, out = resolve_run(**options)
    assert seen == {"cfg": cfg, "out": out, "kw": {"resume": False, "verbose": 1}}
    assert cfg["seed"] == 3 and cfg["n_envs"] == 2 and out == tmp_path / "r"
    with pytest.raises(ValueError, match="algo must be one of"):
        training.train_from_options(algo="xyz", out=tmp_path / "r")
    # help() and editors see every keyword; an unknown one is refused before anything runs
    assert list(inspect.signature(training.train_from_options).parameters) == [
        "env", "config", "algo", "timesteps", "n_envs", "seed", "overrides", "out",
        "resume", "trust_pickle", "command", "progress_bar", "verbose", "overwrite",
    ]  # fmt: skip
    seen.clear()
    with pytest.raises(TypeError, match="'bogus'"):
        training.train_from_options(bogus=1, **options)
    assert seen == {}


def test_every_shipped_configuration_has_a_folder_of_its_own():
    folders = {default_run_dir(load_config(name), name) for name in config_names()}
    assert len(folders) == len(config_names())


@pytest.mark.extra("rl")
def test_vo_gym_train_with_a_config_name_writes_into_that_configs_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tiny = (
        "--timesteps 16 --n-envs 1 --set hyperparams.n_steps=16 --set hyperparams.batch_size=16 "
        "--set hyperparams.n_epochs=1 --set eval_freq=0 --set checkpoint_freq=16 --no-progress"
    ).split()
    assert main(["train", "--env", "vo_gym/VirtualObstacle-v0", *tiny]) == 0
    # the next documented train, another configuration of the same env, is not refused
    assert main(["train", "--config", "VirtualObstacle-v0-moving", *tiny]) == 0
    assert "runs/VirtualObstacle-v0-moving/ppo-seed0/policy.safetensors" in capsys.readouterr().out
    for name, scenario in (("VirtualObstacle-v0", "random"), ("VirtualObstacle-v0-moving", "moving")):
        saved = yaml.safe_load((tmp_path / "runs" / name / "ppo-seed0" / "config.yml").read_text())
        assert saved["env_kwargs"]["scenario"] == scenario


@pytest.mark.parametrize(
    "args, match",
    [
        ("--algo xyz", "algo must be one of"),
        ("--set hyperparams.gamma", "key=value"),
        ("--set nonsense=3", "unknown key 'nonsense'"),
        ("--config no/such/file.yml", "no such file"),
        ("--env vo_gym/Nope-v0", "ships no training configuration for this env"),
        ("--config Nope", "LambdaTuning-v0"),
        ("--seed -1", "seed must be a whole number"),
        ("--n-envs 0", "n_envs must be a whole number >= 1"),
        pytest.param("--set hyperparams.not_a_param=1", "not_a_param", marks=pytest.mark.extra("rl")),
        ("--set wrappers=[nope]", "unknown wrapper 'nope'"),
    ],
)
def test_vo_gym_train_bad_arguments_name_the_argument(tmp_path, capsys, args, match):
    rc = main(["train", "--out", str(tmp_path / "r"), "--timesteps", "64", *args.split()])
    assert rc == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "r" / "model.zip").exists()


def test_overrides_parse_yaml_values():
    cfg = apply_overrides(
        load_config("vo_gym/LambdaTuning-v0"),
        ["hyperparams.learning_rate=3e-4", "env_kwargs.margin=[0.0, 0.2]", "normalize_reward=true"],
    )
    assert cfg["hyperparams"]["learning_rate"] == 3e-4 and cfg["env_kwargs"]["margin"] == [0.0, 0.2]
    assert cfg["normalize_reward"] is True
    with pytest.raises(ValueError, match="eval_seed"):
        validate_config({**cfg, "eval_seed": 1.5})
    with pytest.raises(ValueError, match="torch_threads"):
        validate_config({**cfg, "torch_threads": -1})


def amortised_cfg(steps):
    cfg = load_config("vo_gym/LambdaTuning-v0")
    cfg.update(total_timesteps=steps, eval_freq=0, checkpoint_freq=0, seed=0)
    cfg["hyperparams"] = {**cfg["hyperparams"], "learning_starts": 200}
    return cfg


@pytest.mark.extra("rl")
def test_an_amortised_policy_trained_from_scratch_beats_a_random_lambda(tmp_path):
    res = train(amortised_cfg(1200), tmp_path)
    tuner = AmortisedTuner(res.model, yaml.safe_load((tmp_path / "config.yml").read_text()))
    results, info = evaluate_amortised(tuner, 40, resolution=0.01, static_configs=0, paper_lam=None)
    rows = {r["method"]: r for r in summarise_regret(results)}
    ours, rand = rows["amortised"], rows["uniform random λ"]
    assert ours["regret_F"] < 0.5 * rand["regret_F"]
    assert ours["regret_lam"] < rand["regret_lam"]
    assert info["held_out_seed"] not in (0, 10_000)
    # success: the chosen lambda's path reaches the goal without running through an obstacle

    pairs = held_out_configs(tuner.config, 40, info["held_out_seed"])
    for r, (robot, sc) in zip(results, pairs):
        res = rollout(get_scenario(sc), robot, np.array([r.lam["amortised"]]))
        assert r.success["amortised"] == float(res.reached[0] and not res.collided[0])
    assert ours["success"] == pytest.approx(np.mean([r.success["amortised"] for r in results]))


@pytest.mark.extra("rl")
def test_the_amortised_tuner_predicts_a_batch_in_one_pass_as_the_env_would(paper_robot, tmp_path):
    res = train(amortised_cfg(64), tmp_path)
    cfg = yaml.safe_load((tmp_path / "config.yml").read_text())
    tuner = AmortisedTuner(res.model, cfg)
    robots = [paper_robot, RobotConfig(0.5, 0.2, 0.05), RobotConfig(0.7, 0.3, 0.3)]
    lam = tuner.predict(robots)
    assert lam.shape == (3,) and np.all((0 <= lam) & (lam <= 1))
    # the same lambda the policy applies through the env and its wrappers

    env = make_env("vo_gym/LambdaTuning-v0", cfg["env_kwargs"], cfg["wrappers"])
    for r, expected in zip(robots, lam):
        obs, _ = env.reset(options={"diameter": r.diameter, "step": r.step, "margin": r.margin})
        action, _ = res.model.predict(obs, deterministic=True)
        _, _, _, _, info = env.step(action)
        assert info["lam"] == pytest.approx(expected, abs=1e-6)
    # behind the tuner interface: one evaluation, the predicted lambda

    out = tuner.tune(Objective(("paper-a3",), robots[1]))
    assert out.n_evaluations == 1 and out.lam == pytest.approx(lam[1], abs=1e-9)
    with pytest.raises(ValueError, match="seed of training"):
        held_out_configs(cfg, 5, seed=0)
    with pytest.raises(ValueError, match="LambdaTuning"):
        AmortisedTuner(res.model, {**cfg, "env_id": "vo_gym/VirtualObstacle-v0"})


@pytest.mark.extra("rl")
def test_vo_gym_evaluate_amortised_mode(tmp_path, capsys):
    run = tmp_path / "run"
    train(amortised_cfg(64), run)
    rc = main(
        [
            "evaluate",
            "--run",
            str(run),
            *"--configs 5 --static-configs 5 --resolution 0.01 --out".split(),
            str(tmp_path / "ev"),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "uniform random λ" in text and "amortised" in text
    assert (tmp_path / "ev" / "amortised.md").is_file() and (
        tmp_path / "ev" / "amortised_configs.csv"
    ).is_file()
    meta = json.loads((tmp_path / "ev" / "amortised.json").read_text())
    assert meta["n_configs"] == 5 and 0 <= meta["static_lambda"] <= 1


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=UserWarning, message=".*step.*radius.*")
        yield


def test_the_shipped_configurations_are_package_data_and_load_by_name():
    import importlib.resources

    names = [
        "LambdaTuning-v0",
        "VirtualObstacle-v0",
        "VirtualObstacle-v0-default-reward",
        "VirtualObstacle-v0-moving",
    ]
    assert [n for n in config_names() if n in names] == names
    for name in names:
        cfg = load_config(name)
        assert cfg["env_id"] in ("vo_gym/LambdaTuning-v0", "vo_gym/VirtualObstacle-v0")
        assert (importlib.resources.files("vo_gym.agents.rl") / "hyperparams" / f"{name}.yml").is_file()
    assert load_config("VirtualObstacle-v0-moving")["env_kwargs"]["scenario"] == "moving"
    # an env id selects its file; a path loads any file, with or without the .yml suffix
    assert load_config("vo_gym/VirtualObstacle-v0") == load_config("VirtualObstacle-v0")


def test_a_config_file_by_path_and_malformed_ones_name_the_file(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("algo: a2c\nenv_id: vo_gym/LambdaTuning-v0\n")
    cfg = load_config(f)
    assert cfg["algo"] == "a2c" and cfg["n_envs"] == DEFAULTS["n_envs"]
    g = tmp_path / "no_suffix"
    g.write_text("env_id: vo_gym/LambdaTuning-v0\n")
    assert load_config(g)["env_id"] == "vo_gym/LambdaTuning-v0"
    bad = tmp_path / "bad.yml"
    bad.write_text("algo: [ppo\nenv_id: x\n")
    with pytest.raises(ValueError, match=r"bad\.yml.*malformed YAML.*line \d+") as err:
        load_config(bad)
    assert "\n" not in str(err.value)
    bad.write_text("- a list\n")
    with pytest.raises(ValueError, match="must be a mapping"):
        load_config(bad)
    (tmp_path / "dir.yml").mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        load_config(tmp_path / "dir.yml")


def test_vo_gym_train_reports_a_malformed_config_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yml"
    bad.write_text("algo: {ppo\n")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.yml" in err and "malformed YAML" in err


@pytest.mark.parametrize(
    "missing, extra_name",
    [("yaml", "pyyaml"), ("stable_baselines3", "stable-baselines3")],
)
def test_train_and_evaluate_without_the_rl_extra_say_so_in_one_line(
    tmp_path, capsys, monkeypatch, missing, extra_name
):
    import importlib

    real = importlib.import_module

    def fake(name, *args, **kwargs):
        if name == missing or name.startswith(missing + "."):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", fake)
    assert main(["train", "--timesteps", "64", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and extra_name in err and "vo-gym[rl]" in err
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yml").write_text("algo: ppo\nenv_id: vo_gym/LambdaTuning-v0\n")
    (run / "policy.safetensors").write_bytes(b"")
    assert main(["evaluate", "--run", str(run), "--out", str(tmp_path / "ev")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "vo-gym[rl]" in err


@pytest.mark.extra("rl")
def test_no_resume_starts_afresh_and_keeps_the_old_run_aside(tmp_path):
    train(tiny_ppo(), tmp_path)
    res = train(tiny_ppo(total_timesteps=128), tmp_path, resume=False)
    assert load_run(tmp_path)[0].num_timesteps == 128
    assert res.resumed_from is None and res.num_timesteps == 128
    assert latest_checkpoint(tmp_path).name == "model_128_steps.zip"
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("checkpoints.replaced-")]
    assert len(kept) == 1 and (kept[0] / "model_256_steps.zip").is_file()


def _crafted_model_zip(path: Path, marker: Path) -> None:
    """An SB3-style model zip whose ``data`` entry unpickles into a call that creates ``marker``."""
    import base64
    import pickle
    import zipfile

    class Exploit:
        def __reduce__(self):
            return (Path.touch, (marker,))

    payload = base64.b64encode(pickle.dumps(Exploit())).decode()
    data = {"policy_class": {":type:": "<class 'type'>", ":serialized:": payload}}
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("data", json.dumps(data))
        zf.writestr("_stable_baselines3_version", "2.3.0")


@pytest.mark.extra("rl")
def test_a_crafted_model_zip_is_not_unpickled_by_evaluate(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yml").write_text("algo: ppo\nenv_id: vo_gym/LambdaTuning-v0\n")
    marker = tmp_path / "pwned"
    _crafted_model_zip(run / "model.zip", marker)
    # the crafted zip is real: SB3's loader, reached only with trust_pickle, runs its code
    with pytest.raises(Exception):  # noqa: B017  (SB3 fails after unpickling; the file is made by then)
        load_run(run, trust_pickle=True)
    assert marker.exists()
    marker.unlink()
    # vo-gym evaluate refuses it in one line and creates nothing
    assert main(["evaluate", "--run", str(run), "--out", str(tmp_path / "ev")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--trust-pickle" in err and "model.zip" in err
    assert not marker.exists() and not (tmp_path / "ev").exists()
    with pytest.raises(PickleRefused):
        AmortisedTuner.from_run(run)
    with pytest.raises(PickleRefused):
        load_run(run / "model.zip")
    assert not marker.exists()


@pytest.mark.extra("rl")
def test_a_run_with_a_policy_file_never_reads_its_model_zip(tmp_path, capsys):
    run = tmp_path / "run"
    train(amortised_cfg(64), run)
    marker = tmp_path / "pwned"
    _crafted_model_zip(run / "model.zip", marker)
    rc = main(
        [
            "evaluate",
            "--run",
            str(run),
            *"--configs 3 --static-configs 0 --resolution 0.05 --out".split(),
            str(tmp_path / "ev"),
        ]
    )
    assert rc == 0 and not marker.exists()


@pytest.mark.extra("rl")
def test_export_policy_writes_the_safe_file_of_an_old_run(tmp_path):
    run = tmp_path / "run"
    res = train(tiny_ppo(eval_freq=0, checkpoint_freq=0), run)
    (run / "policy.safetensors").unlink()
    with pytest.raises(PickleRefused):
        load_run(run)
    with pytest.raises(PickleRefused):
        export_policy(run)
    export_policy(run, trust_pickle=True)
    model, _ = load_run(run)
    obs = np.linspace(0, 1, 13, dtype=np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], res.model.predict(obs, deterministic=True)[0]
    )


@pytest.mark.extra("rl")
def test_a_damaged_or_mismatched_policy_file_is_one_line(tmp_path):
    run = tmp_path / "run"
    train(tiny_ppo(eval_freq=0, checkpoint_freq=0), run)
    cfg = yaml.safe_load((run / "config.yml").read_text())

    with pytest.raises(ValueError, match="does not fit"):
        load_policy(run / "policy.safetensors", {**cfg, "hyperparams": {"policy_kwargs": {"net_arch": [8]}}})
    with pytest.raises(ValueError, match="holds a 'ppo' policy"):
        load_policy(run / "policy.safetensors", {**cfg, "algo": "a2c", "hyperparams": {}})
    (run / "policy.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(ValueError, match="not a readable safetensors file"):
        load_run(run)
    (run / "config.yml").write_text("algo: ppo\n  env_id: : x\n")
    with pytest.raises(ValueError, match=r"config\.yml.*malformed YAML"):
        load_run(run)


def _zoo_hyperparams(algo, env_id):
    return yaml.safe_load(zoo_file(algo).read_text())[env_id]


def test_the_zoo_wrappers_log_the_wrapped_envs_return():
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.utils import get_wrapper_class
    from stable_baselines3.common.monitor import Monitor

    hp = _zoo_hyperparams("ppo", "vo_gym/VirtualObstacle-v0")
    wrap = get_wrapper_class(hp)
    # as the zoo builds it: its Monitor inside, then the file's wrappers
    env = wrap(Monitor(gym.make("vo_gym/VirtualObstacle-v0", scenario="random")))
    inner = env.env
    while not isinstance(inner, Monitor):
        inner = inner.env
    outcomes = set()
    for seed in range(6):
        env.reset(seed=seed)
        total, contacts = 0.0, 0
        while True:
            _, r, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))  # lambda = base 0.2
            total += r
            contacts += bool(info["collided"])
            if term or trunc:
                break
        assert info["lam"] == pytest.approx(0.2) and info["is_success"] == info["reached"]
        # the episode return the zoo logs is the wrapped env's: FitnessReward's (-F when reached)
        # and CollisionPenalty's 200 per contact, not the env's own reward that the inner Monitor sees
        assert info["episode"]["r"] == pytest.approx(total, abs=1e-4)
        assert total == pytest.approx(info["fitness_return"] - 200.0 * contacts, abs=1e-4)
        if info["reached"]:
            assert total == pytest.approx(-info["fitness"], abs=1e-4)
        assert inner.get_episode_rewards()[-1] != pytest.approx(total, abs=1e-3)
        outcomes.add(bool(info["reached"]))
    assert True in outcomes
    with pytest.raises(ValueError, match="no rl-zoo3 hyperparameter file"):
        zoo_file("dqn")


def test_rl_zoo3_trains_on_the_vo_gym_env_with_the_shipped_file(tmp_path, monkeypatch):
    pytest.importorskip("rl_zoo3")
    import sys

    from rl_zoo3.train import train as zoo_train

    argv = [
        *"rl_zoo3.train --algo ppo --env vo_gym/VirtualObstacle-v0 --gym-packages vo_gym --conf-file".split(),
        str(zoo_file("ppo")),
        *"-n 256 --eval-freq -1 --log-folder".split(),
        str(tmp_path),
        *"--seed 0 --hyperparams n_envs:1 n_steps:128 batch_size:64 n_epochs:1".split(),
    ]
    monkeypatch.setattr(sys, "argv", argv)
    zoo_train()
    runs = list((tmp_path / "ppo").iterdir())
    assert len(runs) == 1
    model_zip = runs[0] / "vo_gym-VirtualObstacle-v0.zip"
    assert model_zip.is_file()
    # the zoo records the hyperparameters it used (as tagged YAML, not read back here)
    saved = (runs[0] / "vo_gym-VirtualObstacle-v0" / "config.yml").read_text()
    assert "vo_gym.sim.wrappers.FitnessReward" in saved and "vo_gym.sim.wrappers.ResidualLambda" in saved


# -- the native LambdaTuning-v0 vector env in training -----------------------------------------------


def _native_amortised(steps=128, **changes):
    cfg = load_config("vo_gym/LambdaTuning-v0")
    cfg.update({"total_timesteps": steps, "eval_freq": 0, "checkpoint_freq": 0, **changes})
    cfg["hyperparams"] = {**cfg["hyperparams"], "learning_starts": 32}
    return cfg


@pytest.mark.extra("rl")
def test_the_shipped_amortised_config_trains_on_the_native_vector_env_with_one_update_per_env_step(tmp_path):
    cfg = load_config("vo_gym/LambdaTuning-v0")
    assert (cfg["vec_env"], cfg["n_envs"], cfg["hyperparams"]["train_freq"]) == ("native", 8, 1)
    assert cfg["hyperparams"]["gradient_steps"] == -1
    native = train(_native_amortised(), tmp_path / "native")
    one = _native_amortised(n_envs=1, vec_env="dummy")
    one["hyperparams"]["gradient_steps"] = 1
    single = train(one, tmp_path / "single")
    # the same number of gradient steps for the same env steps as one env with one update per step
    assert native.num_timesteps == single.num_timesteps == 128
    assert native.model._n_updates == single.model._n_updates == 128 - 32
    assert json.loads((tmp_path / "native" / "summary.json").read_text())[0]["n_envs"] == 8


@pytest.mark.extra("rl")
def test_the_native_adapter_steps_lambda_tuning_as_dummy_vec_env_of_single_envs():
    cfg = load_config("vo_gym/LambdaTuning-v0")
    a = make_vec(cfg, n_envs=4, seed=3, vec_env="native")
    b = make_vec(cfg, n_envs=4, seed=3, vec_env="dummy")
    try:
        np.testing.assert_array_equal(a.reset(), b.reset())
        rng = np.random.default_rng(0)
        for _ in range(6):
            actions = rng.uniform(-1, 1, size=(4, 1)).astype(np.float32)
            a.step_async(actions)
            b.step_async(actions)
            oa, ra, da, ia = a.step_wait()
            ob, rb, db, ib = b.step_wait()
            np.testing.assert_array_equal(oa, ob)  # the next episodes' configurations
            np.testing.assert_array_equal(ra, rb)
            assert da.all() and db.all()  # one-step episodes
            for x, y in zip(ia, ib):
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
                for k in ("fitness", "lam", "reached", "collided", "is_success", "diameter", "steps"):
                    assert x[k] == y[k], k
                assert x["episode"]["r"] == pytest.approx(y["episode"]["r"], abs=1e-5)
                assert x["TimeLimit.truncated"] is False
    finally:
        a.close()
        b.close()


@pytest.mark.extra("rl")
def test_a_native_lambda_tuning_run_loads_in_evaluate_and_the_amortised_tuner(paper_robot, tmp_path, capsys):
    run = tmp_path / "run"
    res = train(_native_amortised(eval_freq=64, n_eval_episodes=4, checkpoint_freq=64), run)
    ev = np.load(run / "eval" / "evaluations.npz")
    assert ev["timesteps"].tolist() == [64, 128] and ev["results"].shape == (2, 4)
    assert latest_checkpoint(run).name == "model_128_steps.zip"
    tuner = AmortisedTuner.from_run(run)
    robots = [paper_robot, RobotConfig(0.6, 0.2, 0.1)]
    obs = tuner.observations(robots)
    actions, _ = res.model.predict(obs, deterministic=True)
    np.testing.assert_allclose(tuner.predict(robots), (actions[:, 0].astype(np.float64) + 1) / 2, atol=1e-6)
    rc = main(["evaluate", "--run", str(run), "--configs", "3", "--static-configs", "3",
               "--resolution", "0.01", "--out", str(tmp_path / "ev")])  # fmt: skip
    assert rc == 0 and "amortised" in capsys.readouterr().out
    assert json.loads((tmp_path / "ev" / "amortised.json").read_text())["n_configs"] == 3


def test_vec_env_native_for_an_env_without_a_native_vector_env_is_one_line(tmp_path, capsys):
    cfg = {**load_config("vo_gym/LambdaTuning-v0"), "env_id": "Pendulum-v1", "env_kwargs": {}, "wrappers": []}
    with pytest.raises(ValueError, match="vec_env: native needs an env with a native vector env") as info:
        validate_config(cfg)
    assert "'Pendulum-v1'" in str(info.value) and "\n" not in str(info.value)

    with pytest.raises(ValueError, match="vec_env: native needs an env with a native vector env"):
        native_vec_env(2, env_id="Pendulum-v1")
    with pytest.raises(ValueError, match="vec_env: native needs a vector env in same-step autoreset mode"):
        native_vec_env(2, env_id="CartPole-v1")  # a vector env, but in next-step mode only
    path = tmp_path / "pendulum.yml"
    path.write_text(yaml.safe_dump({**cfg, "algo": "sac"}))
    rc = main(["train", "--config", str(path), "--out", str(tmp_path / "r"), "--timesteps", "64"])
    err = capsys.readouterr().err
    assert rc == 2 and "vec_env: native needs an env with a native vector env" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
