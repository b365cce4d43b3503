"""Tuning the differential-drive robot's controllers (DriveObjective: the APF's lam and gains, DWA's
weights) and the diff-drive rows of the BARN benchmark (vo-gym barn --diff-drive): the objective's scores
against the rollout's, DWA's weights reaching the controller, the results' schema, bad input."""

import json

import numpy as np
import pytest

from vo_gym.agents.benchmarks.barn import (
    DriveController,
    barn_benchmark,
    default_drive_controllers,
    read_tuned,
    run_drive_benchmark,
    run_outcome,
    write_results,
)
from vo_gym.agents.benchmarks.report import (
    disagreements,
    drive_table_markdown,
    results_markdown,
    table_markdown,
)
from vo_gym.agents.tuning import get_tuner
from vo_gym.agents.tuning.objective import DriveObjective, Objective, Param, parse_params
from vo_gym.app.cli import main
from vo_gym.core.algorithm2 import penalised_fitness
from vo_gym.core.barn import barn_world
from vo_gym.core.config import FieldConfig, RobotConfig
from vo_gym.core.diffdrive import make_state
from vo_gym.core.drive import drive_rollout
from vo_gym.core.dwa import DWAConfig, dwa_command
from vo_gym.core.scenarios import Scenario

DISC = RobotConfig(diameter=0.43, step=0.025, margin=0.05)
#: a post 0.25 m to the right of the straight line to the goal: inside DWA's inflation radius (0.3 m) of a
#: robot that drives straight, outside it for one that turns left at once
POST = Scenario(name="post", start=(0.0, 0.0), goal=(3.0, 0.0), centers=[(0.6, -0.35)], radii=[0.1])
WALLED = Scenario(name="walled", start=(0.0, 0.0), goal=(2.5, 0.5), centers=[(1.2, 0.2)], radii=[0.3])


def _post_clearance(x, y):
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return np.hypot(x - 0.6, y + 0.35) - 0.1


# -- the objective ------------------------------------------------------------------------------------


@pytest.mark.parametrize("controller", ["apf", "dwa"])
def test_the_objectives_scores_are_the_rollouts(controller):
    scs = (POST, WALLED)
    if controller == "apf":
        obj = DriveObjective(scs, DISC, "lam,eta", time_limit=20.0)
        X = np.array([[0.5, 1.0], [0.1, 3.0], [0.9, 0.2]])
        ref = drive_rollout(
            [sc for sc in scs for _ in X], "apf", lam=np.tile(X[:, 0], 2),
            field=[sc.field_config.replace(eta=float(e)) for sc in scs for e in X[:, 1]],
            time_limit=20.0, record_paths=False,
        )  # fmt: skip
    else:
        obj = DriveObjective(scs, DISC, controller="dwa", time_limit=20.0)
        X = np.array([[0.75, 1.0, 0.1], [0.1, 3.0, 0.01]])
        cfgs = [DWAConfig(pdist_scale=p, gdist_scale=g, occdist_scale=o) for p, g, o in X]
        ref = drive_rollout(
            [sc for sc in scs for _ in X], "dwa", dwa=[c for _ in scs for c in cfgs], time_limit=20.0,
            record_paths=False,
        )  # fmt: skip
    ev = obj.evaluate(X)
    B = len(X)
    np.testing.assert_array_equal(ev.per_scenario["score"], penalised_fitness(ref).reshape(2, B))
    np.testing.assert_array_equal(ev.per_scenario["fitness"], ref.fitness.reshape(2, B))
    np.testing.assert_array_equal(ev.per_scenario["reached"], ref.reached.reshape(2, B))
    np.testing.assert_array_equal(ev.score, penalised_fitness(ref).reshape(2, B).mean(axis=0))
    assert obj.robot.step == 0.025 and obj.mode == "direct"


def test_equal_gains_on_different_worlds_are_one_group_of_the_rollout():
    obj = DriveObjective((POST, WALLED), DISC, "lam,eta", time_limit=5.0)
    res = obj.rollouts(np.array([[0.5, 1.0], [0.2, 1.0], [0.5, 2.0]]))
    assert [f.eta for f in res.distinct_fields] == [1.0, 2.0]  # two gains, whichever the world


