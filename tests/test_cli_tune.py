"""``vo-gym tune --method ...``, ``check-lambda``, ``table``, ``benchmark-tuners`` (issue 4, items 2, 3, 5, 6)."""

from __future__ import annotations

import json

import pytest

from vo_gym.app.cli import main
from vo_gym.core.algorithm2 import algorithm2
from vo_gym.core.config import RobotConfig

A3 = ["--diameter", "0.3", "--margin", "0.113", "--step", "0.1"]


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_grid_output_is_unchanged(capsys):
    out = _json(capsys, ["tune", *A3, "--json"])
    g = algorithm2(RobotConfig(0.3, 0.1, 0.113), resolution=0.01).summary()
    for key in (
        "lambda",
        "fitness",
        "alphapath",
        "d",
        "min_safe",
        "min_clearance",
        "reached",
        "collided",
        "steps",
        "length",
    ):
        assert out[key] == g[key]
    assert out["method"] == "grid" and out["evaluations"] == 101 and out["scenario"] == "paper-a3"
    assert main(["tune", *A3]) == 0
    text = capsys.readouterr().out
    assert "lambda*    0.46" in text and "F*" in text and "min safe" in text and "reached    yes" in text


@pytest.mark.parametrize("method, budget", [("ga", 60), ("tpe", 30), ("gp", 12), ("cma", 30), ("nsga2", 60)])
def test_every_method_has_the_same_keys(capsys, method, budget):
    out = _json(capsys, ["tune", *A3, "--method", method, "--budget", str(budget), "--seed", "1", "--json"])
    for key in (
        "lambda",
        "fitness",
        "alphapath",
        "d",
        "min_safe",
        "reached",
        "method",
        "evaluations",
        "seed",
    ):
        assert key in out
    assert out["method"] == method and out["evaluations"] == budget and out["seed"] == 1
    assert 0.3 < out["lambda"] < 0.7 and out["reached"] is True


def test_several_parameters(capsys):
    out = _json(
        capsys, ["tune", *A3, "--method", "cma", "--params", "lam,eta,rho0", "--budget", "60", "--json"]
    )
    assert {"eta", "rho0"} <= set(out) and 0.1 <= out["eta"] <= 10 and 0.5 <= out["rho0"] <= 4
    out = _json(
        capsys,
        [
            "tune",
            *A3,
            "--method",
            "tpe",
            "--params",
            "lam,rho0",
            "--bounds",
            "rho0=1:3",
            "--budget",
            "20",
            "--json",
        ],
    )
    assert 1 <= out["rho0"] <= 3 and "eta" not in out


def test_storage_resumes_through_the_cli(capsys, tmp_path):
    url = f"sqlite:///{tmp_path / 's.db'}"
    a = _json(capsys, ["tune", *A3, "--method", "tpe", "--budget", "8", "--storage", url, "--json"])
    b = _json(capsys, ["tune", *A3, "--method", "tpe", "--budget", "16", "--storage", url, "--json"])
    assert a["evaluations"] == 8 and b["evaluations"] == 16 and b["resumed_from"] == 8
    assert a["study_name"] == b["study_name"] and b["storage"] == url


def test_robust_objective_over_random_scenarios(capsys):
    out = _json(
        capsys,
        [
            "tune",
            *A3,
            "--method",
            "ga",
            "--budget",
            "40",
            "--scenario",
            "paper-a3",
            "--random",
            "3",
            "--aggregate",
            "worst",
            "--json",
        ],
    )
    assert out["n_scenarios"] == 4 and out["aggregate"] == "worst" and len(out["scenarios"]) == 4
    assert 0.0 <= out["success_rate"] <= 1.0


