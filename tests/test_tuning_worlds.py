"""Tuning on real worlds: the objective, the λ report and the commands on BARN's sets and on maps with seeded
start-goal pairs, straight to the goal and along a global path; each against the planner's own rollouts."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vo_gym.agents.tuning.objective import (
    MAX_PAIRS,
    Objective,
    build_scenarios,
    describe_scenario,
    lambda_report,
    parse_params,
)
from vo_gym.app.cli import main
from vo_gym.core.algorithm2 import acceptable, penalised_fitness
from vo_gym.core.barn import BARN_TEST_WORLDS, BARN_TRAIN_WORLDS, barn_world
from vo_gym.core.config import FieldConfig, RobotConfig
from vo_gym.core.maps import map_scenario
from vo_gym.core.planner import rollout

JACKAL = RobotConfig(diameter=0.43, step=0.1, margin=0.05)
JACKAL_ARGS = ["--diameter", "0.43", "--step", "0.1", "--margin", "0.05"]
WORLDS = ["barn:0", "barn:6"]


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


# -- the objective ------------------------------------------------------------------------------------


@pytest.mark.parametrize("guide", [None, "plan"])
def test_the_objective_on_worlds_equals_each_worlds_own_rollout(guide):
    obj = Objective(WORLDS, JACKAL, parse_params("lam,eta,rho0"), guide=guide)
    X = np.array([[0.3, 1.0, 0.5], [0.7, 2.0, 1.0], [0.5, 1.0, 0.5]])
    ev = obj.evaluate(X)
    assert len(obj.rollouts(X)) == len(WORLDS) * len(X)  # one call: every candidate on every world
    for s, name in enumerate(WORLDS):
        for b, (lam, eta, rho0) in enumerate(X):
            one = rollout(name, JACKAL, [lam], field=FieldConfig(eta=eta, rho0=rho0), guide=guide)
            assert ev.per_scenario["score"][s, b] == penalised_fitness(one)[0]
            assert ev.per_scenario["ok"][s, b] == acceptable(one)[0]
            assert ev.per_scenario["fitness"][s, b] == one.fitness[0]
    assert np.array_equal(ev.score, ev.per_scenario["score"].mean(axis=0))
    assert obj.mode == ("direct" if guide is None else "global-path")


def test_the_lookahead_is_a_parameter_along_a_global_path():
    obj = Objective(WORLDS[:1], JACKAL, parse_params("lam,lookahead"), guide="plan")
    assert obj.names == ("lam", "lookahead")
    ev = obj.evaluate(np.array([[0.5, 0.3], [0.5, 1.2]]))
    for b, look in enumerate((0.3, 1.2)):
        one = rollout("barn:0", JACKAL, [0.5], guide="plan", lookahead=look)
        assert ev.per_scenario["score"][0, b] == penalised_fitness(one)[0]
    fixed = Objective(WORLDS[:1], JACKAL, guide="plan", lookahead=1.2).evaluate([[0.5]])
    assert fixed.score[0] == ev.score[1]
    with pytest.raises(ValueError, match="the lookahead is a parameter of the mode along a global path"):
        Objective(WORLDS[:1], JACKAL, parse_params("lam,lookahead"))
    with pytest.raises(ValueError, match="guide must be None"):
        Objective(WORLDS[:1], JACKAL, guide="global-path")
    with pytest.raises(ValueError, match="lookahead must be"):
        Objective(WORLDS[:1], JACKAL, guide="plan", lookahead=0.0)


def test_the_objective_takes_barn_sets_and_describes_worlds_by_digest():
    test = Objective("barn-test", JACKAL)
    assert [sc.name for sc in test.scenarios] == [f"barn:{i}" for i in BARN_TEST_WORLDS]
    train = Objective(["barn-train"], JACKAL)
    assert len(train.scenarios) == len(BARN_TRAIN_WORLDS) == 250
    d = describe_scenario(barn_world(0))
    assert set(d) == {"name", "obstacles", "sha1"} and d["name"] == "barn:0" and d["obstacles"] == 209
    assert describe_scenario(barn_world(0)) == d  # cached, and the same for the same world
    assert "obstacles" in describe_scenario(build_scenarios("paper-a3")[0])  # a small one: its file format
    a = Objective(WORLDS, JACKAL)
    assert a.fingerprint() != Objective(WORLDS, JACKAL, guide="plan").fingerprint()
    assert a.fingerprint() == Objective(WORLDS, JACKAL).fingerprint()
    # a study of the paper's objective keeps its fingerprint: no key of the mode straight to the goal
    assert "guide" not in Objective("paper-a3", JACKAL).describe()


def test_map_pairs_are_the_seeded_map_scenarios():
    scs = build_scenarios(["map:turtlebot3_world", "paper-a3"], pairs=3, pair_seed=2, min_clearance=0.4)
    assert [sc.name for sc in scs] == [f"map:turtlebot3_world#{k}" for k in (2, 3, 4)] + ["paper-a3"]
    for k, sc in zip((2, 3, 4), scs):
        ref = map_scenario("turtlebot3_world", seed=k, min_clearance=0.4)
        np.testing.assert_array_equal(sc.start, ref.start)
        np.testing.assert_array_equal(sc.goal, ref.goal)
        np.testing.assert_array_equal(sc.groups, ref.groups)
    given = build_scenarios("map:turtlebot3_world", start=[-1.5, -0.5], goal=[1.5, 0.5])
    assert given[0].start.tolist() == [-1.5, -0.5] and given[0].goal.tolist() == [1.5, 0.5]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"scenarios": "paper-a3", "pairs": 3}, "pairs apply to a map scenario"),
        ({"scenarios": "barn-test", "start": [0, 0], "goal": [1, 1]}, "start and goal apply to a map"),
        ({"scenarios": "map:depot", "pairs": 2, "start": [0, 0]}, "give pairs, or a start and a goal"),
        ({"scenarios": "map:depot", "start": [0, 0]}, "start and goal must be given together"),
        ({"scenarios": "map:depot", "pairs": MAX_PAIRS + 1}, "pairs must be at most MAX_PAIRS"),
        ({"scenarios": "map:depot", "pairs": 0}, "pairs must be"),
        ({"scenarios": "map:depot", "start": [100.0, 0.0], "goal": [1, 1]}, "lies outside the map"),
    ],
)
def test_bad_scenario_sets(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_scenarios(**kwargs)


def test_lambda_report_on_worlds_equals_each_worlds_rollout():
    lams = [0.2, 0.6]
    rows = lambda_report(lams, JACKAL, build_scenarios(WORLDS), guide="plan", lookahead=0.8)
    res = [rollout(w, JACKAL, lams, guide="plan", lookahead=0.8, record_paths=False) for w in WORLDS]
    for j, row in enumerate(rows):
        ok = [bool(acceptable(r)[j]) for r in res]
        assert row["success_rate"] == np.mean(ok)
        assert row["collision_rate"] == np.mean([bool(r.collided[j]) for r in res])
        if any(ok):
            assert row["mean_fitness"] == pytest.approx(np.mean([r.fitness[j] for r, o in zip(res, ok) if o]))


# -- the commands ---------------------------------------------------------------------------------------


def test_tune_on_worlds_along_a_global_path(capsys):
    out = _json(
        capsys,
        ["tune", *JACKAL_ARGS, *sum((["--scenario", w] for w in WORLDS), []), "--guide", "global-path",
         "--lookahead", "0.8", "--resolution", "0.25", "--json"],
    )  # fmt: skip
    assert out["mode"] == "global-path" and out["lookahead"] == 0.8 and out["tuned"] == ["lam"]
    assert out["scenarios"] == WORLDS and out["evaluations"] == 5
    obj = Objective(WORLDS, JACKAL, guide="plan", lookahead=0.8)
    ev = obj.evaluate(np.array([[0.0], [0.25], [0.5], [0.75], [1.0]]))
    assert out["lambda"] == [0.0, 0.25, 0.5, 0.75, 1.0][int(np.argmin(ev.score))]
    assert out["fitness"] == pytest.approx(float(ev.score.min()), rel=1e-12)


def test_check_lambda_on_a_set_and_on_map_pairs(capsys):
    out = _json(capsys, ["check-lambda", "--scenario", "barn:0", "--lam", "0.5", *JACKAL_ARGS, "--json"])
    assert out["mode"] == "direct" and out["results"][0]["scenarios"] == 1
    out = _json(
        capsys,
        ["check-lambda", "--scenario", "map:turtlebot3_world", "--pairs", "3", "--lam", "0.5,0.9",
         "--guide", "global-path", *JACKAL_ARGS, "--json"],
    )  # fmt: skip
    assert out["mode"] == "global-path" and out["lookahead"] == 0.5
    assert out["scenarios"] == "map:turtlebot3_world (3 scenarios)"
    scs = build_scenarios("map:turtlebot3_world", pairs=3, min_clearance=0.3)  # at least 0.3 m
    ref = lambda_report([0.5, 0.9], JACKAL, scs, guide="plan")
    assert out["results"] == ref


def test_table_on_a_world_along_a_global_path(capsys, tmp_path):
    argv = ["table", "--diameters", "0.43", "--steps", "0.1", "--margins", "0.05", "--scenario", "barn:6",
            "--guide", "global-path", "--resolution", "0.25", "--out", str(tmp_path / "t"), "--no-plot",
            "--workers", "1"]  # fmt: skip
    assert main(argv) == 0
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["settings"]["objective"]["guide"] == "plan"
    row = data["rows"][0]
    ev = Objective(["barn:6"], JACKAL, guide="plan").evaluate(np.array([[0.0], [0.25], [0.5], [0.75], [1.0]]))
    assert row["lambda"] == [0.0, 0.25, 0.5, 0.75, 1.0][int(np.argmin(ev.score))]


@pytest.mark.extra("tune")
@pytest.mark.parametrize("method", ["cma", "tpe"])
def test_tuners_on_worlds_tune_lam_gains_and_lookahead(capsys, method):
    argv = ["tune", *JACKAL_ARGS, "--scenario", "barn:6", "--guide", "global-path", "--method", method,
            "--params", "lam,eta,rho0,lookahead", "--budget", "12", "--json"]  # fmt: skip
    out = _json(capsys, argv)
    assert out["tuned"] == ["lam", "eta", "rho0", "lookahead"] and out["evaluations"] == 12
    assert 0.1 <= out["lookahead"] <= 2.0 and 0.5 <= out["rho0"] <= 4.0
    obj = Objective(["barn:6"], JACKAL, parse_params("lam,eta,rho0,lookahead"), guide="plan")
    best = obj.evaluate([[out["lambda"], out["eta"], out["rho0"], out["lookahead"]]])
    assert out["fitness"] == pytest.approx(float(best.score[0]), rel=1e-12)


@pytest.mark.slow
def test_tune_on_barn_train_is_algorithm2_over_the_set(capsys):
    from vo_gym.core.algorithm2 import algorithm2_set

    out = _json(capsys, ["tune", *JACKAL_ARGS, "--scenario", "barn-train", "--resolution", "0.1", "--json"])
    ref = algorithm2_set(JACKAL, "barn-train", resolution=0.1)
    assert out["n_scenarios"] == 250 and out["lambda"] == ref.lam
    assert out["fitness"] == pytest.approx(float(ref.score[ref.index]), rel=1e-12)
