"""Tests of the paper's reproduction (vo_gym.app.reproduce and ``vo-gym reproduce``)."""

from __future__ import annotations

import csv
import io
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
import matplotlib.image as mpimg  # noqa: E402

from vo_gym.app import reproduce as R  # noqa: E402
from vo_gym.app.cli import main  # noqa: E402
from vo_gym.core.algorithm2 import algorithm2, lambda_grid  # noqa: E402
from vo_gym.core.config import RobotConfig  # noqa: E402
from vo_gym.core.fitness import safe_values  # noqa: E402
from vo_gym.core.planner import Reading, rollout  # noqa: E402
from vo_gym.core.scenarios import get_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DPI = 60  # small figures keep the test fast; the sizes scale with the dpi


@pytest.fixture(scope="module")
def outdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("repro") / "new" / "dir"  # parents created by the command
    rc = main(["reproduce", "--out", str(out), "--dpi", str(DPI), "--quiet"])
    assert rc == 0
    return out


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# -- the files --------------------------------------------------------------------------------


@pytest.mark.integration
def test_every_file_is_written(outdir: Path) -> None:
    names = {p.name for p in outdir.iterdir()}
    expected = set(R.FIGURES) | {"table.md", "table.csv", "readings.md", "readings.csv"}
    assert names == expected  # and no temporary file left behind
    assert [f"a{k}.png" for k in range(1, 8)] == list(R.FIGURES)


@pytest.mark.parametrize("name", R.FIGURES)
@pytest.mark.integration
def test_figure_is_a_real_png_of_the_expected_size(outdir: Path, name: str) -> None:
    path = outdir / name
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    w, h = R.FIGURE_SIZES[name[:-4]]
    assert img.shape[:2] == (round(h * DPI), round(w * DPI))
    assert img.shape[2] in (3, 4)
    assert float(img[..., :3].std()) > 0.01  # not a blank image


def test_docs_figures_are_modest() -> None:
    figs = sorted((ROOT / "docs" / "figures").glob("a*.png"))
    if not figs:
        pytest.skip("docs/figures not generated")
    assert {p.name for p in figs} == set(R.FIGURES)
    for p in figs:
        assert p.stat().st_size < 300_000, p
        w, h = R.FIGURE_SIZES[p.stem]
        assert mpimg.imread(p).shape[:2] == (round(h * R.DEFAULT_DPI), round(w * R.DEFAULT_DPI))


# -- the table equals what the library computes -----------------------------------------------


@pytest.mark.integration
def test_table_numbers_equal_algorithm2(paper_a3, outdir: Path) -> None:
    rows = _csv(outdir / "table.csv")
    assert [r["robot"] for r in rows] == [p.label for p in R.PAPER_ROBOTS]
    sc = paper_a3
    for row, pr in zip(rows, R.PAPER_ROBOTS):
        robot = pr.robot
        g = algorithm2(robot, "paper-a3", resolution=R.DEFAULT_RESOLUTION)
        s = g.summary()
        assert float(row["our_lambda"]) == pytest.approx(g.lam, abs=1e-12)
        assert float(row["our_F"]) == pytest.approx(s["fitness"], rel=1e-9)
        assert float(row["min_clearance_m"]) == pytest.approx(s["min_clearance"], abs=1e-9)
        assert float(row["entry_whole_path_m"]) == pytest.approx(max(0.0, -s["min_safe"]), abs=1e-9)
        # the approach: the points farther than one step from the goal
        p = g.best_path
        safe = safe_values(p, sc.centers, sc.radii, robot)
        far = np.hypot(*(p - sc.goal).T) > robot.step
        assert float(row["entry_approach_m"]) == pytest.approx(max(0.0, -safe[far].min()), abs=1e-9)
        assert float(row["entry_before_goal_m"]) == pytest.approx(max(0.0, -safe[:-1].min()), abs=1e-9)
        assert row["collided"] == str(bool(g.rollout.collided[g.index])).lower()
        if pr.paper_lam is None:
            assert row["paper_lambda"] == "" and row["abs_difference"] == ""
        else:
            assert float(row["paper_lambda"]) == pr.paper_lam
            assert float(row["abs_difference"]) == pytest.approx(abs(g.lam - pr.paper_lam), abs=1e-12)
            at_paper = rollout(sc, robot, pr.paper_lam)
            assert float(row["our_F_at_paper_lambda"]) == pytest.approx(float(at_paper.fitness[0]), rel=1e-9)
        for key, value in row.items():
            assert value.lower() not in ("nan", "inf", "-inf"), (key, value)


