"""The tuners (grid, GA, TPE, GP, CMA-ES, NSGA-II) find the dense grid's optimum within their budget, repeat
themselves for a seed and report the same keys; the objective they minimise groups, averages and penalises
as documented; Optuna studies resume and refuse another objective; no tuner returns a colliding lambda."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vo_gym.agents.tuning.base import get_tuner, tuner_names
from vo_gym.agents.tuning.grid import GridTuner
from vo_gym.agents.tuning.nsga2 import pareto_front
from vo_gym.agents.tuning.objective import (
    PARAMETERS,
    Objective,
    Param,
    build_scenarios,
    lambda_report,
    parse_bounds,
    parse_params,
)
from vo_gym.agents.tuning.plots import plot_pareto
from vo_gym.app.commands.tune import METHODS
from vo_gym.core.algorithm2 import algorithm2, penalised_fitness
from vo_gym.core.config import FieldConfig, RobotConfig
from vo_gym.core.planner import rollout
from vo_gym.core.scenarios import Scenario

#: the tuners other than the grid need the tune extra
TUNE = pytest.mark.extra("tune")


@pytest.fixture(scope="module")
def a3(paper_robot) -> Objective:
    return Objective(("paper-a3",), paper_robot)


@pytest.fixture(scope="module")
def dense_optimum(paper_robot) -> float:
    """The dense-grid optimum of paper-a3 for (0.3, 0.113, 0.1): 0.46 at resolution 0.005."""
    g = algorithm2(paper_robot, "paper-a3", resolution=0.005)
    assert g.lam == pytest.approx(0.46)
    return g.lam


def _same_history(a, b) -> bool:
    return [(t.params, t.score) for t in a.history] == [(t.params, t.score) for t in b.history]


# -- each tuner finds the dense-grid optimum within its default budget -------------------------------
@pytest.mark.parametrize(
    "method, seeds",
    [
        ("grid", [None]),
        pytest.param("ga", [0, 1, 2], marks=TUNE),
        pytest.param("tpe", [0, 1, 2], marks=TUNE),
        pytest.param("cma", [0, 1, 2], marks=TUNE),
        pytest.param("nsga2", [0, 1, 2], marks=TUNE),
        pytest.param("gp", [0, 1], marks=TUNE),
    ],
)
def test_each_tuner_finds_the_dense_grid_optimum(paper_robot, a3, dense_optimum, method, seeds):
    for seed in seeds:
        tuner = get_tuner(method) if seed is None else get_tuner(method, seed=seed)
        res = tuner.tune(a3)
        assert res.n_evaluations == tuner.default_budget(1)
        assert abs(res.lam - dense_optimum) <= 0.01, (method, seed, res.lam)
        assert res.best.success == 1.0
        # the best score is F of the core planner at that lam
        f = rollout("paper-a3", paper_robot, [res.lam], record_paths=False).fitness[0]
        assert res.best.score == pytest.approx(f, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["ga", "tpe", "gp", "cma", "nsga2"])
@pytest.mark.extra("tune")
def test_each_tuner_finds_the_optimum_for_more_seeds(a3, dense_optimum, method):
    for seed in range(3, 8):
        res = get_tuner(method, seed=seed).tune(a3)
        assert abs(res.lam - dense_optimum) <= 0.01, (method, seed, res.lam)


def test_grid_tuner_is_algorithm2(paper_robot, a3):
    g = algorithm2(paper_robot, "paper-a3", resolution=0.01)
    res = get_tuner("grid").tune(a3)
    assert res.n_evaluations == 101 and res.lam == g.lam and res.best.score == g.fitness
    assert np.array_equal([t.params["lam"] for t in res.history], g.grid)
    fine = GridTuner(resolution=0.005).tune(a3)
    assert fine.n_evaluations == 201 and fine.lam == pytest.approx(0.46)
    assert get_tuner("grid").tune(a3, budget=201).lam == pytest.approx(0.46)
    with pytest.raises(ValueError, match="more than the budget"):
        GridTuner(resolution=0.001).tune(a3, budget=100)


def test_grid_over_several_parameters_is_factorial(paper_robot):
    obj = Objective(("paper-a3",), paper_robot, parse_params("lam,eta"))
    res = get_tuner("grid").tune(obj, budget=30)  # 5 points per axis
    X = np.array([[t.params["lam"], t.params["eta"]] for t in res.history])
    assert len(X) == 25 and len(np.unique(X[:, 0])) == 5 and len(np.unique(X[:, 1])) == 5
    assert np.allclose(sorted(np.unique(X[:, 1])), np.geomspace(0.1, 10, 5))
    with pytest.raises(ValueError, match="at least 4"):
        get_tuner("grid").tune(obj, budget=3)


# -- seeding --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["ga", "tpe", "cma", "nsga2"])
@pytest.mark.extra("tune")
def test_same_seed_same_history(a3, method):
    a = get_tuner(method, seed=7).tune(a3, budget=40)
    b = get_tuner(method, seed=7).tune(a3, budget=40)
    c = get_tuner(method, seed=8).tune(a3, budget=40)
    assert _same_history(a, b)
    assert not _same_history(a, c)


@pytest.mark.extra("tune")
def test_gp_same_seed_same_history(a3):
    a = get_tuner("gp", seed=3).tune(a3, budget=14)
    b = get_tuner("gp", seed=3).tune(a3, budget=14)
    assert _same_history(a, b)


@pytest.mark.extra("tune")
def test_cma_leaves_numpy_global_state_alone(a3):
    np.random.seed(123)
    expected = np.random.random()
    np.random.seed(123)
    get_tuner("cma", seed=0).tune(a3, budget=20)
    assert np.random.random() == expected


# -- the interface ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "method", ["grid", *(pytest.param(m, marks=TUNE) for m in ("ga", "tpe", "cma", "nsga2"))]
)
def test_budget_is_respected_and_history_complete(a3, method):
    res = get_tuner(method).tune(a3, budget=23)  # not a multiple of any population size
    assert res.n_evaluations == 23 if method != "grid" else res.n_evaluations <= 23
    assert [t.number for t in res.history] == list(range(res.n_evaluations))
    times = [t.time for t in res.history]
    assert times == sorted(times) and times[0] >= 0
    assert res.best_index == int(np.argmin(res.scores()))
    assert np.all(np.diff(res.best_so_far()) <= 0)
    for t in res.history:
        assert 0.0 <= t.params["lam"] <= 1.0 and math.isfinite(t.score)
    s = res.summary()
    for key in "lambda fitness alphapath d min_safe reached min_clearance collided steps length".split():
        assert key in s
    for key in ("method", "evaluations"):
        assert key in s


@pytest.mark.extra("tune")
def test_bad_arguments_give_clear_errors(a3):
    with pytest.raises(ValueError, match="unknown method 'sgd'"):
        get_tuner("sgd")
    with pytest.raises(ValueError, match="budget must be a whole number >= 1"):
        get_tuner("ga").tune(a3, budget=0)
    with pytest.raises(ValueError, match="budget must be a whole number"):
        get_tuner("ga").tune(a3, budget=2.5)
    with pytest.raises(ValueError, match="seed must be >= 0"):
        get_tuner("tpe", seed=-1)
    with pytest.raises(ValueError, match="storage must be an Optuna storage URL"):
        get_tuner("tpe", storage="study.db")
    with pytest.raises(ValueError, match="pop_size"):
        get_tuner("ga", pop_size=1)
    with pytest.raises(ValueError, match="objective must be an agents.Objective"):
        get_tuner("grid").tune("paper-a3")
    assert tuner_names() == ["grid", "ga", "tpe", "gp", "cma", "nsga2"]


def test_parse_params_and_bounds():
    assert [p.name for p in parse_params("rho0, lam,eta")] == ["lam", "eta", "rho0"]
    p = parse_params("lam,eta", parse_bounds(["lam=0:1.5", "eta=0.5:2"]))
    assert (p[0].low, p[0].high, p[1].low, p[1].high, p[1].log) == (0.0, 1.5, 0.5, 2.0, True)
    for bad, msg in [
        ("lam,zeta", "unknown parameter 'zeta'"),
        ("eta", "must include lam"),
        ("lam,lam", "must not repeat"),
        ("", "comma-separated list"),
        ("lam,,eta", "comma-separated list"),
    ]:
        with pytest.raises(ValueError, match=msg):
            parse_params(bad)
    with pytest.raises(ValueError, match="low < high"):
        parse_params("lam", {"lam": (1.0, 1.0)})
    with pytest.raises(ValueError, match="low bound of lam must be >= 0"):
        parse_params("lam", {"lam": (-1.0, 1.0)})
    with pytest.raises(ValueError, match="eta must be > 0"):
        parse_params("lam,eta", {"eta": (0.0, 1.0)})
    with pytest.raises(ValueError, match="not among the tuned params"):
        parse_params("lam", {"rho0": (1.0, 2.0)})
    with pytest.raises(ValueError, match="NAME=LOW:HIGH"):
        parse_bounds(["lam=0-1"])
    with pytest.raises(ValueError, match="must be numbers"):
        parse_bounds(["lam=a:b"])
    with pytest.raises(ValueError, match="unknown parameter"):
        parse_bounds(["beta=0:1"])
    assert PARAMETERS["eta"].from_unit(0.5) == pytest.approx(1.0)


# -- the objective --------------------------------------------------------------------------------------
def test_objective_rolls_every_candidate_out_in_one_call_with_its_own_field(paper_robot):
    obj = Objective(("paper-a3",), paper_robot, parse_params("lam,eta,rho0"))
    X = np.array([[0.4, 1.0, 2.0], [0.5, 2.0, 1.5], [0.6, 1.0, 2.0], [0.45, 2.0, 1.5], [0.3, 0.5, 3.0]])
    ev = obj.evaluate(X)
    batch = obj.rollouts(X)
    assert len(batch) == 5 and len(batch.distinct_fields) == 3  # one call, three distinct fields
    for i, x in enumerate(X):
        f = rollout(
            "paper-a3", paper_robot, [x[0]], field=FieldConfig(eta=x[1], rho0=x[2]), record_paths=False
        ).fitness[0]
        assert ev.score[i] == pytest.approx(f, rel=1e-12)
    with pytest.raises(ValueError, match="finite"):
        obj.evaluate([[np.nan, 1.0, 2.0]])
    with pytest.raises(ValueError, match="shape"):
        obj.evaluate([[0.5, 1.0]])


def test_objective_mean_and_worst_over_scenarios(paper_robot):
    scs = build_scenarios(["paper-a3", "paper-a2"])
    lam = np.array([0.5, 0.8])  # both arrive without a collision on both scenarios
    res = [rollout(sc, paper_robot, lam, record_paths=False) for sc in scs]
    F = np.array([r.fitness for r in res])
    assert np.isfinite(F).all() and not any(r.collided.any() for r in res)
    mean = Objective(scs, paper_robot, aggregate="mean").evaluate(lam[:, None])
    worst = Objective(scs, paper_robot, aggregate="worst").evaluate(lam[:, None])
    assert np.allclose(mean.score, F.mean(0)) and np.allclose(mean.fitness, F.mean(0))
    assert np.allclose(worst.score, F.max(0))
    assert np.all(mean.success == 1.0)
    # lam = 0.2 runs through paper-a3's obstacle: a failure by default, its F when collision-blind
    blind = Objective(scs, paper_robot, aggregate="mean", collisions="allow").evaluate([[0.2]])
    strict = Objective(scs, paper_robot, aggregate="mean").evaluate([[0.2]])
    F2 = np.array([rollout(sc, paper_robot, [0.2], record_paths=False).fitness[0] for sc in scs])
    assert blind.score[0] == pytest.approx(F2.mean()) and blind.success[0] == 1.0
    assert strict.success[0] == 0.0 and strict.reached[0] == 1.0 and strict.collision[0] == 1.0
    assert strict.fitness[0] == pytest.approx(F2.mean())  # the paper's F, reported beside the score
    assert 1000.0 <= strict.score[0] <= 2000.0
    with pytest.raises(ValueError, match="aggregate must be one of mean, worst"):
        Objective(scs, paper_robot, aggregate="median")
    with pytest.raises(ValueError, match="at least one scenario"):
        Objective((), paper_robot)


def test_failures_are_penalised_finitely(paper_robots):
    # lam = 1 on this random scenario: the robot never reaches the goal
    sc = build_scenarios(None, n_random=2, seed=0)[1]
    robot = paper_robots[2]
    obj = Objective((sc, "paper-a3"), robot, collisions="allow")
    ev = obj.evaluate(np.array([[0.2], [1.0]]))
    assert ev.success.tolist() == [1.0, 0.5]
    # a lam that arrives on both, cleanly on the random one but through paper-a3's obstacle
    grid = np.round(np.arange(0.0, 0.65, 0.01), 2)
    on_sc, on_a3 = (
        rollout(sc, robot, grid, record_paths=False),
        rollout("paper-a3", robot, grid, record_paths=False),
    )
    fits = np.flatnonzero(on_sc.reached & ~on_sc.collided & on_a3.reached & on_a3.collided)
    assert fits.size
    lam = grid[fits[0]]
    strict = Objective((sc, "paper-a3"), robot).evaluate(np.array([[lam], [1.0]]))
    assert strict.success.tolist() == [0.5, 0.5] and strict.collision.tolist() == [0.5, 0.0]
    assert math.isfinite(ev.score[1]) and 500.0 <= ev.score[1] <= 1002.0  # ([penalty, 2 penalty] + F) / 2
    assert ev.fitness[1] == math.inf
    res = rollout(sc, robot, [1.0])
    assert 1000.0 <= penalised_fitness(res)[0] <= 2000.0


def test_objective_fingerprint_identifies_the_objective(paper_robot, a3):
    assert a3.fingerprint() == Objective(("paper-a3",), paper_robot).fingerprint()
    assert a3.fingerprint() != Objective(("paper-a3",), RobotConfig(0.3, 0.1, 0.2)).fingerprint()
    json.dumps(a3.describe())


def test_lambda_report_measures_a_lambda(paper_robot):
    scs = build_scenarios(None, n_random=6, seed=1)
    rows = lambda_report([0.0, 0.46], paper_robot, scs, oracle_resolution=0.05)
    for r in rows:
        for k in ("success_rate", "collision_rate", "margin_violation_rate"):
            assert 0.0 <= r[k] <= 1.0
        if r["mean_fitness"] is not None:
            assert r["length_ratio"] >= 1.0 - 1e-9
            assert r["mean_regret"] >= -1e-9 or r["mean_regret"] is None


# -- CMA-ES with several parameters; NSGA-II ------------------------------------------------------------
@pytest.mark.extra("tune")
def test_cma_tunes_lam_eta_rho0_together(paper_robot, a3):
    obj = Objective(("paper-a3",), paper_robot, parse_params("lam,eta,rho0"))
    res = get_tuner("cma", seed=0).tune(obj)
    grid = get_tuner("grid").tune(a3)
    assert res.n_evaluations == 450
    assert res.best.score < grid.best.score  # more freedom, a better path
    assert set(res.best_params) == {"lam", "eta", "rho0"}
    p = res.best_params
    f = rollout(
        "paper-a3",
        paper_robot,
        [p["lam"]],
        field=FieldConfig(eta=p["eta"], rho0=p["rho0"]),
        record_paths=False,
    )
    assert res.best.score == pytest.approx(f.fitness[0], rel=1e-12)
    assert get_tuner("cma").tune(a3, budget=12).extra["dummy_dimension"] is True


@pytest.mark.extra("tune", "plot")
def test_nsga2_front_and_weighted_optimum(a3, tmp_path):
    res = get_tuner("nsga2", seed=0).tune(a3, budget=120)
    front = pareto_front(res)
    assert res.extra["front"] == front.tolist() and len(front) >= 3
    pts = np.array([[res.history[i].alphapath, res.history[i].d] for i in front])
    for i, p in enumerate(pts):  # no front point dominates another
        others = np.delete(pts, i, axis=0)
        assert not np.any(np.all(others <= p, axis=1) & np.any(others < p, axis=1))
    assert res.best_index in front.tolist()
    b = res.best
    assert b.score == pytest.approx(b.alphapath + b.d)
    out = plot_pareto(res, tmp_path / "front.png")
    assert out.stat().st_size > 1000


@pytest.mark.extra("tune")
def test_history_files(a3, tmp_path):
    res = get_tuner("ga", seed=0).tune(a3, budget=25)
    csv_path = res.write_history(tmp_path / "h.csv")
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("number,lam,score,fitness") and len(lines) == 26
    data = json.loads(res.write_history(tmp_path / "h.json").read_text())
    assert len(data["history"]) == 25
    with pytest.raises(ValueError, match=".csv or .json"):
        res.write_history(tmp_path / "h.txt")


def test_param_unit_mapping_roundtrip():
    p = Param("eta", 0.1, 10.0, log=True)
    x = np.array([0.1, 1.0, 10.0])
    assert np.allclose(p.from_unit(p.to_unit(x)), x)
    assert p.from_unit(2.0) == pytest.approx(10.0)  # clipped


# -- Optuna storage: resume and continue the trial count -----------------------------------------------
@pytest.mark.extra("tune")
def test_optuna_study_resumes_and_continues_its_trial_count(a3, tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    first = get_tuner("tpe", seed=0, storage=url).tune(a3, budget=10)
    assert first.n_evaluations == 10 and first.extra["resumed_from"] == 0
    second = get_tuner("tpe", seed=0, storage=url).tune(a3, budget=25)
    assert second.n_evaluations == 25 and second.extra["resumed_from"] == 10
    assert second.extra["study_name"] == first.extra["study_name"]
    assert [t.params for t in second.history[:10]] == [t.params for t in first.history]
    # the resumed sampler does not replay the first samples
    assert second.history[10].params != first.history[0].params
    # a finished study is not run again
    third = get_tuner("tpe", seed=0, storage=url).tune(a3, budget=25)
    assert third.n_evaluations == 25 and third.extra["resumed_from"] == 25


@pytest.mark.extra("tune")
def test_interrupted_optuna_study_resumes(a3, tmp_path, monkeypatch):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    calls = {"n": 0}
    real = Objective.evaluate

    def flaky(self, X):
        calls["n"] += 1
        if calls["n"] == 8:
            raise KeyboardInterrupt
        return real(self, X)

    monkeypatch.setattr(Objective, "evaluate", flaky)
    with pytest.raises(KeyboardInterrupt):
        get_tuner("tpe", seed=1, storage=url).tune(a3, budget=20)
    monkeypatch.setattr(Objective, "evaluate", real)
    import optuna

    study = optuna.load_study(study_name=f"vo-gym-tpe-{a3.fingerprint()}", storage=url)
    states = [t.state.name for t in study.trials]
    assert states.count("COMPLETE") == 7 and states[-1] == "FAIL"
    res = get_tuner("tpe", seed=1, storage=url).tune(a3, budget=20)
    assert res.n_evaluations == 20 and res.extra["resumed_from"] == 7
    assert abs(res.lam - 0.46) < 0.05


@pytest.mark.extra("tune")
@pytest.mark.integration
def test_trials_left_running_by_a_killed_worker_are_failed_on_resume(a3, tmp_path, hang_timeout):
    import subprocess
    import sys

    import optuna

    url = f"sqlite:///{tmp_path / 'study.db'}"
    code = (
        "import os, signal\n"
        "from vo_gym.agents import Objective, get_tuner\n"
        "from vo_gym.core.paper import DEFAULT_ROBOT\n"
        "calls = {'n': 0}\n"
        "real = Objective.evaluate\n"
        "def dying(self, X):\n"
        "    calls['n'] += 1\n"
        "    if calls['n'] == 5:\n"
        "        os.kill(os.getpid(), signal.SIGKILL)  # killed inside its fifth trial\n"
        "    return real(self, X)\n"
        "Objective.evaluate = dying\n"
        f"get_tuner('tpe', seed=0, storage={url!r})"
        ".tune(Objective(('paper-a3',), DEFAULT_ROBOT), 20)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=hang_timeout)
    assert proc.returncode == -9, proc.stderr
    name = f"vo-gym-tpe-{a3.fingerprint()}"
    states = [t.state.name for t in optuna.load_study(study_name=name, storage=url).trials]
    assert states == ["COMPLETE"] * 4 + ["RUNNING"]
    res = get_tuner("tpe", seed=0, storage=url).tune(a3, budget=10)
    states = [t.state.name for t in optuna.load_study(study_name=name, storage=url).trials]
    assert states[4] == "FAIL" and states.count("COMPLETE") == 10 and "RUNNING" not in states
    assert res.n_evaluations == 10 and res.extra["resumed_from"] == 4


@pytest.mark.extra("tune")
def test_study_refuses_another_objective(paper_robots, a3, tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    get_tuner("tpe", storage=url, study_name="s").tune(a3, budget=3)
    other = Objective(("paper-a3",), paper_robots[1])
    with pytest.raises(ValueError, match="made for another objective"):
        get_tuner("tpe", storage=url, study_name="s").tune(other, budget=3)
    with pytest.raises(ValueError, match="made for another objective or method"):
        get_tuner("gp", storage=url, study_name="s").tune(a3, budget=3)


# -- collisions ------------------------------------------------------------------------------------------
#: A small scenario where the collision-blind optimum runs through the obstacle: start (-2, 0), goal
#: (0.5, 0), an obstacle of radius 0.3 m at (0, 0.05), a robot of diameter 0.4 m without margin.
COLLIDE = Scenario(
    "collide", np.array([-2.0, 0.0]), np.array([0.5, 0.0]), np.array([[0.0, 0.05]]), np.array([0.3])
)
COLLIDE_ROBOT = RobotConfig(0.4, 0.1, 0.0)


def test_penalised_fitness_counts_a_collision_as_a_failure():
    res = rollout(COLLIDE, COLLIDE_ROBOT, [0.2, 0.9])
    assert res.reached.all() and res.collided.tolist() == [True, False]
    strict = penalised_fitness(res, 1000.0)
    blind = penalised_fitness(res, 1000.0, "allow")
    assert blind.tolist() == res.fitness.tolist()
    assert strict[1] == res.fitness[1]
    depth = -res.min_clearance[0] / COLLIDE_ROBOT.radius  # how deep, relative to the radius
    assert 0 < depth <= 1 and strict[0] == pytest.approx(1000.0 * (1.0 + depth))
    with pytest.raises(ValueError, match="collisions must be one of fail, allow"):
        penalised_fitness(res, 1000.0, "ignore")


@pytest.mark.extra("tune")
def test_no_tuner_returns_a_colliding_lambda_unless_collision_blind():
    blind = algorithm2(COLLIDE_ROBOT, COLLIDE, collision_blind=True)
    strict = algorithm2(COLLIDE_ROBOT, COLLIDE)
    assert blind.summary()["collided"] and blind.summary()["reached"]
    assert not strict.summary()["collided"] and strict.summary()["reached"]
    res = blind.rollout
    ok = res.reached & ~res.collided
    assert strict.lam == blind.grid[np.flatnonzero(ok)[np.argmin(res.fitness[ok])]]
    assert strict.fitness > blind.fitness  # the paper's F of the collision-free optimum is higher
    obj = Objective((COLLIDE,), COLLIDE_ROBOT)
    grid = get_tuner("grid").tune(obj)
    assert (
        grid.lam == strict.lam and grid.best.score == strict.fitness and grid.summary()["collided"] is False
    )
    assert get_tuner("grid").tune(Objective((COLLIDE,), COLLIDE_ROBOT, collisions="allow")).lam == blind.lam
    for method, budget in (("ga", 40), ("tpe", 25), ("cma", 40), ("nsga2", 40)):
        res = get_tuner(method, seed=0).tune(obj, budget=budget)
        assert res.summary()["collided"] is False and res.summary()["reached"] is True, method
    # an obstacle 0.1 m behind the goal: every path that arrives overlaps it
    trap = Scenario(
        "trap", np.array([-2.0, 0.0]), np.array([0.5, 0.0]), np.array([[0.6, 0.0]]), np.array([0.0])
    )
    with pytest.raises(ValueError, match="collides with an obstacle.*collision_blind=True"):
        algorithm2(RobotConfig(0.3, 0.1, 0.0), trap, resolution=0.1)
    assert algorithm2(RobotConfig(0.3, 0.1, 0.0), trap, resolution=0.1, collision_blind=True).summary()[
        "collided"
    ]


def test_lambda_report_counts_collisions_as_failures():
    rows = lambda_report([0.2, 0.9], COLLIDE_ROBOT, [COLLIDE])
    assert [r["success_rate"] for r in rows] == [0.0, 1.0]
    assert [r["reached_rate"] for r in rows] == [1.0, 1.0] and rows[0]["collision_rate"] == 1.0
    assert rows[0]["mean_fitness"] is None
    blind = lambda_report([0.2], COLLIDE_ROBOT, [COLLIDE], collisions="allow")
    assert blind[0]["success_rate"] == 1.0 and blind[0]["mean_fitness"] is not None


def test_a_robot_overlapping_an_obstacle_at_its_start_is_refused():
    sc = Scenario("near", np.array([0.0, 0.0]), np.array([2.0, 0.0]), np.array([[0.0, 0.3]]), np.array([0.1]))
    Objective((sc,), RobotConfig(0.3, 0.1, 0.0))  # radius 0.15 < 0.2: clear
    with pytest.raises(ValueError, match="overlaps obstacle 0"):
        Objective((sc,), RobotConfig(0.5, 0.1, 0.0))


def test_algorithm2_without_paths_keeps_the_scores_and_rerolls_the_best(paper_robot):
    full = algorithm2(paper_robot, "paper-a3", resolution=0.01)
    lean = algorithm2(paper_robot, "paper-a3", resolution=0.01, record_paths=False)
    assert lean.lam == full.lam and not lean.rollout.has_paths
    assert np.array_equal(lean.rollout.fitness, full.rollout.fitness)
    assert np.array_equal(lean.best_path, full.best_path)


def test_the_command_line_names_every_tuner():
    assert METHODS == tuple(tuner_names())
