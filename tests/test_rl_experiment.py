"""Learned designs over training seeds (vo_gym.agents.rl.experiment): seeds, aggregation, summary, docs."""

import json
import warnings

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vo_gym.agents.rl import experiment as ex  # noqa: E402
from vo_gym.agents.stats import iqm  # noqa: E402
from vo_gym.app.cli import main
from vo_gym.app.commands import rl_experiment


def _ep(seed, fitness=None, collided=False, lam=0.2, min_safe=0.1):
    return {
        "seed": seed,
        "reached": fitness is not None,
        "collided": collided,
        "fitness": fitness,
        "min_safe": min_safe,
        "length_ratio": 1.0,
        "steps": 10,
        "mean_lambda": lam,
    }


def _fake_experiment(tmp_path):
    """Two training seeds of ppo-residual on 4 held-out and 2 validation seeds, with known outcomes."""
    exp = ex.Experiment(
        root=tmp_path / "exp", train_seeds=(0, 1000), n_valid=2, n_test=4, static_seeds=2, n_boot=500
    )
    test, valid = exp.test_seeds, exp.valid_seeds
    static_test = [_ep(test[0], 1.0), _ep(test[1], 2.0), _ep(test[2]), _ep(test[3], 1.0, min_safe=-0.1)]
    static_valid = [_ep(valid[0], 1.0), _ep(valid[1], 1.0)]
    runs = {
        0: [_ep(test[0], 0.5, lam=0.3), _ep(test[1], 2.5), _ep(test[2], 1.0), _ep(test[3], collided=True)],
        1000: [_ep(test[0], 0.5), _ep(test[1], 1.0), _ep(test[2]), _ep(test[3], 2.0)],
    }
    static = {
        "key": {},
        "scenario": "random",
        "harness": {
            "lambda": 0.24,
            "train_success": 0.8,
            "train_collision": 0.05,
            "train_score": 1.0,
            "test": static_test,
            "valid": static_valid,
        },
        "env_grid": {"lambda": 0.2, "grid": [], "test": static_test, "valid": static_valid},
    }
    exp.root.mkdir(parents=True)
    (exp.root / "static-random.json").write_text(json.dumps(static))
    for seed, eps in runs.items():
        d = ex.run_dir(exp, "ppo-residual", "random", seed)
        d.mkdir(parents=True)
        (d / "eval-test.json").write_text(json.dumps({"seeds": test, "episodes": eps, "num_timesteps": 8}))
        vv = [_ep(valid[0], 0.5), _ep(valid[1], 0.9)]
        (d / "eval-valid.json").write_text(json.dumps({"seeds": valid, "episodes": vv, "num_timesteps": 8}))
        (d / "summary.json").write_text(
            json.dumps(
                [
                    {"started_at_step": 0, "num_timesteps": 500, "wall_time_s": 1.0},
                    {"started_at_step": 500, "num_timesteps": 1000, "wall_time_s": 1.5},
                ]
            )
        )
    return exp, runs


