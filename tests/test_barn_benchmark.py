"""The BARN benchmark (``vo-gym barn``): BARN's protocol on constructed paths, the table's numbers on two
hand-checkable worlds, the contacts against the planner's, the JSON's schema, the tuned controllers read
back, the headroom of an adaptive lam, BARN's DWA log, and the command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vo_gym.agents.benchmarks import barn
from vo_gym.agents.benchmarks.barn import (
    JACKAL,
    MODES,
    OUTCOMES,
    Controller,
    DriveController,
    Protocol,
    barn_benchmark,
    default_controllers,
    dwa_log,
    first_contact,
    lambda_headroom,
    read_tuned,
    reference_length,
    run_benchmark,
    run_drive_benchmark,
    run_outcome,
    summarise,
    write_results,
)
from vo_gym.agents.benchmarks.report import table_markdown, table_text
from vo_gym.agents.stats import rate_ci
from vo_gym.app.cli import main
from vo_gym.core.barn import BARN_TEST_WORLDS, barn_score, barn_world, optimal_length
from vo_gym.core.scenarios import Scenario

#: An open world: the start-goal line 10.05 m long, one circle 5 m to the side (beyond rho0 = 2 m).
OPEN = Scenario(name="open", start=[0.0, 0.0], goal=[0.0, 10.05], centers=[[5.0, 8.0]], radii=[0.1])
#: A circle across the start-goal line: the field straight to the goal is symmetric about the line.
BLOCKED = Scenario(name="blocked", start=[0.0, 0.0], goal=[0.0, 10.05], centers=[[0.0, 5.0]], radii=[0.5])


def _line(y0: float, y1: float, step: float, x: float = 0.0) -> np.ndarray:
    n = int(round((y1 - y0) / step))
    return np.column_stack((np.full(n + 1, x), y0 + step * np.arange(n + 1)))


# -- the protocol on constructed paths -------------------------------------------------------------------


def test_barn_score_and_outcomes_on_constructed_paths():
    robot, p = JACKAL, Protocol()
    straight = _line(0.0, 10.05, 0.1)
    # the first point within 1 m of the goal: y = 9.1 (0.95 m away), 91 steps of 0.2 s
    assert run_outcome(straight, OPEN, robot, p) == ("succeeded", pytest.approx(18.2), 91)
    # BARN's score of that run against L_opt = 10.05 m: t_opt = 5.025 s, 18.2 s lies in [2, 8] t_opt
    assert barn_score(True, 18.2, 10.05) == pytest.approx(5.025 / 18.2)
    assert barn_score(True, 3.0, 10.05) == 0.5  # faster than 2 t_opt: clipped, at most 0.5
    assert barn_score(True, 100.0, 10.05) == pytest.approx(5.025 / (8 * 5.025))  # slower than 8 t_opt
    assert barn_score(False, 18.2, 10.05) == 0.0
    # straight through the blocking circle (radius 0.5 at y = 5): the move onto y = 4.3 is the first that
    # comes within 0.5 + 0.215 m of its centre
    hit = run_outcome(straight, BLOCKED, robot, p)
    assert (
        hit == ("collided", pytest.approx(8.6), 43) and first_contact(straight, BLOCKED, robot.radius) == 43
    )
    # stopping 5 m short: a timeout at the time limit
    assert run_outcome(_line(0.0, 5.0, 0.1), OPEN, robot, p) == ("timeout", 100.0, 50)
    # too slow: steps of 0.01 m come within 1 m after 906 steps, beyond the 500 steps of 100 s
    assert run_outcome(_line(0.0, 10.05, 0.01), OPEN, robot, p)[0] == "timeout"
    # a contact after the success does not count: a circle beside the path within the last metre
    late = Scenario(name="late", start=[0.0, 0.0], goal=[0.0, 10.05], centers=[[0.25, 9.8]], radii=[0.1])
    assert run_outcome(straight, late, robot, p)[0] == "succeeded"
    assert first_contact(straight, late, robot.radius) == 97  # y = 9.7 comes within 0.315 m of (0.25, 9.8)
    # leaving the arena's bounds is a contact, as in the planner
    boxed = Scenario(name="box", start=[0.0, 0.0], goal=[0.0, 10.05], bounds=(-1.0, -1.0, 1.0, 5.0))
    assert run_outcome(straight, boxed, robot, p)[:2] == ("collided", pytest.approx(9.6))


def test_the_protocol_and_its_bad_values():
    p = Protocol()
    assert p.speed(JACKAL) == pytest.approx(0.5) and p.limit_steps == 500 and p.budget(JACKAL) == 511
    assert Protocol(period=0.1).speed(JACKAL) == pytest.approx(1.0)
    for bad in ({"period": 0.0}, {"time_limit": -1.0}, {"success_radius": math.nan}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            Protocol(**bad)
    with pytest.raises(ValueError, match="at most 1e7 steps"):
        Protocol(period=1e-9)
    with pytest.raises(ValueError, match="mode must be one of direct, global-path"):
        Controller("x", "straight", 0.5)
    with pytest.raises(ValueError, match="lam must be"):
        Controller("x", "direct", -0.5)


@pytest.mark.parametrize(
    "bench, controller",
    [
        (run_benchmark, Controller("c", "direct", None)),
        (run_drive_benchmark, DriveController("d", "direct", 0.5)),
    ],
)
def test_both_benchmarks_refuse_an_empty_or_too_large_set_of_runs(monkeypatch, bench, controller):
    with pytest.raises(ValueError) as exc:
        bench([], [controller])
    assert str(exc.value) == "a benchmark needs worlds and controllers, got 0 and 1"
    with pytest.raises(ValueError) as exc:
        bench([OPEN, BLOCKED], [])
    assert str(exc.value) == "a benchmark needs worlds and controllers, got 2 and 0"
    monkeypatch.setattr(barn, "MAX_RUNS", 3)
    with pytest.raises(ValueError) as exc:
        bench([OPEN, BLOCKED], [controller, controller])
    assert str(exc.value) == "2 controllers x 2 worlds is more than MAX_RUNS = 3 runs"


def test_l_opt_is_barns_on_barn_worlds_and_the_global_paths_elsewhere():
    assert reference_length(barn_world(6), None) == (optimal_length(6), "BARN's optimal length")
    run = run_benchmark([OPEN], [Controller("c", "direct", None)])
    assert reference_length(OPEN, run.guides[0]) == (pytest.approx(10.05), "the global path's length")
    # a world named barn:6 with other cylinders is not BARN's
    fake = Scenario(name="barn:6", start=barn_world(6).start, goal=barn_world(6).goal)
    with pytest.raises(ValueError, match="needs its global path"):
        reference_length(fake, None)


# -- the table's numbers on two hand-checkable worlds ------------------------------------------------------


def test_the_table_on_two_hand_checkable_worlds():
    run = run_benchmark([OPEN, BLOCKED], default_controllers())
    labels = ["classic-apf (direct)", "classic-apf (global-path)", "apf-vo-paper (direct)",
              "apf-vo-paper (global-path)"]  # fmt: skip
    assert [c.label for c in run.controllers] == labels
    for c, per in enumerate(run.worlds):
        # the open world: every controller drives the straight line, 100 steps of 0.1 m and one of 0.05 m
        o = per[0]
        assert (o["outcome"], o["time"], o["L_opt"]) == (
            "succeeded",
            pytest.approx(18.2),
            pytest.approx(10.05),
        )
        assert o["score"] == pytest.approx(5.025 / 18.2) and o["length"] == pytest.approx(10.05)
        assert o["min_clearance"] == pytest.approx(5.0 - 0.1 - 0.215)  # from x = 0 to the circle's surface
        assert (
            o["end"] == 91 and o["steps"] == 100
        )  # the run ends at the success radius, the path at the goal
        b = per[1]
        if run.controllers[c].mode == "direct":
            # straight to the goal the field is symmetric about the line x = 0: the robot never leaves it,
            # so it cannot pass the circle; it stalls in front of it until the budget (511 steps) ends
            assert np.all(run.path(c, 1)[:, 0] == 0.0)
            assert (b["outcome"], b["time"], b["score"], b["F"]) == ("timeout", 100.0, 0.0, None)
            assert b["length"] == pytest.approx(51.1) and b["end"] == 500  # the run ends at 100 s
        else:  # along the global path it goes round
            assert b["outcome"] == "succeeded" and b["F"] is not None
            assert b["score"] == pytest.approx(barn_score(True, b["time"], run.guides[1].length))
    s = summarise(run.worlds[0])  # the classic APF straight to the goal: one success, one timeout
    assert (s["success"], s["collision"], s["timeout"]) == (0.5, 0.0, 0.5)
    assert s["ci"]["success"] == list(rate_ci(1, 2)[1:])
    assert s["mean_time"] == pytest.approx(18.2) and s["mean_score"] == pytest.approx(5.025 / 18.2 / 2)
    assert s["length_ratio"] == pytest.approx(1.0) and s["min_clearance"] == pytest.approx(4.685)
    assert s["F"] == run.worlds[0][0]["F"] and s["n_worlds"] == 2
    with pytest.raises(ValueError, match="at least one run"):
        summarise([])


def test_contacts_are_the_planners_on_barn_worlds():
    # lam = 0 along the global path cuts through the cylinders: collisions beside successes
    ctrls = [Controller("zero", "global-path", 0.0), Controller("paper", "global-path", 0.48)]
    run = run_benchmark([barn_world(w) for w in (0, 6, 12)], ctrls)
    flags = []
    for c in range(2):
        for w, sc in enumerate(run.scenarios):
            i = run.row(c, w)
            hit = first_contact(run.rollout.path(i), sc, JACKAL.radius)
            assert (hit is not None) == bool(run.rollout.collided[i])
            flags.append(run.worlds[c][w]["outcome"])
    assert "collided" in flags and "succeeded" in flags


# -- the results file ---------------------------------------------------------------------------------------

WORLD_KEYS = {"world", "outcome", "time", "score", "length", "L_opt", "min_clearance", "F"}
CONTROLLER_KEYS = {
    "name",
    "mode",
    "robot",
    "controller",
    "params",
    "success",
    "collision",
    "timeout",
    "mean_time",
    "mean_score",
    "worlds",
}


def _tuned_file(tmp_path, name="t.json", **changes):
    data = {"lambda": 0.6, "tuned": ["lam"], "mode": "global-path", "lookahead": 0.5, "diameter": 0.43,
            "step": 0.1, "margin": 0.05, "scenario": "barn:1+249 more",
            "scenarios": [f"barn:{i}" for i in (1, 2, 3)]}  # fmt: skip
    data.update(changes)
    p = tmp_path / name
    p.write_text(json.dumps(data))
    return p


def test_the_results_file_has_the_issues_schema(tmp_path):
    tuned = _tuned_file(tmp_path)
    gains = _tuned_file(tmp_path, "g.json", tuned=["lam", "eta", "rho0"], mode="direct", eta=0.5, rho0=0.7)
    results, _ = barn_benchmark([barn_world(0), barn_world(6)], tuned=[tuned, gains], label="two")
    out = write_results(results, tmp_path / "barn.json")
    data = json.loads(out.read_text())
    assert not list(tmp_path.glob("*.tmp*"))  # written atomically: no temporary file is left
    assert {"speed_m_per_s", "robot_diameter", "controllers"} <= set(data)
    assert data["speed_m_per_s"] == pytest.approx(0.5) and data["robot_diameter"] == 0.43
    names = [(c["name"], c["mode"]) for c in data["controllers"]]
    assert names == [("classic-apf", "direct"), ("classic-apf", "global-path"), ("apf-vo-paper", "direct"),
                     ("apf-vo-paper", "global-path"), ("apf-vo-tuned", "global-path"),
                     ("apf-vo-tuned-gains", "direct")]  # fmt: skip
    for c in data["controllers"]:
        assert CONTROLLER_KEYS <= set(c) and c["mode"] in MODES
        assert abs(c["success"] + c["collision"] + c["timeout"] - 1.0) < 1e-12
        assert all(0.0 <= c[k] <= 1.0 for k in ("success", "collision", "timeout"))
        assert [w["world"] for w in c["worlds"]] == ["barn:0", "barn:6"]
        for w in c["worlds"]:
            assert WORLD_KEYS <= set(w) and w["outcome"] in OUTCOMES
            assert w["L_opt"] == optimal_length(int(w["world"][5:]))
    assert data["controllers"][0]["params"] == {"lam": None, "zeta": 1.0, "eta": 1.0, "rho0": 2.0}
    assert (
        data["controllers"][4]["params"]["lam"] == 0.6
        and data["controllers"][4]["params"]["lookahead"] == 0.5
    )
    assert data["controllers"][5]["params"] == {"lam": 0.6, "zeta": 1.0, "eta": 0.5, "rho0": 0.7}
    assert data["controllers"][4]["tuned_on"] == "barn:1, barn:2, barn:3"
    with pytest.raises(ValueError, match="must end in .json"):
        write_results(results, tmp_path / "barn.txt")
    text = table_text(results)
    assert "0.43 m" in text and "0.5 m/s" in text and "0.1 m per 0.2 s" in text and "within 1 m" in text
    md = table_markdown(results)
    assert md.count("\n| ") == 7 and "| apf-vo-tuned-gains | direct |" in md


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"scenarios": ["barn:6", "barn:7"]}, "tuned on 1 of the evaluated worlds \\(barn:6\\)"),
        ({"diameter": 0.3}, "tuned for another robot \\(diameter 0.3 m, not 0.43 m\\)"),
        ({"mode": "sideways"}, "mode must be one of direct, global-path"),
        ({"lambda": "x"}, "lambda must be a finite number"),
        ({"tuned": ["eta"]}, "'tuned' must list the tuned parameters, lam first"),
    ],
)
def test_tuned_values_are_refused_when_they_do_not_fit(tmp_path, changes, match):
    with pytest.raises(ValueError, match=match):
        barn_benchmark([barn_world(6)], tuned=[_tuned_file(tmp_path, **changes)])


def test_read_tuned_refuses_what_is_not_a_tune_result(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_tuned(tmp_path / "none.json")
    with pytest.raises(ValueError, match="is a directory"):
        read_tuned(tmp_path)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="is not JSON"):
        read_tuned(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1]")
    with pytest.raises(ValueError, match="expected a JSON object"):
        read_tuned(tmp_path / "list.json")
    (tmp_path / "keys.json").write_text('{"lambda": 0.5}')
    with pytest.raises(ValueError, match=r"missing the key\(s\) \['mode', 'tuned'"):
        read_tuned(tmp_path / "keys.json")
    c = read_tuned(_tuned_file(tmp_path))
    assert (c.name, c.mode, c.lam, c.lookahead, c.tuned_for) == (
        "apf-vo-tuned",
        "global-path",
        0.6,
        0.5,
        (0.43, 0.1, 0.05),
    )


# -- the headroom, BARN's DWA -----------------------------------------------------------------------------


def test_the_headroom_of_a_lam_per_world():
    worlds = [barn_world(w) for w in (0, 6, 12)]
    h = lambda_headroom(worlds, mode="global-path", resolution=0.5, tuned=0.6)
    run = run_benchmark(worlds, [Controller(f"{lam}", "global-path", lam) for lam in (0.0, 0.5, 1.0, 0.6)])
    ok = np.array([[w["outcome"] == "succeeded" for w in per] for per in run.worlds])
    score = np.array([[w["score"] for w in per] for per in run.worlds])
    assert h["per_world"]["success"] == ok[:3].any(axis=0).mean()
    assert h["per_world"]["mean_score"] == pytest.approx(score[:3].max(axis=0).mean())
    assert h["single_by_score"]["mean_score"] == pytest.approx(score[:3].mean(axis=1).max())
    assert h["single_by_success"]["success"] == ok[:3].mean(axis=1).max()
    assert h["tuned"]["lam"] == 0.6 and h["tuned"]["mean_score"] == pytest.approx(score[3].mean())
    for k in ("single_by_success", "single_by_score", "single_by_F", "tuned"):
        assert (
            h[k]["success"] <= h["per_world"]["success"]
            and h[k]["mean_score"] <= h["per_world"]["mean_score"]
        )
        if h[k]["regret"] is not None:
            assert h[k]["regret"] >= 0.0


def test_barns_dwa_log():
    log = dwa_log()
    assert [w["world"] for w in log["worlds"]] == [f"barn:{i}" for i in BARN_TEST_WORLDS]
    assert all(w["runs"] == 10 for w in log["worlds"])
    # the log's own figures (as BARN's report_test.py averages them): 425 successes, 28 collisions and 47
    # timeouts in 500 runs
    assert (log["success"], log["collision"], log["timeout"]) == pytest.approx((0.85, 0.056, 0.094))
    assert log["mean_time"] == pytest.approx(34.0925, abs=1e-4)
    assert log["published"]["success"] == 0.88 and log["published"]["mean_score"] == 0.1693
    w0 = log["worlds"][0]  # world 0: 8 successes (mean 35.31 s), a collision, a timeout
    assert (w0["world"], w0["success"], w0["collision"], w0["timeout"]) == ("barn:0", 0.8, 0.1, 0.1)
    assert w0["mean_time"] == pytest.approx(35.306625)
    w264 = log["worlds"][BARN_TEST_WORLDS.index(264)]  # world 264: no success in 10 runs
    assert (w264["success"], w264["mean_time"], w264["mean_score"]) == (0.0, None, 0.0)


# -- the command --------------------------------------------------------------------------------------------


def test_the_barn_command(capsys, tmp_path):
    tuned = _tuned_file(tmp_path)
    argv = ["barn", "--scenario", "barn:0", "--scenario", "barn:6", "--tuned", str(tuned),
            "--out", str(tmp_path / "r.json"), "--markdown", str(tmp_path / "r.md"),
            "--figure", str(tmp_path / "r.png"), "--figure-worlds", "barn:6"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith("2 worlds (barn:0, barn:6); the robot a disc of 0.43 m")
    data = json.loads((tmp_path / "r.json").read_text())
    assert len(data["controllers"]) == 5 and data["command"].startswith("vo-gym barn --scenario barn:0")
    ref, _ = barn_benchmark([barn_world(0), barn_world(6)], tuned=[tuned])
    for a, b in zip(data["controllers"], ref["controllers"]):
        assert a["worlds"] == json.loads(json.dumps(b["worlds"]))
    assert (tmp_path / "r.md").read_text().startswith("2 worlds") and (tmp_path / "r.png").stat().st_size > 0
    assert main(["barn", "--scenario", "barn:6", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["controllers"][3]["worlds"][0]["outcome"] == "succeeded"


@pytest.mark.slow
def test_the_barn_command_on_barn_test_with_dwa_and_headroom(capsys, tmp_path):
    assert main(["barn", "--dwa", "--headroom", "0.25", "--out", str(tmp_path / "r.json")]) == 0
    data = json.loads((tmp_path / "r.json").read_text())
    assert [w["world"] for w in data["controllers"][0]["worlds"]] == [f"barn:{i}" for i in BARN_TEST_WORLDS]
    assert data["reference"]["name"] == "barn-dwa" and len(data["headroom"]) == 2


# -- the shipped results and their pages ---------------------------------------------------------------


def test_the_shipped_results_and_docs_barn_agree(repo_root):
    from vo_gym.agents.benchmarks.report import (
        disagreement_pairs,
        disagreements_markdown,
        drive_table_markdown,
        failures_markdown,
        headroom_markdown,
        results_markdown,
    )

    data = json.loads((repo_root / "docs/results/barn.json").read_text())
    maps = json.loads((repo_root / "docs/results/barn-maps.json").read_text())
    assert data["speed_m_per_s"] == 0.5 and data["robot_diameter"] == 0.43
    names = [(c["robot"], c["name"], c["mode"]) for c in data["controllers"]]
    for name in ("classic-apf", "apf-vo-paper", "apf-vo-tuned", "apf-vo-tuned-gains"):
        assert ("holonomic", name, "direct") in names and ("holonomic", name, "global-path") in names
    for name in ("classic-apf", "apf-vo-paper", "apf-vo-tuned-gains"):  # the diff-drive Jackal
        assert ("diff-drive", name, "direct") in names and ("diff-drive", name, "global-path") in names
    for name in ("dwa-barn", "dwa-tuned"):
        assert ("diff-drive", name, "global-path") in names
    assert data["diff_drive"]["protocol"]["period"] == 0.05
    for c in data["controllers"]:
        assert CONTROLLER_KEYS <= set(c) and c["controller"] in ("apf", "apf-vo", "dwa")
        assert [w["world"] for w in c["worlds"]] == [f"barn:{i}" for i in BARN_TEST_WORLDS]
        if c["name"].startswith("apf-vo-tuned") or c["name"] == "dwa-tuned":  # never the test worlds
            want = "barn-train (250 worlds)" if c["robot"] == "holonomic" else "barn-train, every 5th world"
            assert c["tuned_on"].startswith(want)
    page = (repo_root / "docs/barn.md").read_text()
    blocks = [table_markdown(data), failures_markdown(data), headroom_markdown(data),
              drive_table_markdown(data), disagreements_markdown(data, disagreement_pairs(data))]  # fmt: skip
    for block in blocks + [table_markdown(maps), failures_markdown(maps), drive_table_markdown(maps)]:
        assert block in page
    assert data["command"] in page and maps["command"] in page
    assert (repo_root / "docs/results/barn.md").read_text() == results_markdown(data)