def test_plots_and_history(capsys, tmp_path):
    for method in ("grid", "tpe", "nsga2"):
        png, hist = tmp_path / f"{method}.png", tmp_path / f"{method}.csv"
        out = _json(
            capsys,
            [
                "tune",
                *A3,
                "--method",
                method,
                "--budget",
                "30",
                "--plot",
                str(png),
                "--history",
                str(hist),
                "--json",
            ],
        )
        assert png.stat().st_size > 1000 and out["plot"] == str(png)
        assert len(hist.read_text().splitlines()) == out["evaluations"] + 1


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--method", "sgd"], "--method must be one of grid, ga, tpe, gp, cma, nsga2, got 'sgd'"),
        (["--method", "ga", "--budget", "0"], "--budget must be a whole number >= 1"),
        (["--params", "lam,gamma"], "unknown parameter 'gamma'"),
        (["--params", "eta"], "must include lam"),
        (
            ["--method", "ga", "--storage", "sqlite:///x.db"],
            "--storage and --study-name are for --method tpe or gp",
        ),
        (["--method", "tpe", "--storage", "x.db"], "storage must be an Optuna storage URL"),
        (["--method", "tpe", "--resolution", "0.01"], "--resolution is for --method grid"),
        (["--bounds", "lam=1:0"], "low < high"),
        (["--bounds", "lam"], "NAME=LOW:HIGH"),
        (["--aggregate", "worst", "--random", "-1"], "--random must be >= 0"),
    ],
)
def test_bad_tune_arguments(capsys, argv, match):
    assert main(["tune", *A3, *argv]) == 2
    assert match in capsys.readouterr().err


def test_check_lambda(capsys):
    out = _json(capsys, ["check-lambda", "--lam", "0.46,0.2", "--n", "8", "--seed", "2", "--json"])
    assert [r["lambda"] for r in out["results"]] == [0.46, 0.2]
    for r in out["results"]:
        assert r["scenarios"] == 8
        for k in ("success_rate", "collision_rate", "margin_violation_rate"):
            assert 0.0 <= r[k] <= 1.0
        assert r["length_ratio"] is None or r["length_ratio"] >= 1.0 - 1e-9
    assert main(["check-lambda", "--lam", "0.46", "--n", "4", "--oracle", "0.1"]) == 0
    text = capsys.readouterr().out
    assert "success" in text and "regret" in text
    for argv, match in (
        (["--lam", "x"], "--lam must be"),
        (["--lam", "0.5", "--n", "0"], "--n must be >= 1"),
        (["--lam", "-1"], ">= 0"),
        (["--lam", "0.5", "--oracle", "2"], "--oracle"),
    ):
        assert main(["check-lambda", *argv]) == 2
        assert match in capsys.readouterr().err


def test_table_command(capsys, tmp_path):
    out = tmp_path / "lam"
    argv = [
        "table",
        "--diameters",
        "0.3,0.4",
        "--steps",
        "0.1",
        "--margins",
        "0.113",
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "2 rows (2 computed now" in text and (tmp_path / "lam.png").exists()
    assert main(argv) == 0
    assert "0 computed now, 2 from an earlier run" in capsys.readouterr().out
    for bad, match in (("--diameters", "at least one value"), ("--margins", "at least one value")):
        args = list(argv)
        args[args.index(bad) + 1] = ""
        assert main(args) == 2
        assert match in capsys.readouterr().err
    assert main([*argv[:-2], "--workers", "0"]) == 2
    assert "--workers must be >= 1" in capsys.readouterr().err


def test_benchmark_tuners_writes_its_files(capsys, tmp_path):
    rc = main(
        [
            "benchmark-tuners",
            "--out",
            str(tmp_path),
            "--tuners",
            "grid,ga",
            "--random",
            "1",
            "--seeds",
            "2",
            "--workers",
            "1",
            "--budget",
            "ga=40",
            "--reference-resolution",
            "0.002",
        ]
    )
    assert rc == 0
    capsys.readouterr()
    for f in ("results.csv", "convergence.csv", "table.md", "convergence.png"):
        assert (tmp_path / f).exists()
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 6 * 2  # grid and ga, 6 problems, 2 seeds each
    md = (tmp_path / "table.md").read_text()
    assert "| tuner | budget |" in md and "| ga | 40 |" in md
    assert main(["benchmark-tuners", "--out", str(tmp_path), "--tuners", "foo"]) == 2
    assert "unknown method 'foo'" in capsys.readouterr().err


def test_two_workers_share_one_study(tmp_path):
    import subprocess
    import sys

    url = f"sqlite:///{tmp_path / 'shared.db'}"
    argv = [
        sys.executable,
        "-m",
        "vo_gym.app.cli",
        "tune",
        *A3,
        "--method",
        "tpe",
        "--budget",
        "30",
        "--storage",
        url,
        "--no-progress",
        "--json",
    ]
    procs = [
        subprocess.Popen([*argv, "--seed", str(s)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for s in (0, 1)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    import optuna

    names = {json.loads(o[0])["study_name"] for o in outs}
    assert len(names) == 1
    study = optuna.load_study(study_name=names.pop(), storage=url)
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    assert 30 <= len(complete) <= 31  # MaxTrialsCallback: at most one extra trial per extra worker