def test_the_summary_has_the_documented_keys_and_hand_checked_numbers(tmp_path):
    exp, runs = _fake_experiment(tmp_path)
    s = ex.build_summary(exp, ["ppo-residual"])
    ex.check_summary(s)
    assert [st["scenario"] for st in s["static"]] == ["random"]
    st = s["static"][0]
    assert (st["lambda"], st["success"], st["collision"]) == (0.2, 0.75, 0.0)
    assert st["mean_F"] == pytest.approx(4.0 / 3)
    assert st["iqm_F"] == pytest.approx(1.5)  # sorted 1, 1, 2, 1000: the middle two
    assert s["static_harness"][0]["lambda"] == 0.24
    (m,) = s["methods"]
    assert (m["name"], m["scenario"], m["vec_env"]) == ("ppo-residual", "random", "native")
    s0, s1 = m["seeds"]
    assert s0["seed"] == 0 and s1["seed"] == 1000
    assert (s0["success"], s0["collision"], s0["timeout"]) == (0.75, 0.25, 0.0)
    assert s0["mean_F"] == pytest.approx(4.0 / 3) and s1["mean_F"] == pytest.approx(3.5 / 3)
    # seed 0: pairs on seeds 0 and 1 (static missed 2, the run collided on 3): -0.5 and +0.5
    assert s0["vs_env_grid"]["pairs"] == 2 and s0["vs_env_grid"]["mean"] == pytest.approx(0.0)
    assert (s0["vs_env_grid"]["learned_lower"], s0["vs_env_grid"]["learned_higher"]) == (1, 1)
    # seed 1000: -0.5, -1.0, +1.0 on seeds 0, 1, 3
    assert s1["vs_env_grid"]["mean"] == pytest.approx(-0.5 / 3)
    # 2.5 s for 1000 steps: 2500 s per million
    assert s0["s_per_million_steps"] == 2500.0 and m["s_per_million_steps"] == 2500.0
    assert s0["valid"]["vs_env_grid"]["mean"] == pytest.approx(-0.3)  # (-0.5 - 0.1) / 2
    a = m["aggregate"]
    # all five pairs pooled: (-0.5 + 0.5 - 0.5 - 1.0 + 1.0) / 5
    assert a["vs_env_grid"]["pairs"] == 5 and a["vs_env_grid"]["mean"] == pytest.approx(-0.1)
    assert a["vs_env_grid"]["lo"] <= -0.1 <= a["vs_env_grid"]["hi"]
    scores = [[0.5, 2.5, 1.0, 1000.0], [0.5, 1.0, 1000.0, 2.0]]
    assert a["iqm_F"]["value"] == pytest.approx(iqm(scores))
    assert a["success"]["value"] == 0.75 and a["collision"]["value"] == 0.125
    assert a["mean_F_over_seeds"] == pytest.approx((4.0 / 3 + 3.5 / 3) / 2)
    assert s["chosen_design"]["random"] == "ppo-residual"
    json.dumps(s)  # JSON-able as it stands
    # another budget's methods are appended, with the design its validation seeds choose
    both = ex.merge_summaries(s, {**s, "settings": {**s["settings"], "timesteps": 10**6}})
    ex.check_summary(both)
    assert len(both["methods"]) == 2 and both["chosen_design"] == {
        "random": "ppo-residual",
        "random@1000000": "ppo-residual",
    }
    assert "Design chosen on the validation seeds (random scenarios, 1000000 steps)" in ex.summary_tables(
        both
    )


def test_check_summary_refuses_missing_keys():
    good = {
        "methods": [
            {
                "name": "a",
                "scenario": "random",
                "seeds": [{"seed": 0, "success": 1, "collision": 0, "mean_F": 0.1}],
            }
        ],
        "static": [{"scenario": "random", "lambda": 0.2, "success": 1, "collision": 0, "mean_F": 0.1}],
    }
    ex.check_summary(good)
    for bad, match in (
        ({"methods": []}, "methods' and 'static"),
        ({**good, "methods": [{"name": "a", "scenario": "random"}]}, "seeds"),
        ({**good, "methods": [{"name": "a", "scenario": "r", "seeds": [{"seed": 0}]}]}, "success"),
        ({**good, "static": [{"scenario": "random"}]}, "lambda"),
        ({**good, "static": good["static"] * 2}, "one entry per scenario kind"),
    ):
        with pytest.raises(ValueError, match=match):
            ex.check_summary(bad)


def test_a_design_is_chosen_on_validation_seeds_among_those_no_less_safe_than_the_static_lambda():
    def m(name, diff, col):
        return {"name": name, "valid_aggregate": {"vs_env_grid": {"mean": diff}, "collision": {"value": col}}}

    assert ex.choose_design([m("a", -0.2, 0.05), m("b", -0.1, 0.02), m("c", 0.3, 0.01)], 0.03) == "b"
    # none as safe as the static λ: the safest
    assert ex.choose_design([m("a", -0.2, 0.05), m("b", -0.1, 0.04)], 0.03) == "b"
    assert ex.choose_design([], 0.03) is None


def test_the_docs_block_is_replaced_from_the_summary(tmp_path):
    exp, _ = _fake_experiment(tmp_path)
    s = ex.build_summary(exp, ["ppo-residual"])
    doc = tmp_path / "rl.md"
    doc.write_text(f"intro\n{ex.BEGIN}\nold table\n{ex.END}\noutro\n")
    ex.write_docs(s, doc)
    text = doc.read_text()
    assert text.startswith("intro\n") and text.endswith(f"{ex.END}\noutro\n") and "old table" not in text
    assert "| ppo-residual | random | 500k | 0 | 75.0% | 25.0% |" in text
    assert "| random | env grid | 0.20 | 75.0% | 0.0% | 1.333 |" in text
    ex.write_docs(s, doc)  # idempotent
    assert doc.read_text() == text
    doc.write_text("no markers\n")
    with pytest.raises(ValueError, match="no block"):
        ex.write_docs(s, doc)