@pytest.mark.integration
def test_table_markdown_shows_the_same_optima(outdir: Path) -> None:
    md = (outdir / "table.md").read_text(encoding="utf-8")
    for row in _csv(outdir / "table.csv"):
        assert f"| {float(row['our_lambda']):.3f} |" in md
    assert "withheld" in md and "0.035" in md


def test_paper_optima_are_close_to_ours() -> None:
    rows = R.reproduce_table()
    for r in rows:
        if r.robot.paper_lam is not None:
            assert r.difference <= 0.05, r  # the reading of docs/model.md reproduces the paper's optima


# -- Figure A1's data -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def line() -> R.GnronLine:
    return R.gnron_line((0.1, 0.25, 0.5, 0.75, 1.0))


def test_a1_local_minimum_without_the_virtual_obstacle(line: R.GnronLine) -> None:
    assert line.local_min_x.shape == (1,)
    assert line.local_min_x[0] == pytest.approx(2.5, abs=2e-3)
    # the force changes sign there, from towards the goal to away from it
    before = line.force_classic[(line.xm > 2.3) & (line.xm < 2.5)]
    after = line.force_classic[(line.xm > 2.5) & (line.xm < line.goal_x)]
    assert np.all(before > 0) and np.all(after < 0)


def test_a1_no_local_minimum_with_the_virtual_obstacle(line: R.GnronLine) -> None:
    for lam, minima, force in zip(line.lams, line.vo_local_min_x, line.force_vo):
        assert minima.size == 0, lam
        assert np.all(force[line.xm < line.goal_x] > 0), lam  # towards the goal everywhere before it
        assert np.all(force[line.xm > line.goal_x] < 0), lam  # and back to it past it
    k = int(np.argmin(np.abs(line.x - line.goal_x)))
    assert np.all(np.argmin(line.potential_vo, axis=1) == k)  # the goal is the only minimum


def test_a1_force_integral_equals_the_analytic_potential(line: R.GnronLine) -> None:
    diff = line.potential_classic - line.potential_analytic
    assert np.max(np.abs(diff - diff[0])) < 1e-5
    # also anchored elsewhere and on a coarser line: equal up to a constant
    coarse = R.gnron_line((1.0,), x_min=0.5, x_max=3.3, spacing=0.01)
    d2 = coarse.potential_classic - coarse.potential_analytic
    assert np.ptp(d2) < 1e-4
    for arr in (line.force_vo, line.potential_vo, line.force_classic):
        assert np.all(np.isfinite(arr))


def test_a1_bad_input() -> None:
    with pytest.raises(ValueError, match="lams"):
        R.gnron_line((0.0, 0.5))
    with pytest.raises(ValueError, match="x_max"):
        R.gnron_line(x_max=3.6)
    with pytest.raises(ValueError, match="spacing"):
        R.gnron_line(spacing=-0.1)
    with pytest.raises(ValueError, match="horizontal line"):
        R.gnron_line(scenario="paper-a3")


# -- alternative readings (evidence only) -----------------------------------------------------


