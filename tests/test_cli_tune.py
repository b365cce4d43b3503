"""``vo-gym tune`` (Algorithm 2 and the other methods), ``check-lambda``, ``table``, ``benchmark-tuners``:
the paper's published optima, the output, collisions as failures, bad arguments."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vo_gym.app.cli import main
from vo_gym.core.algorithm2 import algorithm2, lambda_grid
from vo_gym.core.config import RobotConfig

A3 = ["--diameter", "0.3", "--margin", "0.113", "--step", "0.1"]


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_grid_output_is_unchanged(paper_robot, capsys):
    out = _json(capsys, ["tune", *A3, "--json"])
    g = algorithm2(paper_robot, resolution=0.01).summary()
    for key in "lambda fitness alphapath d min_safe min_clearance reached collided steps length".split():
        assert out[key] == g[key]
    assert out["method"] == "grid" and out["evaluations"] == 101 and out["scenario"] == "paper-a3"
    assert main(["tune", *A3]) == 0
    text = capsys.readouterr().out
    assert "lambda*    0.46" in text and "F*" in text and "min safe" in text and "reached    yes" in text


@pytest.mark.parametrize("method, budget", [("ga", 60), ("tpe", 30), ("gp", 12), ("cma", 30), ("nsga2", 60)])
@pytest.mark.extra("tune")
def test_every_method_has_the_same_keys(capsys, method, budget):
    out = _json(capsys, ["tune", *A3, "--method", method, "--budget", str(budget), "--seed", "1", "--json"])
    for key in "lambda fitness alphapath d min_safe reached method evaluations seed".split():
        assert key in out
    assert out["method"] == method and out["evaluations"] == budget and out["seed"] == 1
    assert 0.3 < out["lambda"] < 0.7 and out["reached"] is True


@pytest.mark.extra("tune")
def test_several_parameters(capsys):
    out = _json(
        capsys, ["tune", *A3, "--method", "cma", "--params", "lam,eta,rho0", "--budget", "60", "--json"]
    )
    assert {"eta", "rho0"} <= set(out) and 0.1 <= out["eta"] <= 10 and 0.5 <= out["rho0"] <= 4
    out = _json(
        capsys,
        ["tune", *A3, *"--method tpe --params lam,rho0 --bounds rho0=1:3 --budget 20 --json".split()],
    )
    assert 1 <= out["rho0"] <= 3 and "eta" not in out


@pytest.mark.extra("tune")
def test_storage_resumes_through_the_cli(capsys, tmp_path):
    url = f"sqlite:///{tmp_path / 's.db'}"
    a = _json(capsys, ["tune", *A3, "--method", "tpe", "--budget", "8", "--storage", url, "--json"])
    b = _json(capsys, ["tune", *A3, "--method", "tpe", "--budget", "16", "--storage", url, "--json"])
    assert a["evaluations"] == 8 and b["evaluations"] == 16 and b["resumed_from"] == 8
    assert a["study_name"] == b["study_name"] and b["storage"] == url


@pytest.mark.extra("tune")
def test_robust_objective_over_random_scenarios(capsys):
    out = _json(
        capsys,
        [
            "tune",
            *A3,
            *"--method ga --budget 40 --scenario paper-a3 --random 3 --aggregate worst --json".split(),
        ],
    )
    assert out["n_scenarios"] == 4 and out["aggregate"] == "worst" and len(out["scenarios"]) == 4
    assert 0.0 <= out["success_rate"] <= 1.0


@pytest.mark.extra("tune", "plot")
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
        pytest.param(
            ["--method", "tpe", "--storage", "x.db"],
            "storage must be an Optuna storage URL",
            marks=pytest.mark.extra("tune"),
        ),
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


@pytest.mark.extra("plot")
def test_table_command(capsys, tmp_path):
    out = tmp_path / "lam"
    argv = [
        *"table --diameters 0.3,0.4 --steps 0.1 --margins 0.113 --out".split(),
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


@pytest.mark.extra("tune", "plot")
def test_benchmark_tuners_writes_its_files(capsys, tmp_path):
    rc = main(
        [
            "benchmark-tuners",
            "--out",
            str(tmp_path),
            *"--tuners grid,ga --random 1 --seeds 2 --workers 1".split(),
            *"--budget ga=40 --reference-resolution 0.002".split(),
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


@pytest.mark.extra("tune")
@pytest.mark.integration
def test_two_workers_share_one_study(tmp_path, hang_timeout):
    import subprocess
    import sys

    url = f"sqlite:///{tmp_path / 'shared.db'}"
    argv = [
        sys.executable,
        *"-m vo_gym.app.cli tune".split(),
        *A3,
        *"--method tpe --budget 30 --storage".split(),
        url,
        "--no-progress",
        "--json",
    ]
    procs = [
        subprocess.Popen([*argv, "--seed", str(s)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for s in (0, 1)
    ]
    outs = [p.communicate(timeout=hang_timeout) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    import optuna

    names = {json.loads(o[0])["study_name"] for o in outs}
    assert len(names) == 1
    study = optuna.load_study(study_name=names.pop(), storage=url)
    complete = [t for t in study.trials if t.state.name == "COMPLETE"]
    assert 30 <= len(complete) <= 31  # MaxTrialsCallback: at most one extra trial per extra worker


# -- Algorithm 2 and the paper's published optima -----------------------------------------------------
def test_lambda_grid():
    np.testing.assert_array_equal(lambda_grid(0.1), np.round(np.arange(11) * 0.1, 3))
    g = lambda_grid(0.005)
    assert len(g) == 201 and g[0] == 0.0 and g[-1] == 1.0 and 0.48 in g
    for bad, match in ((0, "resolution"), (-0.1, "resolution"), (2.0, "resolution"), (np.nan, "resolution")):
        with pytest.raises(ValueError, match=match):
            lambda_grid(bad)


@pytest.mark.parametrize(
    "diameter, margin, step, paper",
    [(0.3, 0.113, 0.1, 0.48), (0.4, 0.4, 0.2, 0.78)],
)
def test_the_papers_published_optima(diameter, margin, step, paper):
    g = algorithm2(RobotConfig(diameter=diameter, step=step, margin=margin), resolution=0.005)
    assert abs(g.lam - paper) <= 0.05
    s = g.summary()
    assert s["reached"] and s["fitness"] == pytest.approx(np.min(g.rollout.fitness))


def test_the_first_robot_runs_along_the_margin(paper_robot):
    # "the robot travels through the safety margin boundary" (Figure A6(e))
    g = algorithm2(paper_robot, resolution=0.005)
    assert abs(g.summary()["min_safe"]) < 0.01


def test_tune_json(paper_robot, capsys):
    assert main(["tune", "--diameter", "0.3", "--margin", "0.113", "--step", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("lambda", "fitness", "alphapath", "d", "min_safe", "reached"):
        assert key in out
    g = algorithm2(paper_robot, resolution=0.01)
    assert out["lambda"] == g.lam and out["fitness"] == pytest.approx(g.fitness, abs=0)
    assert out["reached"] is True


@pytest.mark.extra("plot")
def test_tune_text_and_plot(tmp_path, capsys):
    png = tmp_path / "a6.png"
    rc = main([*"tune --diameter 0.4 --margin 0.4 --step 0.2 --resolution 0.02 --plot".split(), str(png)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "lambda*" in text and "F*" in text and "min safe" in text
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 600


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--diameter", "0", "--margin", "0.1", "--step", "0.1"], "diameter"),
        (["--diameter", "0.3", "--margin", "-1", "--step", "0.1"], "margin"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "nan"], "step"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "0.1", "--resolution", "0"], "resolution"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "0.1", "--scenario", "nowhere"], "scenario"),
    ],
)
def test_tune_bad_arguments(argv, match, capsys):
    assert main(["tune", *argv]) == 2
    assert match in capsys.readouterr().err


# -- collisions ----------------------------------------------------------------------------------------
def _collide_file(tmp_path):
    """A scenario where the collision-blind optimum of a 0.4 m robot, no margin, runs through the obstacle."""
    p = tmp_path / "collide.json"
    p.write_text(
        json.dumps({"start": [-2, 0], "goal": [0.5, 0], "obstacles": [{"center": [0, 0.05], "radius": 0.3}]})
    )
    return str(p)


def test_tune_refuses_a_colliding_lambda_unless_collision_blind(capsys, tmp_path):
    argv = [*"tune --diameter 0.4 --margin 0 --step 0.1 --scenario".split(), _collide_file(tmp_path)]
    strict = _json(capsys, [*argv, "--json"])
    blind = _json(capsys, [*argv, "--collision-blind", "--json"])
    assert strict["collided"] is False and strict["reached"] is True and strict["collisions"] == "fail"
    assert blind["collided"] is True and blind["reached"] is True and blind["collisions"] == "allow"
    assert strict["lambda"] != blind["lambda"] and strict["paper_fitness"] > blind["paper_fitness"]
    assert strict["fitness"] == strict["paper_fitness"]
    assert main(argv) == 0
    assert "collided   no" in capsys.readouterr().out
    assert main([*argv, "--collision-blind"]) == 0
    assert "collided   yes (collision-blind)" in capsys.readouterr().out


def test_check_lambda_counts_collisions_as_failures(capsys, tmp_path):
    argv = [
        *"check-lambda --lam 0.2 --diameter 0.4 --margin 0 --step 0.1 --scenario".split(),
        _collide_file(tmp_path),
        "--json",
    ]
    strict = _json(capsys, argv)["results"][0]
    blind = _json(capsys, [*argv, "--collision-blind"])["results"][0]
    assert strict["success_rate"] == 0.0 and strict["reached_rate"] == 1.0 and strict["collision_rate"] == 1.0
    assert blind["success_rate"] == 1.0


def test_a_wall_contact_is_said_to_be_a_collision_that_min_safe_does_not_measure(paper_robot, capsys):
    """`tune --random 20 --aggregate worst` picks a lam whose paths keep 0.17 m off every obstacle's margin
    and yet collide (issue 17): with the arena's walls. The output says so in one line under `collided`."""
    from vo_gym.app.cli import build_parser
    from vo_gym.app.commands import tune

    argv = ["tune", *A3, "--random", "20", "--aggregate", "worst"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "min safe   +0.1698 m" in lines
    i = lines.index("collided   yes")
    assert lines[i + 1] == tune.WALL_NOTE
    assert len(tune.WALL_NOTE.strip()) < 80
    # the collisions are wall contacts: every colliding path keeps off the obstacles' margins and has a
    # point within a radius of a wall
    args = build_parser().parse_args(argv)
    objective = tune.objective_from_args(args, paper_robot)
    rows = objective.details({"lam": 0.43})
    hit = [(r, sc) for r, sc in zip(rows, objective.scenarios) if r["collided"]]
    assert len(hit) == 3  # 15 % of 20
    for r, sc in hit:
        xmin, ymin, xmax, ymax = sc.bounds
        p, R = r["path"], paper_robot.radius
        assert r["min_safe"] > 0
        assert (
            (p[:, 0] < xmin + R).any()
            or (p[:, 0] > xmax - R).any()
            or (p[:, 1] < ymin + R).any()
            or (p[:, 1] > ymax - R).any()
        )
    # paper-a3 has no walls: a collision there is an obstacle's, and no note is printed
    assert tune.WALL_NOTE not in tune._fmt({**_json_fields(), "collided": True}, walls=False)


def _json_fields():
    return {
        "lambda": 0.1, "fitness": 1.0, "paper_fitness": 1.0, "alphapath": 0.5, "d": 0.5, "min_safe": -0.2,
        "reached": True, "collided": False, "method": "grid", "evaluations": 1, "seconds": 0.0,
    }  # fmt: skip