def test_validation_and_held_out_seeds_may_not_meet_training_seeds(tmp_path):
    exp = ex.Experiment(root=tmp_path, train_seeds=(0,), n_valid=5, valid_seed0=10_000)
    cfg = ex.run_config(exp, "ppo-residual", "random", 0)
    with pytest.raises(ValueError, match="validation seed 10000 is also the evaluation callback"):
        ex.check_seed_sets(exp, [cfg])
    exp = ex.Experiment(root=tmp_path, train_seeds=(500_000,))
    with pytest.raises(ValueError, match="validation seed 500000 is also training seed 500000"):
        ex.check_seed_sets(exp, [ex.run_config(exp, "ppo-residual", "random", 500_000)])
    exp = ex.Experiment(root=tmp_path, n_valid=10, valid_seed0=999_995)
    with pytest.raises(ValueError, match="overlap"):
        ex.check_seed_sets(exp, [])
    ex.check_seed_sets(ex.Experiment(root=tmp_path), [cfg])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"train_seeds": ()}, "train_seeds"),
        ({"train_seeds": (1, 1)}, "distinct"),
        ({"timesteps": 0}, "timesteps"),
        ({"n_test": -1}, "n_test"),
    ],
)
def test_bad_experiment_settings_are_refused(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ex.Experiment(root=tmp_path, **kwargs)


def test_unknown_designs_and_scenarios_are_refused(tmp_path):
    exp = ex.Experiment(root=tmp_path)
    with pytest.raises(ValueError, match="design 'sac' is not one of"):
        ex.run_dir(exp, "sac", "random", 0)
    with pytest.raises(ValueError, match="scenario 'maze' is not one of"):
        ex.run_config(exp, "ppo-residual", "maze", 0)
    cfg = ex.run_config(exp, "ppo-framestack", "moving", 1000)
    assert cfg["env_kwargs"]["scenario"] == "moving" and cfg["seed"] == 1000
    assert {"frame_stack": {"n": 4}} in cfg["wrappers"]


def _complete(run, cfg, steps=None):
    """A policy file in ``run`` recording ``steps`` (default the budget of ``cfg``): what
    :func:`~vo_gym.agents.rl.experiment.runs.is_complete` reads."""
    import torch
    from safetensors.torch import save_file

    run.mkdir(parents=True)
    save_file(
        {"w": torch.zeros(1)},
        str(run / "policy.safetensors"),
        {"num_timesteps": str(steps or cfg["total_timesteps"])},
    )


@pytest.mark.extra("rl")  # safetensors
def test_complete_runs_are_skipped_and_logged_without_a_training(tmp_path):
    from vo_gym.agents.rl.experiment import scene

    exp = ex.Experiment(root=tmp_path, train_seeds=(0, 1000))
    for seed in exp.train_seeds:
        _complete(
            ex.run_dir(exp, "ppo-residual", "random", seed),
            ex.run_config(exp, "ppo-residual", "random", seed),
        )
        _complete(
            scene.scene_run_dir(exp, "random", "td3", seed),
            scene.scene_run_config(exp, "random", "td3", seed),
        )
        _complete(ex.amortised_dir(exp, seed), ex.amortised_config(exp, seed))
    logs = []
    assert ex.train_runs(exp, ["ppo-residual"], "random", log=logs.append) == []
    assert scene.train_scene_runs(scene.SceneRuns(exp, ["random"], ["td3"]), log=logs.append) == []
    assert ex.train_amortised(exp, log=logs.append) == []
    runs = [ex.run_dir(exp, "ppo-residual", "random", s) for s in exp.train_seeds]
    runs += [scene.scene_run_dir(exp, "random", "td3", s) for s in exp.train_seeds]
    runs += [ex.amortised_dir(exp, s) for s in exp.train_seeds]
    assert logs == [f"{r}: complete, skipped" for r in runs]


def test_the_amortised_runs_refuse_a_collision_blind_configuration_before_anything(tmp_path, monkeypatch):
    shipped = ex.amortised_config

    def blind(exp, seed, timesteps=None):
        cfg = shipped(exp, seed, timesteps)
        cfg["env_kwargs"] = {**cfg["env_kwargs"], "collision_blind": seed == 1000}
        return cfg

    monkeypatch.setattr(ex.runs, "amortised_config", blind)
    logs = []
    exp = ex.Experiment(root=tmp_path, train_seeds=(0, 1000))
    with pytest.raises(ValueError, match="collision_blind must be false"):
        ex.train_amortised(exp, log=logs.append)
    assert logs == [] and not any(tmp_path.iterdir())


@pytest.mark.extra("rl")  # safetensors
def test_the_pending_jobs_are_the_runs_short_of_their_budget(tmp_path):
    from vo_gym.agents.rl.experiment.runs import _pending

    exp = ex.Experiment(root=tmp_path, train_seeds=(0, 1000, 2000))
    runs = [
        (ex.run_config(exp, "ppo-residual", "random", s), ex.run_dir(exp, "ppo-residual", "random", s))
        for s in exp.train_seeds
    ]
    _complete(runs[1][1], runs[1][0])
    _complete(runs[2][1], runs[2][0], steps=64)  # a policy of a smaller budget: resumed, not skipped
    logs = []
    assert _pending(runs, logs.append) == [(runs[0][0], str(runs[0][1])), (runs[2][0], str(runs[2][1]))]
    assert logs == [f"{runs[1][1]}: complete, skipped"]


TINY = (
    "n_envs=2",
    "hyperparams.n_steps=64",
    "hyperparams.batch_size=64",
    "hyperparams.n_epochs=1",
    "eval_freq=0",
    "checkpoint_freq=128",
    "env_kwargs.n_obstacles=4",
)


@pytest.mark.slow
@pytest.mark.integration
def test_a_tiny_experiment_trains_two_seeds_in_parallel_resumes_and_writes_the_summary(tmp_path):
    exp = ex.Experiment(
        root=tmp_path / "exp",
        train_seeds=(0, 1000),
        timesteps=256,
        n_valid=3,
        n_test=3,
        static_seeds=3,
        overrides=TINY,
        n_boot=200,
    )
    logs = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        done = ex.train_runs(exp, ["ppo-residual"], "random", workers=2, log=logs.append)
    assert sorted(r["steps"] for r in done) == [256, 256]
    # complete runs are skipped; a larger budget resumes each from its last checkpoint
    assert ex.train_runs(exp, ["ppo-residual"], "random", log=logs.append) == []
    exp.timesteps = 384
    done = ex.train_runs(exp, ["ppo-residual"], "random", workers=1, log=logs.append)
    assert [r["steps"] for r in done] == [384, 384]
    sessions = json.loads((ex.run_dir(exp, "ppo-residual", "random", 0) / "summary.json").read_text())
    assert [s["started_at_step"] for s in sessions] == [0, 256]
    assert sessions[1]["resumed_from"].endswith("model_256_steps.zip")
    ex.evaluate_runs(exp, ["ppo-residual"], "random", workers=1)
    st = ex.measure_static(exp, "random", log=logs.append)
    assert 0 <= st["harness"]["lambda"] <= 1 and len(st["env_grid"]["test"]) == 3
    s = ex.build_summary(exp, ["ppo-residual"])
    ex.check_summary(s)
    (m,) = s["methods"]
    assert [x["seed"] for x in m["seeds"]] == [0, 1000]
    assert all(x["train_steps"] == 384 and x["sessions"] == 2 for x in m["seeds"])
    rec = json.loads((ex.run_dir(exp, "ppo-residual", "random", 0) / "eval-test.json").read_text())
    assert rec["seeds"] == exp.test_seeds and rec["num_timesteps"] == 384
    # the evaluation is cached: a second call reads the file
    before = rec["wall_time_s"]
    ex.evaluate_runs(exp, ["ppo-residual"], "random", workers=1)
    again = json.loads((ex.run_dir(exp, "ppo-residual", "random", 0) / "eval-test.json").read_text())
    assert again["wall_time_s"] == before
    files = ex.copy_episodes(exp, tmp_path / "eps", ["ppo-residual"])
    assert {f.name for f in files} >= {
        "ppo-residual-random-384-seed0-test.csv",
        "static-env_grid-random-test.csv",
    }
    assert np.isfinite(m["aggregate"]["iqm_F"]["value"])


def test_the_amortised_regret_is_aggregated_per_seed_and_across_seeds(tmp_path):
    exp = ex.Experiment(root=tmp_path, train_seeds=(0, 1), n_boot=300)
    regrets = {0: [0.0, 1.0, 2.0, 3.0], 1: [1.0, 1.0, 1.0, 5.0]}
    for seed, rs in regrets.items():
        d = ex.amortised_dir(exp, seed)
        d.mkdir(parents=True)
        rows = [
            {
                "regret_fitness[amortised]": r,
                "regret_lam[amortised]": 0.1 * r,
                "success[amortised]": float(r < 5),
            }
            for r in rs
        ]
        (d / "eval-amortised.json").write_text(json.dumps({"configs": rows, "info": {"static_lambda": 0.9}}))
    a = ex.amortised_entry(exp)
    s0, s1 = a["seeds"]
    assert s0["amortised"]["mean_regret_F"] == 1.5 and s0["amortised"]["median_regret_F"] == 1.5
    assert s1["amortised"]["iqm_regret_F"] == 1.0 and s1["amortised"]["success"] == 0.75
    assert s0["amortised"]["mean_regret_lam"] == pytest.approx(0.15)
    agg = a["aggregate"]["amortised"]
    assert agg["mean_regret_F"]["value"] == pytest.approx(14.0 / 8)
    assert agg["iqm_regret_F"]["value"] == pytest.approx(1.25)  # sorted 0 1 [1 1 1 2] 3 5: the middle four
    assert agg["success"]["value"] == 0.875
    assert agg["mean_regret_F"]["lo"] <= 1.75 <= agg["mean_regret_F"]["hi"]
    text = ex.summary_tables({"methods": [], "static": [], "amortised": a})
    assert "| amortised | 0 | 100.0% | 1.500 |" in text
    assert "amortised" in a["aggregate"] and "amortised_minus_static_F" not in a  # no static baseline here


def test_the_command_reports_bad_arguments_in_one_line(tmp_path, capsys):
    assert main(["rl-experiment", "train", "--root", str(tmp_path), "--designs", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vo-gym rl-experiment: error: design 'nope' is not one of") and "\n" not in err
    assert main(["rl-experiment", "summary", "--root", str(tmp_path), "--timesteps", "0"]) == 2
    assert "timesteps must be a whole number >= 1" in capsys.readouterr().err


def test_the_summary_step_writes_the_summary_the_tables_and_the_episodes(tmp_path, capsys):
    exp, _ = _fake_experiment(tmp_path)
    doc = tmp_path / "rl.md"
    doc.write_text(f"intro\n{ex.BEGIN}\nold\n{ex.END}\n")
    out, eps = tmp_path / "rl-summary.json", tmp_path / "eps"
    args = ["--root", str(exp.root), "--designs", "ppo-residual", "--seeds", "0,1000", "--valid", "2",
            "--test", "4", "--static-seeds", "2"]  # fmt: skip
    rc = main(
        [
            "rl-experiment",
            "summary",
            *args,
            "--out",
            str(out),
            "--episodes-dir",
            str(eps),
            "--write-docs",
            str(doc),
        ]
    )
    assert rc == 0
    same = ex.Experiment(root=exp.root, train_seeds=(0, 1000), n_valid=2, n_test=4, static_seeds=2)
    expected = ex.build_summary(same, ["ppo-residual"])
    assert json.loads(out.read_text()) == json.loads(json.dumps(expected))
    tables = ex.summary_tables(expected)
    assert tables in doc.read_text() and "old" not in doc.read_text()
    assert capsys.readouterr().out.endswith(tables + "\n")
    assert {p.name for p in eps.iterdir()} >= {
        "ppo-residual-random-500k-seed0-test.csv",
        "static-env_grid-random-test.csv",
    }


def test_the_command_lists_the_steps_of_the_experiment():
    assert rl_experiment.STEPS == ex.STEPS
    with pytest.raises(ValueError, match="step must be one of static, train"):
        ex.run_step("nope")


def test_an_evaluation_of_another_policy_or_a_run_short_of_the_budget_is_left_out(tmp_path):
    from safetensors.torch import save_file

    exp, _ = _fake_experiment(tmp_path)
    run = ex.run_dir(exp, "ppo-residual", "random", 1000)
    # the run's policy has 9 steps, its cached evaluation was of a policy of 8: stale
    save_file({}, str(run / "policy.safetensors"), metadata={"num_timesteps": "9"})
    (m,) = ex.build_summary(exp, ["ppo-residual"])["methods"]
    assert [s["seed"] for s in m["seeds"]] == [0]
    # the evaluation of this very policy, but the run is short of the experiment's 500k steps
    save_file({}, str(run / "policy.safetensors"), metadata={"num_timesteps": "8"})
    (m,) = ex.build_summary(exp, ["ppo-residual"])["methods"]
    assert [s["seed"] for s in m["seeds"]] == [0]
    save_file({}, str(run / "policy.safetensors"), metadata={"num_timesteps": "500000"})
    (run / "eval-test.json").write_text(
        (run / "eval-test.json").read_text().replace('"num_timesteps": 8', '"num_timesteps": 500000')
    )
    (m,) = ex.build_summary(exp, ["ppo-residual"])["methods"]
    assert [s["seed"] for s in m["seeds"]] == [0, 1000]