def test_the_failure_score_of_a_drive_rollout_is_the_planners_rule():
    # a budget of 2 s: the robot stops 1 m along a 3 m line, 2 m short of the goal
    r = drive_rollout(Scenario(name="free", start=(0.0, 0.0), goal=(3.0, 0.0)), "apf", time_limit=2.0)
    assert not r.reached[0] and r.distance[0] == 3.0
    left = 3.0 - r.end[0, 0]
    assert penalised_fitness(r, 1000.0)[0] == pytest.approx(1000.0 * (1.0 + left / 3.0))


def test_a_tuned_tracking_gain_is_one_rollout_per_gain():
    obj = DriveObjective((WALLED,), DISC, "lam,gain", time_limit=20.0)
    X = np.array([[0.5, 1.0], [0.5, 6.0], [0.2, 1.0]])
    ev = obj.evaluate(X)
    from vo_gym.core.diffdrive import TrackingConfig

    for b, (lam, gain) in enumerate(X):
        one = drive_rollout(WALLED, "apf", lam=lam, tracking=TrackingConfig(gain=gain), time_limit=20.0)
        assert ev.per_scenario["fitness"][0, b] == one.fitness[0]
    assert ev.per_scenario["fitness"][0, 0] != ev.per_scenario["fitness"][0, 1]  # the gain changes the path


def test_dwas_tuned_weights_reach_the_controller():
    # hand-checked: with occdist 0 the straight trajectory wins (end point on the line, 2 m from the goal:
    # cost pdist 0 + gdist 1 x 2 = 2); with occdist 0.1 its inflation cost 0.1 x 252 exp(-10 (0.25 - 0.215))
    # = 17.8 makes the first left turn (3/19 rad/s), which passes 0.3 m from the post, the cheapest
    obj = DriveObjective((POST,), DISC, (Param("occdist", 0.0, 1.0),), controller="dwa")
    cfg0, cfg1 = obj.dwa_configs(np.array([[0.0], [0.1]]))
    assert (cfg0.occdist_scale, cfg1.occdist_scale) == (0.0, 0.1)
    assert cfg0.replace(occdist_scale=0.1) == cfg1 == DWAConfig(occdist_scale=0.1)  # BARN's otherwise
    s = make_state(0.0, 0.0, 0.0, 0.5, 0.0)
    v, w, info = dwa_command(s, cfg0, [3.0, 0.0], None, _post_clearance)
    assert (float(v), float(w), float(info["cost"][0])) == (0.5, 0.0, 2.0)
    v, w, info = dwa_command(s, cfg1, [3.0, 0.0], None, _post_clearance)
    assert float(v) == 0.5 and float(w) == pytest.approx(3 / 19 * 1.0)
    assert 0.1 * 252 * np.exp(-10 * (0.25 - 0.215)) == pytest.approx(17.76, abs=0.01)
    # and in the objective's rollouts: the first period's turn rate (from rest: the window's first step)
    r = obj.rollouts(np.array([[0.0], [0.1]]), record_paths=True)
    assert r.poses(0)[1, 4] == 0.0 and r.poses(1)[1, 4] > 0.0


def test_a_cma_tuning_of_dwa_runs_through_the_tuners_interface():
    obj = DriveObjective((WALLED,), DISC, controller="dwa", time_limit=20.0)
    res = get_tuner("cma", seed=0, progress=False).tune(obj, 4)
    assert res.n_evaluations == 4 and set(res.best_params) == {"pdist", "gdist", "occdist"}
    assert res.summary()["lambda"] is None
    best = obj.evaluate(obj.as_array(res.best_params).reshape(1, -1))
    assert best.score[0] == res.best.score