def test_readings_are_parameters_of_the_one_planner() -> None:
    """Each reading is the library's planner with its Reading; ``model`` is docs/model.md's, the default."""
    grid = lambda_grid(0.05)
    assert set(R.READING_OF) == set(R.READINGS)
    assert R.READING_OF["model"] == Reading()
    for pr in R.PAPER_ROBOTS:
        for name, reading in R.READING_OF.items():
            fit, reached, clear = R.reading_rollout(name, pr.robot, grid)
            res = rollout("paper-a3", pr.robot, grid, reading=reading)
            np.testing.assert_array_equal(fit, res.fitness)
            np.testing.assert_array_equal(reached, res.reached)
            np.testing.assert_array_equal(clear, res.min_clearance)
        model = rollout("paper-a3", pr.robot, grid)
        np.testing.assert_array_equal(R.reading_rollout("model", pr.robot, grid)[0], model.fitness)
    # the obstacle push is another path: the first robot never reaches the goal with it
    assert not R.reading_rollout("vo-towards-obstacle", R.PAPER_ROBOTS[0].robot, grid)[1].any()


@pytest.mark.integration
def test_readings_table(outdir: Path) -> None:
    rows = _csv(outdir / "readings.csv")
    assert {(r["reading"], r["robot"]) for r in rows} == {
        (k, p.label) for k in R.READINGS for p in R.PAPER_ROBOTS
    }
    model = {r["robot"]: r for r in rows if r["reading"] == "model"}
    for pr in R.PAPER_ROBOTS:
        g = algorithm2(pr.robot, resolution=R.READINGS_RESOLUTION)
        assert float(model[pr.label]["lambda"]) == pytest.approx(g.lam)
    # 1/lam instead of 1/lam^3 is docs/model.md with lam' = lam^(1/3): the optimum moves to about lam*^3
    inv = {r["robot"]: r for r in rows if r["reading"] == "inverse-lambda"}
    for pr in R.PAPER_ROBOTS[:2]:
        assert float(inv[pr.label]["lambda"]) == pytest.approx(
            float(model[pr.label]["lambda"]) ** 3, abs=0.03
        )
    assert "evidence only" in (outdir / "readings.md").read_text(encoding="utf-8")


def test_reading_rollout_rejects_unknown_reading() -> None:
    with pytest.raises(ValueError, match="reading must be one of"):
        R.reading_rollout("nope", R.PAPER_ROBOTS[0].robot, np.array([0.5]))
    with pytest.raises(ValueError, match="lams"):
        R.reading_rollout("model", R.PAPER_ROBOTS[0].robot, np.array([-0.5]))


# -- margin entries ---------------------------------------------------------------------------


def test_margin_entry_of_a_path_whose_goal_is_inside_the_margin(paper_a3) -> None:
    sc = paper_a3
    robot = R.PAPER_ROBOTS[1].robot  # R + margin = 0.6 m > 0.51 m, the goal's distance to the obstacle
    goal_d = float(np.hypot(*(sc.goal - sc.centers[0])))
    straight = np.array([[-2.0, -1.0], [0.5, -1.0], [0.5, 0.0]])
    e = R.margin_entry(straight, sc, robot)
    assert e.at_goal == pytest.approx(robot.radius + robot.margin - goal_d)
    assert e.whole_path == pytest.approx(e.at_goal)
    assert e.before_goal == 0.0 and e.approach == 0.0
    assert e.min_clearance == pytest.approx(goal_d - robot.radius)
    with pytest.raises(ValueError, match="path"):
        R.margin_entry(np.zeros((1, 2)), sc, robot)


# -- the command and bad input ----------------------------------------------------------------


