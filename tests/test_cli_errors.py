"""User mistakes at the command line end in one line on stderr and a non-zero exit, never a traceback;
a result computed before a failing write is printed first."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pytest
from _cli import fails

from vo_gym.app.cli import main

ROBOT = ["--diameter", "0.3", "--margin", "0.113", "--step", "0.1"]


def _scenario(tmp_path: Path, data: dict, name: str = "s.json") -> str:
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return str(p)


# -- scenario files ---------------------------------------------------------------------------------------
def test_an_unreadable_scenario_file(capsys, tmp_path, monkeypatch):
    path = _scenario(tmp_path, {"start": [0, 0], "goal": [1, 0]})
    real = Path.open

    def refuse(self, *args, **kwargs):
        if str(self) == path:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "open", refuse)
    fails(capsys, ["tune", *ROBOT, "--scenario", path], "cannot read scenario file")


@pytest.mark.parametrize(
    "data, match",
    [
        ({"start": [0, 0], "goal": [1, 0], "bounds": 5}, "bounds must be a list of four numbers"),
        (
            {"start": [0, 0], "goal": [1, 0], "bounds": [0, 0, "x", 1]},
            "bounds must be a list of four numbers",
        ),
        ({"start": [-1e308, 0], "goal": [1e308, 0]}, "start must lie within 1e+06 m"),
        (
            {"start": [0, 0], "goal": [1, 0], "obstacles": [{"center": [1e308, 0], "radius": 1}]},
            "must lie within",
        ),
        (
            {"start": [0, 0], "goal": [1, 0], "obstacles": [{"center": [0.5, 1], "radius": 1e300}]},
            "radius must",
        ),
        ({"name": 17, "start": [0, 0], "goal": [1, 0]}, "name must be a string, got 17"),
        ({"start": [0, 0], "goal": [1, 0], "description": 3}, "description must be a string"),
    ],
)
def test_bad_scenario_files(capsys, tmp_path, data, match):
    fails(capsys, ["tune", *ROBOT, "--scenario", _scenario(tmp_path, data)], match)


def test_a_scenario_path_that_is_a_directory(capsys, tmp_path):
    fails(capsys, ["tune", *ROBOT, "--scenario", str(tmp_path)], "is a directory")
    (tmp_path / "d.json").mkdir()
    fails(capsys, ["tune", *ROBOT, "--scenario", str(tmp_path / "d.json")], "is a directory")


def test_a_robot_overlapping_an_obstacle_at_its_start(capsys, tmp_path):
    path = _scenario(
        tmp_path, {"start": [0, 0], "goal": [2, 0], "obstacles": [{"center": [0, 0.2], "radius": 0.1}]}
    )
    fails(capsys, ["tune", *ROBOT, "--scenario", path], "overlaps obstacle 0")
    fails(capsys, ["check-lambda", "--lam", "0.5", *ROBOT, "--scenario", path], "overlaps obstacle 0")


# -- nonsense robots and budgets ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "robot, match",
    [
        (["--diameter", "1e6", "--margin", "0.1", "--step", "0.1"], "diameter must be at most 10 m"),
        (["--diameter", "0.3", "--margin", "1e300", "--step", "0.1"], "margin must be at most 10 m"),
        (["--diameter", "0.3", "--margin", "0.1", "--step", "1e300"], "step must be at most 10 m"),
    ],
)
def test_robots_beyond_the_documented_caps(capsys, robot, match):
    fails(capsys, ["tune", *robot], match)


def test_work_beyond_the_caps_is_refused_in_one_line(capsys, tmp_path):
    fails(capsys, ["tune", "--diameter", "0.3", "--margin", "0.113", "--step", "1e-300"], "step must be >=")
    fails(capsys, ["tune", *ROBOT, "--resolution", "1e-9"], "more than the cap of 1000001")
    fails(capsys, ["tune", *ROBOT, "--budget", "1000000000"], "more than the cap of 1000001")
    fails(
        capsys, ["tune", *ROBOT, "--params", "lam,eta,rho0", "--budget", "1000000000000"], "has 1e+12 points"
    )
    fails(
        capsys,
        [*"table --diameters 0.1:0.3:1e-9 --steps 0.1 --margins 0.1 --out".split(), str(tmp_path / "t")],
        "more than the cap of 10000 per axis",
    )
    fails(
        capsys,
        [
            *"table --diameters 0.3 --steps 0.1 --margins 0.1 --resolution 1e-9 --out".split(),
            str(tmp_path / "t"),
        ],
        "more than the cap of 1000001",
    )
    assert not list(tmp_path.iterdir())  # refused before anything was written


# -- output files --------------------------------------------------------------------------------------------
@pytest.mark.extra("plot")
def test_an_output_below_a_file(capsys, tmp_path):
    (tmp_path / "afile").write_text("x")
    table = ["table", "--diameters", "0.3", "--steps", "0.1", "--margins", "0.1", "--workers", "1"]
    fails(capsys, [*table, "--out", str(tmp_path / "afile" / "sub")], "afile")
    out = fails(capsys, ["tune", *ROBOT, "--plot", str(tmp_path / "afile" / "a6.png")], "afile")
    assert "lambda*    0.46" in out  # the result is printed before the failing write
    out = fails(capsys, ["tune", *ROBOT, "--json", "--history", str(tmp_path / "afile" / "h.csv")], "afile")
    assert json.loads(out)["lambda"] == 0.46


@pytest.mark.extra("plot")
def test_a_read_only_output_directory(capsys, tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    real_mkstemp, real_open = tempfile.mkstemp, os.open

    def mkstemp(*args, dir=None, **kwargs):
        if dir is not None and Path(dir) == ro:
            raise PermissionError(13, "Permission denied", str(ro))
        return real_mkstemp(*args, dir=dir, **kwargs)

    def open_(path, *args, **kwargs):
        if Path(path).parent == ro:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    monkeypatch.setattr(os, "open", open_)
    out = fails(capsys, ["tune", *ROBOT, "--plot", str(ro / "a6.png")], "Permission denied")
    assert "lambda*    0.46" in out
    table = ["table", "--diameters", "0.3", "--steps", "0.1", "--margins", "0.1", "--workers", "1"]
    fails(capsys, [*table, "--out", str(ro / "lam")], "Permission denied")


# -- the lam table's journal ---------------------------------------------------------------------------------
def test_a_corrupt_table_csv_names_the_file_and_the_line(capsys, tmp_path):
    argv = [
        *"table --diameters 0.3,0.4 --steps 0.1 --margins 0.113 --no-plot --workers 1 --out".split(),
        str(tmp_path / "lam"),
    ]
    assert main(argv) == 0
    capsys.readouterr()
    csv = tmp_path / "lam.csv"
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    col = header.index("reached")
    bad = lines[2].split(",")
    bad[col] = "maybe"
    csv.write_text("\n".join([lines[0], lines[1], ",".join(bad)]) + "\n")
    fails(capsys, argv, f"{str(csv)!r}, line 3: column 'reached' must be true or false, got 'maybe'")
    bad = lines[1].split(",")
    bad[header.index("lambda")] = "abc"
    csv.write_text("\n".join([lines[0], ",".join(bad)]) + "\n")
    fails(capsys, argv, "line 2: column 'lambda' must be a number, got 'abc'")
    csv.write_text("\n".join([lines[0], "0.3,0.1"]) + "\n")
    fails(capsys, argv, "line 2: 2 fields, expected")


def test_a_table_with_other_settings_on_the_same_output_is_refused(capsys, tmp_path):
    argv = [
        *"table --diameters 0.3 --steps 0.1 --margins 0.113 --no-plot --workers 1 --out".split(),
        str(tmp_path / "lam"),
    ]
    assert main(argv) == 0
    capsys.readouterr()
    fails(capsys, [*argv, "--collision-blind"], "was started with other settings")


# -- missing optional dependencies ------------------------------------------------------------------
@pytest.mark.parametrize(
    "method, module",
    [("ga", "pymoo"), ("nsga2", "pymoo"), ("tpe", "optuna"), ("gp", "optuna"), ("cma", "cma")],
)
def test_a_tuner_without_its_package_says_which_extra(capsys, monkeypatch, method, module):
    import importlib

    real = importlib.import_module

    def missing(name, *args, **kwargs):
        if name.split(".")[0] == module:
            raise ModuleNotFoundError(f"No module named {module!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", missing)
    fails(
        capsys,
        ["tune", *ROBOT, "--method", method],
        f"needs {module}, which is not installed: pip install 'vo-gym[tune]'",
    )