def test_params_belong_to_their_controller():
    assert [p.name for p in parse_params("occdist,pdist", controller="dwa")] == ["pdist", "occdist"]
    assert [p.name for p in parse_params(None, controller="dwa")] == ["pdist", "gdist", "occdist"]
    with pytest.raises(ValueError, match=r"params \['lam'\] are not parameters of controller 'dwa'"):
        parse_params("lam,pdist", controller="dwa")
    with pytest.raises(ValueError, match="are not parameters of controller 'apf'"):
        parse_params("lam,pdist")
    with pytest.raises(ValueError, match="controller must be one of apf, dwa"):
        parse_params("lam", controller="teb")
    with pytest.raises(ValueError, match="tracking gain is a parameter of the differential-drive robot"):
        Objective((WALLED,), DISC, "lam,gain")
    with pytest.raises(ValueError, match="field applies to controller='apf' only"):
        DriveObjective((WALLED,), DISC, controller="dwa", field=FieldConfig())
    with pytest.raises(ValueError, match="dwa applies to controller='dwa' only"):
        DriveObjective((WALLED,), DISC, dwa=DWAConfig())
    with pytest.raises(ValueError, match="time_limit must be"):
        DriveObjective((WALLED,), DISC, time_limit=-1.0)


# -- the benchmark ------------------------------------------------------------------------------------


def test_the_diff_drive_rows_and_their_schema(tmp_path):
    results, run = barn_benchmark([barn_world(0), barn_world(6)], diff_drive=True, label="two")
    rows = results["controllers"]
    assert [(c["robot"], c["controller"]) for c in rows] == (
        [("holonomic", "apf")] * 2 + [("holonomic", "apf-vo")] * 2 + [("diff-drive", "apf")] * 2
        + [("diff-drive", "apf-vo")] * 2 + [("diff-drive", "dwa")]
    )  # fmt: skip
    assert [c["name"] for c in rows[4:]] == ["classic-apf"] * 2 + ["apf-vo-paper"] * 2 + ["dwa-barn"]
    dd = results["diff_drive"]
    assert dd["protocol"]["period"] == 0.05 and dd["speed_m_per_s"] == 0.5 and dd["robot"]["diameter"] == 0.43
    keys = {"world", "outcome", "time", "score", "length", "L_opt", "min_clearance", "F", "decision_us"}
    for c in rows[4:]:
        assert c["decision_us"] > 0 and c["step_us"] > 0
        for w in c["worlds"]:
            assert keys <= set(w) and w["outcome"] in ("succeeded", "collided", "timeout")
            assert w["time"] == pytest.approx(round(w["time"] / 0.05) * 0.05)  # whole periods
    # the outcomes are the rollout's own: run_outcome on its positions, its contacts
    drun = run.extra["drive_run"]
    for c in range(len(drun.controllers)):
        for w, sc in enumerate(drun.scenarios):
            res, i = drun.rollouts[c], drun.firsts[c] + w
            rec = drun.worlds[c][w]
            assert rec["outcome"] == run_outcome(res.path(i), sc, drun.robot, drun.protocol)[0]
            assert (rec["outcome"] == "collided") <= bool(res.collided[i])
    out = write_results(results, tmp_path / "r.json")
    data = json.loads(out.read_text())
    assert data["controllers"][8]["params"]["pdist_scale"] == 0.75 and data["controllers"][8]["mode"] == (
        "global-path"
    )
    assert drive_table_markdown(data) in results_markdown(data)
    assert "diff-drive" not in table_markdown(data).split("\n", 1)[1]  # the holonomic table: its rows
    d = disagreements(data, ("apf-vo-paper", "global-path"), ("dwa-barn", "global-path"))
    assert set(d) == {"a_only", "b_only"}


def test_the_same_controller_in_the_benchmark_and_the_objective():
    sc = barn_world(6)
    ctrl = DriveController("dwa-x", "global-path", None, controller="dwa", dwa=(("pdist_scale", 2.0),))
    run = run_drive_benchmark([sc], [ctrl])
    budget = run.protocol.budget(run.robot)  # 2041 periods: 100 s and the last metre
    obj = DriveObjective((sc,), DISC, "pdist", controller="dwa", guide="plan", time_limit=budget * 0.05)
    r = obj.rollouts(np.array([[2.0]]), record_paths=True)
    np.testing.assert_array_equal(r.path(0), run.path(0, 0))