def test_out_pointing_at_an_existing_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    rc = main(["reproduce", "--out", str(f), "--no-figures", "--no-readings"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "--out" in err and str(f) in err and "existing file" in err
    assert f.read_text() == "keep me"
    rc = main(["reproduce", "--out", str(f / "sub"), "--no-figures", "--no-readings"])
    assert rc == 2 and "--out" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, word",
    [
        (["--resolution", "0"], "resolution"),
        (["--resolution", "0.9"], "resolution"),
        (["--dpi", "5"], "dpi"),
        (["--readings-resolution", "-1"], "readings_resolution"),
    ],
)
def test_bad_numbers_name_the_argument(tmp_path: Path, capsys: pytest.CaptureFixture, args, word) -> None:
    rc = main(["reproduce", "--out", str(tmp_path / "o"), "--no-figures", "--quiet", *args])
    assert rc == 2
    assert word in capsys.readouterr().err


def test_tables_only_prints_the_table(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    rc = main(["reproduce", "--out", str(tmp_path), "--no-figures", "--no-readings"])
    out = capsys.readouterr().out
    assert rc == 0 and "| robot |" in out and "our λ*" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv", "table.md"]


def test_write_atomic_keeps_the_old_file_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "t.csv"
    R.write_atomic(target, "old\n")

    def boom(fh: io.BufferedWriter) -> None:
        fh.write(b"partial")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        R.write_atomic(target, boom)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.csv"]


@pytest.mark.integration
def test_the_command_in_a_subprocess(tmp_path: Path, hang_timeout: float) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "vo_gym.app.cli",
            "reproduce",
            "--out",
            str(tmp_path),
            "--no-figures",
            "--no-readings",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=hang_timeout,
        env=os.environ | {"MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "table.csv").is_file()
    assert not math.isnan(float(_csv(tmp_path / "table.csv")[0]["our_lambda"]))


def test_collinear_a2_case_never_reaches_the_goal() -> None:
    """Why paper-a2 offsets the obstacle (docs/reproduction.md): on the line, the robot stops before it."""
    sc = get_scenario("paper-a2")
    collinear = sc.with_obstacles([[1.5, 1.0]], [0.0])
    robot = RobotConfig(**R.A2_ROBOT)
    res = rollout(collinear, robot, np.array([0.1, 0.3, 0.5, 1.0]))
    assert not res.reached.any()
    for p in res.paths:
        assert np.all(p[:, 1] == 1.0) and p[:, 0].max() < 1.5
    assert rollout(sc, robot, np.array([0.1, 0.3, 0.5, 1.0]), record_paths=False).reached.all()


def test_a_new_run_removes_the_temporaries_a_killed_run_left(tmp_path):
    """Temporaries of the atomic writer for reproduce's own files go; other files stay."""
    stale = [tmp_path / ".a6.png.k2j4x9.tmp", tmp_path / ".table.md.abc123.tmp"]
    keep = [tmp_path / ".notes.txt.abc123.tmp", tmp_path / "a6.png.tmp"]
    for f in stale + keep:
        f.write_text("half a file")
    R.reproduce(tmp_path, resolution=0.05, figures=False, readings=False)
    assert not any(f.exists() for f in stale)
    assert all(f.exists() for f in keep)


@pytest.mark.integration
def test_sigterm_unwinds_the_command_and_leaves_no_temporary(tmp_path, hang_timeout):
    """SIGTERM during a write: the command exits 143 and the atomic writer's temporary is gone."""
    import signal
    import subprocess
    import sys

    script = (
        "import sys, time\n"
        "import vo_gym.app.cli as cli\n"
        "from vo_gym.core.io import write_atomic\n"
        "def slow(fh):\n"
        "    fh.write(b'part')\n"
        "    print('writing', flush=True)\n"
        "    while True:\n"  # ended by the signal only; short sleeps, because a signal that the kernel hands
        "        time.sleep(0.05)\n"  # to another of the child's threads does not wake a sleeping main thread
        "def run(args):\n"
        f"    write_atomic({str(tmp_path / 'a6.png')!r}, slow)\n"
        "    return 0\n"
        "import argparse\n"
        "def build():\n"
        "    p = argparse.ArgumentParser(); s = p.add_subparsers(dest='command')\n"
        "    s.add_parser('reproduce').set_defaults(func=run); return p\n"
        "cli.build_parser = build\n"
        "sys.exit(cli.main(['reproduce']))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline().strip() == b"writing"
    assert list(tmp_path.glob(".a6.png.*.tmp"))
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=hang_timeout)
    assert proc.returncode == 143
    assert err.decode().strip() == "vo-gym reproduce: terminated"
    assert not list(tmp_path.glob(".*.tmp")) and not (tmp_path / "a6.png").exists()
