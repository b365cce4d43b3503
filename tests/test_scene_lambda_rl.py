"""Per-scene λ on ``vo_gym/SceneLambda-v0``: the shipped configurations, the tuner's batch prediction,
the grid, static λ and oracle, the statistics, the summary section and its tables, ``vo-gym tune
--amortised`` and its bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from vo_gym.agents.rl import per_scene  # noqa: E402
from vo_gym.agents.rl.config import apply_overrides, load_config, sb3_kwargs  # noqa: E402
from vo_gym.agents.rl.experiment import scene  # noqa: E402
from vo_gym.agents.rl.experiment.report import (  # noqa: E402
    SCENE_BEGIN,
    SCENE_END,
    scene_tables,
    write_scene_docs,
)
from vo_gym.agents.rl.experiment.runs import Experiment  # noqa: E402
from vo_gym.agents.rl.per_scene import SceneTuner  # noqa: E402
from vo_gym.agents.rl.policy_files import save_policy  # noqa: E402
from vo_gym.agents.rl.training import make_vec  # noqa: E402
from vo_gym.app.cli import main  # noqa: E402
from vo_gym.core.algorithm2 import algorithm2  # noqa: E402
from vo_gym.core.paper import DEFAULT_ROBOT  # noqa: E402
from vo_gym.sim.envs.scene_lambda import SceneBatch, SceneLambdaConfig, SceneLambdaEnv  # noqa: E402
from vo_gym.sim.wrappers import RescaleLambda  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = [scene.scene_config_name(k, a) for k in scene.SCENE_KINDS for a in scene.SCENE_ALGOS]


def _run(tmp_path, kind="random", algo="sac", seed=0):
    """A run directory of an untrained policy (its config.yml and policy.safetensors): what the tuner
    reads, without a training."""
    from vo_gym.agents.rl.config import algo_class

    cfg = apply_overrides(load_config(scene.scene_config_name(kind, algo)), [f"seed={seed}", "n_envs=2"])
    venv = make_vec(cfg, n_envs=1, seed=0, vec_env="native")
    cls = algo_class(algo)
    kwargs = sb3_kwargs(cls, algo, cfg["hyperparams"], venv.action_space)
    kwargs["buffer_size"] = 1
    model = cls(cfg["policy"], venv, seed=seed, device="cpu", **kwargs)
    out = tmp_path / f"{kind}-{algo}-{seed}"
    out.mkdir(parents=True)
    (out / "config.yml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    save_policy(model, out / "policy.safetensors", algo)
    return out, model, cfg


def test_the_shipped_configurations_load_and_share_each_kinds_scenes():
    for name in CONFIGS:
        cfg = load_config(name)
        assert cfg["env_id"] == "vo_gym/SceneLambda-v0" and cfg["wrappers"] == ["rescale_action"]
        assert cfg["hyperparams"]["gamma"] == 0.0 and cfg["vec_env"] == "native"
        assert cfg["hyperparams"]["buffer_size"] >= cfg["total_timesteps"]
    for kind in scene.SCENE_KINDS:
        sac, td3 = (load_config(scene.scene_config_name(kind, a)) for a in scene.SCENE_ALGOS)
        assert sac["env_kwargs"] == td3["env_kwargs"] and sac["total_timesteps"] == td3["total_timesteps"]
        assert (sac["algo"], td3["algo"]) == ("sac", "td3")
    assert load_config("SceneLambda-v0-barn")["env_kwargs"]["scenario"] == "barn-train"
    assert load_config("SceneLambda-v0-moving")["env_kwargs"]["scenario"] == "moving"


def test_action_noise_is_sb3s_gaussian_noise_of_the_sigma_and_bad_noise_is_refused():
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    space = RescaleLambda(SceneLambdaEnv()).action_space
    kw = sb3_kwargs(TD3, "td3", {"action_noise": {"normal": 0.2}}, space)
    noise = kw["action_noise"]
    assert isinstance(noise, NormalActionNoise)
    np.testing.assert_array_equal(noise._sigma, [0.2]) and np.testing.assert_array_equal(noise._mu, [0.0])
    ou = sb3_kwargs(TD3, "td3", {"action_noise": {"ornstein_uhlenbeck": 0.1}}, space)["action_noise"]
    assert isinstance(ou, OrnsteinUhlenbeckActionNoise)
    assert "action_noise" not in sb3_kwargs(TD3, "td3", {"action_noise": {"normal": 0.2}})  # checked only
    for bad, match in (
        ({"uniform": 0.1}, "not one of"),
        ({"normal": -1}, "sigma"),
        ({"normal": True}, "sigma"),
        (0.1, "action_noise"),
        ({"normal": 0.1, "ornstein_uhlenbeck": 0.1}, "action_noise"),
    ):
        with pytest.raises(ValueError, match=match) as err:
            sb3_kwargs(TD3, "td3", {"action_noise": bad}, space)
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("kind", ["random", "barn"])
def test_batch_prediction_is_one_forward_pass_equal_to_one_by_one(tmp_path, kind):
    run, model, cfg = _run(tmp_path, kind)
    tuner = SceneTuner.from_run(run)
    specs = ["paper-a3", "paper-a1", "barn:17"] if kind == "random" else ["barn:17", "barn:3", "barn:200"]
    batch = tuner.scenes(specs)
    lam = tuner.predict_batch(batch)
    assert lam.shape == (3,) and np.all((lam >= 0) & (lam <= 1))
    one = np.array([tuner.predict([s])[0] for s in specs])
    np.testing.assert_allclose(lam, one, rtol=0, atol=1e-6)
    # the policy's own deterministic actions on the env's observations, mapped [-1, 1] -> [0, 1]
    env = SceneLambdaEnv(**cfg["env_kwargs"])
    obs = np.stack([env.reset(options={"scenario": s})[0] for s in specs])
    np.testing.assert_array_equal(obs, batch.obs)
    act, _ = model.policy.predict(obs, deterministic=True)
    np.testing.assert_allclose(lam, np.clip((act[:, 0].astype(np.float64) + 1) / 2, 0, 1), atol=1e-6)
    # scene seeds: the env's scenes after reset(seed=k)
    seeds = [5, 6]
    sb = tuner.seed_scenes(seeds) if kind == "random" else None
    if sb is not None:
        want = np.stack([env.reset(seed=k)[0] for k in seeds])
        np.testing.assert_array_equal(sb.obs, want)
        np.testing.assert_allclose(
            tuner.predict_batch(sb), [tuner.predict_observations(w[None])[0] for w in want], atol=1e-6
        )


def test_the_tuners_bad_input_is_refused_in_one_line(tmp_path):
    run, model, cfg = _run(tmp_path)
    tuner = SceneTuner(model, cfg)
    cases = [
        (lambda: SceneTuner(None, cfg), "model"),
        (lambda: SceneTuner(model, {**cfg, "env_id": "vo_gym/LambdaTuning-v0"}), "SceneLambda-v0"),
        (lambda: tuner.predict([]), "at least one"),
        (lambda: tuner.predict("barn:17"), "list"),
        (lambda: tuner.predict(["nowhere"]), "scenario"),
        (lambda: tuner.predict_observations(np.zeros((2, 4))), "shape"),
        (lambda: tuner.predict_observations(np.full((1, 95), np.nan)), "finite"),
        (lambda: tuner.predict_batch("barn:17"), "SceneBatch"),
        (lambda: tuner.predict_batch(SceneBatch.from_seeds(SceneLambdaConfig(diameter=0.5), [0])), "robot"),
        (lambda: SceneTuner.from_run(tmp_path / "nowhere"), "config.yml"),
    ]
    for call, match in cases:
        with pytest.raises(ValueError, match=match) as err:
            call()
        assert "\n" not in str(err.value)


def test_grid_static_and_oracle_on_a_small_batch():
    cfg = SceneLambdaConfig()
    batch = SceneBatch.from_scenarios(cfg, ["paper-a3", "paper-a1"])
    grid, out = per_scene.grid_outcomes(batch, 0.05)
    assert grid.size == 21 and out.score.shape == (2, 21)
    # the env's grid on the paper's scenario A3 is the paper's Algorithm 2: the same optimum, 0.46 at 0.01
    g, o3 = per_scene.grid_outcomes(SceneBatch.from_scenarios(cfg, ["paper-a3"]), 0.01)
    assert g[per_scene.oracle(o3)[0]] == pytest.approx(algorithm2(DEFAULT_ROBOT, resolution=0.01).lam)
    k, mean = per_scene.best_static(grid, out)
    np.testing.assert_array_equal(mean, out.score.mean(axis=0))
    assert k == int(np.argmin(mean))
    best = per_scene.oracle(out)
    assert np.all(out.score[[0, 1], best] <= out.score.min(axis=1))
    rec = per_scene.outcome_record(out, best)
    assert rec["lam"] == [round(float(grid[b]), 6) for b in best]
    np.testing.assert_array_equal(rec["score"], out.score.min(axis=1))
    # a chunked grid (rows beyond MAX_ROWS) gives the same outcome
    small = type("C", (SceneLambdaConfig,), {"MAX_ROWS": 21})()
    _, chunked = per_scene.grid_outcomes(SceneBatch.from_scenarios(small, ["paper-a3", "paper-a1"]), 0.05)
    np.testing.assert_array_equal(chunked.score, out.score)


def _rec(score, success, collided, fitness, lam=0.3):
    return {
        "lam": [lam] * len(score), "score": score, "success": success, "collided": collided,
        "reached": [s or c for s, c in zip(success, collided)], "fitness": fitness,
    }  # fmt: skip


def test_compare_on_hand_made_records():
    static = _rec([1.0, 1500.0, 2.0], [True, False, True], [False, True, False], [1.0, 3.0, 2.0], 0.2)
    best = _rec([0.5, 1.0, 1.0], [True] * 3, [False] * 3, [0.5, 1.0, 1.0])
    a = _rec([0.8, 1.0, 1200.0], [True, True, False], [False, False, False], [0.8, 1.0, None])
    b = _rec([0.6, 1100.0, 1.5], [True, False, True], [False, True, False], [0.6, 4.0, 1.5])
    out = per_scene.compare([a, b], static, best, n_boot=200)
    assert out["runs"] == 2 and out["scenes"] == 3
    assert out["success"]["mean"] == pytest.approx(4 / 6) and out["collision"]["mean"] == pytest.approx(1 / 6)
    # both succeed: a on scenes 0 (0.8 vs 1.0); b on 0 (0.6 vs 1.0) and 2 (1.5 vs 2.0)
    assert out["both_succeed"] == 3
    assert out["vs_static_F"]["mean"] == pytest.approx((-0.2 - 0.4 - 0.5) / 3)
    assert out["mean_F_both"] == pytest.approx((0.8 + 0.6 + 1.5) / 3)
    assert out["static_mean_F_both"] == pytest.approx((1.0 + 1.0 + 2.0) / 3)
    assert out["lower_F_than_static"] == 3 and out["higher_F_than_static"] == 0
    d = np.array([[0.8 - 1, 1 - 1500, 1200 - 2], [0.6 - 1, 1100 - 1500, 1.5 - 2]])
    assert out["vs_static_score"]["mean"] == pytest.approx(d.mean())
    assert out["regret"]["mean"] == pytest.approx(np.mean([[0.3, 0.0, 1199.0], [0.1, 1099.0, 0.5]]))
    assert out["vs_static_collision"]["mean"] == pytest.approx((0 - 1 / 3 + 0) / 2)
    for key in ("success", "collision", "mean_score", "regret", "vs_static_score"):
        assert out[key]["lo"] <= out[key]["mean"] <= out[key]["hi"]
    assert per_scene.scene_metrics(a) == {
        "scenes": 3, "success": pytest.approx(2 / 3), "collision": 0.0, "mean_F_success": pytest.approx(0.9),
        "mean_score": pytest.approx((0.8 + 1 + 1200) / 3), "mean_lambda": pytest.approx(0.3),
    }  # fmt: skip
    with pytest.raises(ValueError, match="same scenes"):
        per_scene.compare([_rec([1.0], [True], [False], [1.0])], static, best)
    with pytest.raises(ValueError, match="at least one"):
        per_scene.compare([], static, best)


def _verdicts():
    f = scene._verdict
    ci = lambda m, lo, hi: {"mean": m, "lo": lo, "hi": hi}  # noqa: E731
    assert f({"vs_static_score": ci(-5, -9, -1), "vs_static_collision": ci(0, -0.1, 0.1)}, {}) == "beats"
    assert f({"vs_static_score": ci(-5, -9, -1), "vs_static_collision": ci(0.1, -0.1, 0.3)}, {}) != "beats"
    assert f({"vs_static_score": ci(5, 1, 9), "vs_static_collision": ci(0, 0, 0)}, {}) == "worse"
    assert f({"vs_static_score": ci(-1, -3, 2), "vs_static_collision": ci(0, -0.1, 0.1)}, {}) == (
        "no clear difference"
    )


def test_the_verdict_rule():
    _verdicts()


def test_the_scene_evaluation_gives_each_kinds_runs_that_kinds_held_out_scenes(tmp_path):
    exp = Experiment(root=tmp_path / "exp", train_seeds=(0,), n_test=3, static_seeds=3, n_boot=20,
                     overrides=("total_timesteps=1",))  # fmt: skip
    for kind in ("random", "moving"):
        run, _, _ = _run(tmp_path, kind, "sac", 0)
        dest = scene.scene_run_dir(exp, kind, "sac", 0)
        dest.parent.mkdir(parents=True, exist_ok=True)
        run.rename(dest)
    recs = scene.evaluate_scene_runs(scene.SceneRuns(exp, ["random", "moving"], ["sac"]), log=lambda *_: None)
    assert [r["kind"] for r in recs] == ["random", "moving"]
    for rec in recs:
        held, what = scene.held_out_scenes(exp, rec["kind"])
        lam = SceneTuner.from_run(scene.scene_run_dir(exp, rec["kind"], "sac", 0)).predict_batch(held)
        assert rec["held_out"] == what
        np.testing.assert_allclose(rec["lam"], np.round(lam, 6))
        out = per_scene.outcome_record(held.evaluate(lam))
        assert {k: rec[k] for k in out} == out


def test_the_experiment_steps_write_the_section_and_its_tables(tmp_path, capsys):
    root = tmp_path / "exp"
    exp = Experiment(root=root, train_seeds=(0, 1), n_test=4, static_seeds=3, n_boot=50,
                     overrides=("total_timesteps=1",))  # fmt: skip
    for seed in exp.train_seeds:
        run, _, _ = _run(tmp_path, "random", "sac", seed)
        dest = scene.scene_run_dir(exp, "random", "sac", seed)
        dest.parent.mkdir(parents=True, exist_ok=True)
        run.rename(dest)
    runs = scene.SceneRuns(exp, "random", ["sac"])
    st = scene.measure_scene_static(exp, "random", log=lambda *_: None)
    train = SceneBatch.from_seeds(SceneLambdaConfig(), [0, 1, 2])
    grid, res = per_scene.grid_outcomes(train, 0.01)
    assert st["lambda"] == pytest.approx(grid[int(np.argmin(res.score.mean(axis=0)))])
    assert st["held_out"] == "scene seeds 1000000..1000003" and len(st["oracle"]["score"]) == 4
    recs = scene.evaluate_scene_runs(runs, log=lambda *_: None)
    assert "scene evaluations" not in capsys.readouterr().err
    again = scene.evaluate_scene_runs(runs, log=lambda *_: None, progress=True)
    assert len(recs) == 2 and again == []  # (the second: every run's evaluation cached)
    err = capsys.readouterr().err
    assert "scene evaluations: 100%" in err and "2/2" in err
    tuner = SceneTuner.from_run(scene.scene_run_dir(exp, "random", "sac", 0))
    lam = tuner.predict_batch(SceneBatch.from_seeds(SceneLambdaConfig(), exp.test_seeds))
    np.testing.assert_allclose(recs[0]["lam"], np.round(lam, 6))
    section = scene.scene_summary(runs)
    (kind,) = section["kinds"]
    assert kind["static"]["lambda"] == st["lambda"] and kind["methods"][0]["runs"] == 2
    # the section goes into the summary beside the others; a second write needs overwrite
    out = tmp_path / "rl-summary.json"
    out.write_text(json.dumps({"methods": [], "static": [], "other": 1}))
    scene.write_scene_summary(section, out)
    data = json.loads(out.read_text())
    assert data["other"] == 1 and data["per_scene_lambda"]["kinds"][0]["kind"] == "random"
    with pytest.raises(ValueError, match="overwrite"):
        scene.write_scene_summary(section, out)
    scene.write_scene_summary(section, out, overwrite=True)
    text = scene_tables(section)
    assert f"best static λ = {st['lambda']:.2f}" in text and "SAC (2 seeds)" in text
    assert kind["methods"][0]["normalize_reward"] is True
    assert kind["methods"][0]["timesteps"] == load_config("SceneLambda-v0")["total_timesteps"]  # as trained
    both = scene_tables({**section, "earlier": {"root": "runs/old", **section}})
    assert both.startswith(text) and "#### Earlier runs (normalize_reward: true;" in both
    assert "##### random: 4 held-out scenes" in both and both.count("training seeds [0, 1]") == 1
    doc = tmp_path / "rl.md"
    doc.write_text(f"head\n{SCENE_BEGIN}\nold\n{SCENE_END}\ntail\n")
    write_scene_docs(section, doc)
    assert doc.read_text() == f"head\n{SCENE_BEGIN}\n{text}\n{SCENE_END}\ntail\n"
    (tmp_path / "bare.md").write_text("no markers\n")
    with pytest.raises(ValueError, match="no block"):
        write_scene_docs(section, tmp_path / "bare.md")
    with pytest.raises(ValueError, match="scene kind"):
        scene.check_kind("forest")


def test_scene_runs_are_kinds_by_algorithms_by_seeds_checked_when_made(tmp_path):
    exp = Experiment(root=tmp_path, train_seeds=(0, 7))
    runs = scene.SceneRuns(exp, ["moving", "random"], "td3")
    assert (runs.kinds, runs.algos, len(runs)) == (("moving", "random"), ("td3",), 4)
    assert list(runs) == [
        ("moving", "td3", 0),
        ("moving", "td3", 7),
        ("random", "td3", 0),
        ("random", "td3", 7),
    ]
    every = scene.SceneRuns(exp, None, [])
    assert (every.kinds, every.algos) == (scene.SCENE_KINDS, scene.SCENE_ALGOS) and len(every) == 12
    other = Experiment(root=tmp_path / "earlier", train_seeds=(3,))
    assert list(runs.of(other)) == [("moving", "td3", 3), ("random", "td3", 3)] and runs.exp is exp
    for kinds, algos, words in [
        (["random", "forest"], None, "scene kind 'forest' is not one of ['random', 'moving', 'barn']"),
        (None, ["sac", "ppo"], "algorithm 'ppo' is not one of ['sac', 'td3'] for the per-scene runs"),
    ]:
        with pytest.raises(ValueError) as err:
            scene.SceneRuns(exp, kinds, algos)
        assert str(err.value) == words


def test_tune_amortised_prints_the_runs_lambda_beside_the_grids(tmp_path, capsys):
    run, _, _ = _run(tmp_path)
    assert main(["tune", "--amortised", str(run), "--scenario", "paper-a3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    tuner = SceneTuner.from_run(run)
    assert out["lambda"] == pytest.approx(tuner.predict(["paper-a3"])[0], abs=1e-6)
    assert out["grid_lambda"] == pytest.approx(0.46) and out["grid_points"] == 101  # the paper's optimum
    assert out["regret"] == pytest.approx(out["score"] - out["grid_score"]) and out["regret"] >= 0
    barn, _, _ = _run(tmp_path, "barn")
    assert main(["tune", "--amortised", str(barn), "--scenario", "barn:17"]) == 0
    text = capsys.readouterr().out
    assert "scenario   barn:17" in text and "lambda*" in text and "diameter 0.43 m" in text
    # a scenario file
    f = tmp_path / "s.json"
    f.write_text(
        json.dumps(
            {
                "name": "mine",
                "start": [0, 0],
                "goal": [4, 0],
                "obstacles": [{"center": [2, 0.1], "radius": 0.4}],
            }
        )
    )
    assert main(["tune", "--amortised", str(run), "--scenario", str(f), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"] == "mine"


@pytest.mark.parametrize(
    "extra, match",
    [
        ([], "exactly one --scenario"),
        (["--scenario", "paper-a3", "--scenario", "paper-a1"], "exactly one --scenario"),
        (["--scenario", "barn-test"], "one scene"),
        (["--scenario", "random"], "one scene"),
        (["--scenario", "paper-a3", "--method", "tpe"], "--method"),
        (["--scenario", "paper-a3", "--random", "3"], "--random"),
        (["--scenario", "paper-a3", "--diameter", "0.5"], "run's robot"),
        (["--scenario", "paper-a3", "--resolution", "0"], "resolution"),
        (["--scenario", "nowhere"], "scenario"),
    ],
)
def test_tune_amortised_bad_input_is_one_line(tmp_path, capsys, extra, match):
    run, _, _ = _run(tmp_path)
    assert main(["tune", "--amortised", str(run), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err.startswith("vo-gym tune: error:") and match in err and "\n" not in err and "Traceback" not in err
    )


def test_tune_amortised_refuses_other_runs_and_tune_needs_a_robot_without_it(tmp_path, capsys):
    for run, match in ((tmp_path / "nowhere", "config.yml"),
                       (ROOT / "docs/results/models/LambdaTuning-v0-sac", "SceneLambda-v0")):  # fmt: skip
        assert main(["tune", "--amortised", str(run), "--scenario", "paper-a3"]) == 2
        err = capsys.readouterr().err
        assert match in err and err.count("\n") == 1
    assert main(["tune", "--scenario", "paper-a3"]) == 2
    assert "the holonomic robot needs --diameter, --margin, --step" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("algo", scene.SCENE_ALGOS)
def test_a_tiny_training_gives_a_run_the_tuner_reads(tmp_path, algo):
    from vo_gym.agents.rl.training import train

    cfg = apply_overrides(
        load_config(scene.scene_config_name("random", algo)),
        ["n_envs=8", "total_timesteps=256", "eval_freq=0", "checkpoint_freq=128",
         "hyperparams.learning_starts=64", "hyperparams.gradient_steps=2"],
    )  # fmt: skip
    r = train(cfg, tmp_path / "run")
    assert r.num_timesteps == 256
    tuner = SceneTuner.from_run(tmp_path / "run")
    lam = tuner.predict(["paper-a3", "barn:17"])
    assert lam.shape == (2,) and np.all((lam >= 0) & (lam <= 1))


def test_the_summary_step_keeps_the_per_scene_section(tmp_path):
    from vo_gym.agents.rl.experiment.steps import _kept_section

    out = tmp_path / "rl-summary.json"
    assert _kept_section(out) is None
    out.write_text(json.dumps({"methods": [], "static": [], "per_scene_lambda": {"kinds": []}}))
    assert _kept_section(out) == {"kinds": []}
    out.write_text("not json")
    assert _kept_section(out) is None