def test_diff_drive_controllers_refuse_what_does_not_fit():
    with pytest.raises(ValueError, match="DWA takes no lam"):
        DriveController("x", "global-path", 0.5, controller="dwa")
    with pytest.raises(ValueError, match="DWA follows the global path"):
        DriveController("x", "direct", None, controller="dwa")
    with pytest.raises(ValueError, match="pdist_scale must be"):
        DriveController("x", "global-path", None, controller="dwa", dwa=(("pdist_scale", -1.0),))
    assert [c.kind for c in default_drive_controllers()] == ["apf", "apf", "apf-vo", "apf-vo", "dwa"]


def _tune_json(tmp_path, capsys, *extra):
    argv = ["tune", "--robot", "diff-drive", "--scenario", "barn:1", "--guide", "global-path", "--method",
            "cma", "--budget", "2", "--time-limit", "40", "--json", "--no-progress", *extra]  # fmt: skip
    assert main(argv) == 0
    out = tmp_path / ("t" + "-".join(extra).replace(",", "_") + ".json")
    out.write_text(capsys.readouterr().out)
    return out


@pytest.mark.slow
def test_tuned_files_of_both_controllers_become_rows(tmp_path, capsys):
    dwa = _tune_json(tmp_path, capsys, "--controller", "dwa", "--params", "pdist,gdist,occdist")
    apf = _tune_json(tmp_path, capsys, "--params", "lam,eta")
    data = json.loads(dwa.read_text())
    assert data["robot"] == "diff-drive" and data["controller"] == "dwa" and data["lambda"] is None
    assert data["dwa"]["pdist_scale"] == data["pdist"] and "lookahead" not in data
    c = read_tuned(dwa)
    assert c.name == "dwa-tuned" and dict(c.dwa)["gdist_scale"] == data["gdist"] and c.tuned_on == ("barn:1",)
    a = read_tuned(apf)
    assert (
        a.name == "apf-vo-tuned-gains"
        and a.controller == "apf"
        and a.lam == json.loads(apf.read_text())["lambda"]
    )
    results, _ = barn_benchmark([barn_world(6)], tuned=[dwa, apf], diff_drive=True)
    assert [c["name"] for c in results["controllers"][-2:]] == ["dwa-tuned", "apf-vo-tuned-gains"]
    with pytest.raises(ValueError, match="tuned on 1 of the evaluated worlds"):
        barn_benchmark([barn_world(1)], tuned=[dwa], diff_drive=True)
    with pytest.raises(ValueError, match="tuned for the diff-drive robot: add --diff-drive"):
        barn_benchmark([barn_world(6)], tuned=[dwa])


# -- the command line ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["tune", "--controller", "dwa", "--scenario", "barn:1", "--diameter", "0.4", "--step", "0.1",
          "--margin", "0.05"], "--controller dwa drives the differential-drive robot: add --robot"),
        (["tune", "--robot", "diff-drive", "--step", "0.1"], "--step is the holonomic robot's"),
        (["tune", "--scenario", "barn:1", "--diameter", "0.4", "--margin", "0.05"],
         "the holonomic robot needs --step"),
        (["tune", "--robot", "wheeled"], "--robot must be one of holonomic, diff-drive"),
        (["tune", "--robot", "diff-drive", "--controller", "dwa", "--params", "lam"],
         "params ['lam'] are not parameters of controller 'dwa'"),
        (["tune", "--robot", "diff-drive", "--time-limit", "0"], "--time-limit must be a finite number > 0"),
        (["tune", "--diameter", "0.4", "--step", "0.1", "--margin", "0.05", "--time-limit", "9"],
         "--time-limit is for --robot diff-drive"),
        (["tune", "--robot", "diff-drive", "--every", "0"], "--every must be a whole number >= 1"),
        (["barn", "--scenario", "barn:0", "--figure-disagree", "x.png"], "add --diff-drive"),
        (["barn", "--scenario", "barn:0", "--diff-drive", "--figure-disagree", "x.jpg"],
         "--figure-disagree must name a .png file"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
