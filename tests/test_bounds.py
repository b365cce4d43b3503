"""Issue 17, items 2 and 3: every request bounded before anything is allocated, and one line, never a
traceback, for what a careless or hostile user passes (huge integers, deep nesting, values that would
reach SB3 or torch unchecked, misleading messages). Each test fails on the code before the fix; the
memory of a refused request is measured under ``RLIMIT_AS`` in tests/test_bounds_memory.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _cli import error_line

from vo_gym.core import datafiles, generators
from vo_gym.core.config import check_lambdas, check_real, real_array, shown
from vo_gym.core.scenarios import Scenario, get_scenario, load_scenario

ROBOT = ["--diameter", "0.3", "--margin", "0.113", "--step", "0.1"]
HUGE = int("1" + "0" * 400)  # beyond a float
BEYOND_DIGITS = "1" + "0" * 5000  # beyond Python's int-string digit limit (4300)


def _write(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _scenario_json(**changes) -> dict:
    return {"name": "s", "start": [0, 0], "goal": [1, 0], "obstacles": [], **changes}


# -- numbers ------------------------------------------------------------------------------------------
def test_check_real_refuses_an_integer_too_large_for_a_float_inerror_line():
    # was: OverflowError: int too large to convert to float
    with pytest.raises(ValueError, match=r"x must be finite, got an integer of about 401 digits \(too large"):
        check_real("x", HUGE)
    with pytest.raises(ValueError, match="about 5001 digits"):
        check_real("x", 10**5000)


def test_real_array_refuses_what_numpy_would_coerce():
    for bad, hint in (
        ([True, False], "a boolean is not a number"),
        ([1, True], "a boolean is not a number"),
        (["1", "2"], "must be numbers"),
        ([0.5 + 1j, 0], "must be numbers"),
        (np.array([0.5 + 1j]), "must be numbers"),
        ([HUGE, 0], "too large for a float"),
        ([[1, 2], [3]], "must be numbers"),
    ):
        with pytest.raises(ValueError, match="x must") as exc:
            real_array("x", bad)
        assert hint in str(exc.value) and "\n" not in str(exc.value)
    np.testing.assert_array_equal(real_array("x", [1, 2.5]), [1.0, 2.5])
    with pytest.raises(ValueError, match="lam must be a number or an array of numbers"):
        check_lambdas([0.5 + 1j])


def test_shown_never_raises_and_stays_short():
    assert shown(10**5000) == "an integer of about 5001 digits"
    assert len(shown(list(range(100_000)))) <= 120
    assert len(shown("x" * 10_000)) <= 120


# -- scenario files -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, text, match",
    [
        # was: a 35-line OverflowError
        (
            "big.json",
            json.dumps(_scenario_json(obstacles=[{"center": [3, 3], "radius": HUGE}])),
            "obstacles[0].radius must be finite, got an integer of about 401 digits",
        ),
        ("big.toml", f"start = [0, {HUGE}]\ngoal = [1, 0]\n", "start must be finite"),
        # was: one line, but naming no file
        (
            "digits.json",
            '{"start": [0, 0], "goal": [1, ' + BEYOND_DIGITS + "]}",
            "is malformed JSON: Exceeds",
        ),
        ("digits.toml", f"start = [0, 0]\ngoal = [1, {BEYOND_DIGITS}]\n", "is malformed TOML"),
        # was: RecursionError (a 3,002-line traceback for TOML)
        ("deep.json", '{"name": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested too deeply"),
        ("deep.toml", "a = " + "[" * 100_000 + "]" * 100_000 + "\n", "nested too deeply"),
        ("deep2.json", '{"start": [0, 0], "goal": [1, 0], "x": ' + "[" * 200 + "]" * 200 + "}", "nested"),
        # was: accepted as (1, 0) and (2, 3)
        ("bool.json", json.dumps(_scenario_json(start=[True, False])), "start must be a pair of numbers"),
        ("str.json", json.dumps(_scenario_json(goal=["2", "3"])), "goal must be a pair of numbers"),
        ("bytes.json", "\xff\xfe", "is not UTF-8 text"),
    ],
)
def test_a_broken_scenario_file_is_one_line_naming_it(tmp_path, capsys, name, text, match):
    path = tmp_path / name
    path.write_bytes(text.encode("latin-1") if name == "bytes.json" else text.encode())
    with pytest.raises(ValueError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert match in msg and "\n" not in msg and f"scenario file {str(path)!r}" in msg, msg
    error_line(capsys, ["check-lambda", "--lam", "0.5", "--scenario", str(path)], match)


def test_a_scenario_file_obeys_the_generators_obstacle_cap(tmp_path, monkeypatch):
    # was: 200,000 obstacles grew to 4-5.5 GB
    obstacles = [
        {"center": [10 + 0.01 * i, 10], "radius": 0.001} for i in range(generators.MAX_OBSTACLES + 1)
    ]
    path = _write(tmp_path, "many.json", json.dumps(_scenario_json(obstacles=obstacles)))
    with pytest.raises(ValueError, match=r"1001 obstacles exceed the cap of 1000 \(vo_gym.core.generators"):
        load_scenario(path)
    monkeypatch.setattr(generators, "MAX_OBSTACLES", 2000)
    assert load_scenario(path).n_obstacles == 1001


def test_a_scenario_file_larger_than_the_cap_is_not_read(tmp_path, monkeypatch):
    path = _write(tmp_path, "s.json", json.dumps(_scenario_json(description="x" * 5000)))
    monkeypatch.setattr(datafiles, "MAX_FILE_BYTES", 1000)
    with pytest.raises(
        ValueError, match=r"is larger than 1000 bytes \(vo_gym.core.datafiles.MAX_FILE_BYTES\)"
    ):
        load_scenario(path)


def test_structure_checks_count_yaml_aliases_and_refuse_cycles():
    bomb = "a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n" + "".join(
        f"{k}: &{k} [{', '.join(['*' + p] * 10)}]\n" for p, k in zip("abcdefg", "bcdefgh")
    )
    with pytest.raises(ValueError, match="holds more than 1000000 values"):
        datafiles.parse(bomb, "yaml", "config 'x.yml'")
    with pytest.raises(ValueError, match="refers to itself"):
        datafiles.parse("a: &a [1, *a]\n", "yaml", "config 'x.yml'")
    assert datafiles.parse("a: &a [1, 2]\nb: *a\n", "yaml") == {"a": [1, 2], "b": [1, 2]}


def test_a_scenario_built_in_code_refuses_huge_and_coerced_values():
    with pytest.raises(ValueError, match="centers must be an"):
        Scenario(name="s", start=[0, 0], goal=[1, 0], centers=[[HUGE, 0]], radii=[0.1])
    with pytest.raises(ValueError, match="start must be a pair of numbers"):
        Scenario(name="s", start=np.array([True, False]), goal=[1, 0])
    with pytest.raises(ValueError, match="groups must be an"):
        Scenario(name="s", start=[0, 0], goal=[3, 0], centers=[[1, 1]], radii=[0.1], groups=[HUGE])


# -- the work of a request, estimated before it starts ------------------------------------------------------
def _no_draw(monkeypatch):
    """Fail the test if a random scenario is drawn (a refusal must come first)."""

    def refuse(*args, **kwargs):
        raise AssertionError("a scenario was drawn before the request was refused")

    monkeypatch.setattr(generators, "random_scenario", refuse)


@pytest.mark.parametrize(
    "argv, match",
    [
        # was: grew without limit (killed at 4-5.5 GB)
        (
            ["tune", *ROBOT, "--random", "100000000"],
            "--random: count must be <= 10000 (vo_gym.core.generators",
        ),
        (["check-lambda", "--lam", "0.5", "--n", "2147483648"], "--n: count must be <= 10000"),
        (
            ["check-lambda", "--lam", "0.5", "--obstacles", "2147483648"],
            "--obstacles: n_obstacles must be <=",
        ),
        (
            ["tune", *ROBOT, "--random", "1", "--obstacles", "300000000"],
            "--obstacles: n_obstacles must be <=",
        ),
    ],
)
def test_random_scenario_counts_are_capped_before_a_draw(capsys, monkeypatch, argv, match):
    _no_draw(monkeypatch)
    error_line(capsys, argv, match, code=2)


def test_random_scenarios_refuses_a_count_and_a_seed_before_drawing(monkeypatch):
    _no_draw(monkeypatch)
    with pytest.raises(ValueError, match=r"count must be <= 10000 \(vo_gym.core.generators.MAX_SCENARIOS\)"):
        generators.random_scenarios(0, 10_001)
    with pytest.raises(ValueError, match="seed must be a whole number >= 0, got -1"):
        generators.random_scenarios(-1, 1)


@pytest.mark.parametrize(
    "argv, match",
    [
        # was: ran for minutes (5e8 path steps) under the planner's per-path cap
        (
            ["tune", "--diameter", "0.3", "--margin", "0.1", "--step", "5e-6"],
            "a grid tuning may take up to 5.05e+08",
        ),
        (["tune", *ROBOT, "--method", "tpe", "--budget", "10000000"], "a tpe tuning may take up to 2.5e+09"),
        (
            ["check-lambda", "--lam", "0.5", "--n", "10", "--oracle", "1e-6"],
            "the lambda report may take up to",
        ),
    ],
)
def test_the_work_of_a_tuning_or_report_is_capped_before_it_starts(capsys, monkeypatch, argv, match):
    import vo_gym.agents.tuning.objective as objective

    def refuse(*args, **kwargs):
        raise AssertionError("the planner ran before the request was refused")

    monkeypatch.setattr(objective, "rollout_batch", refuse)
    line = error_line(capsys, argv, match, code=2)
    assert "vo_gym.agents.tuning.objective.MAX_PATH_STEPS" in line


def test_raising_the_work_cap_lets_a_tuning_run(paper_a3, paper_robot, monkeypatch):
    import vo_gym.agents.tuning.objective as objective
    from vo_gym.agents import Objective, get_tuner

    obj = Objective((paper_a3,), paper_robot)
    assert obj.work(101) == (101 * 250, 250)  # paper-a3: 2.5 m, step 0.1 m, budget factor 10
    monkeypatch.setattr(objective, "MAX_PATH_STEPS", 101 * 250 - 1)
    with pytest.raises(
        ValueError, match=r"a grid tuning may take up to 2.52e\+04 path steps \(101 evaluations"
    ):
        get_tuner("grid").tune(obj)
    monkeypatch.setattr(objective, "MAX_PATH_STEPS", 101 * 250)
    assert get_tuner("grid").tune(obj).n_evaluations == 101


def test_a_table_row_beyond_the_cap_is_refused_before_anything_is_written(capsys, tmp_path):
    out = tmp_path / "t" / "tab"
    argv = ["table", "--diameters", "0.3", "--steps", "1e-5,0.1", "--margins", "0.1", "--out", str(out)]
    error_line(
        capsys, [*argv, "--workers", "1", "--no-plot"], "a row of the table (step 1e-05) may take up to"
    )
    assert not out.parent.exists()


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--seeds", "100000000"], "the benchmark may take up to 3.49e+14 path steps"),  # was: MemoryError
        (["--random", "100000000"], "k_random must be <= 1000"),  # was: drew without end
        (["--workers", "2147483648"], "--workers: workers must be <= 64 (vo_gym.agents.pool.MAX_WORKERS"),
    ],
)
def test_the_tuner_benchmark_is_bounded_before_it_starts(capsys, tmp_path, monkeypatch, extra, match):
    import vo_gym.agents.tuning.benchmark as benchmark

    def refuse(*args, **kwargs):
        raise AssertionError("the benchmark started before it was refused")

    monkeypatch.setattr(benchmark, "make_problems", refuse)
    error_line(capsys, ["benchmark-tuners", "--out", str(tmp_path / "b"), *extra], match, code=2)
    assert not (tmp_path / "b").exists()


def test_worker_counts_are_capped():
    from vo_gym.agents.pool import MAX_WORKERS, check_workers, run_tasks

    assert check_workers(MAX_WORKERS) == MAX_WORKERS
    with pytest.raises(ValueError, match=r"workers must be <= 64 \(vo_gym.agents.pool.MAX_WORKERS"):
        run_tasks(abs, [1, 2], 2**31, lambda i, r: None)


# -- many circles ------------------------------------------------------------------------------------
def test_a_map_with_too_many_boundary_circles_is_refused_before_they_are_made(monkeypatch):
    import vo_gym.core.scenarios as scenarios

    monkeypatch.setattr(scenarios, "MAX_CIRCLES", 5000)
    # map:depot has 5565 boundary circles; was: a 5000 x 5000 grid of stripes (12 million circles) ran
    # out of memory in the planner's index, and the env's
    with pytest.raises(
        ValueError, match=r"map 'depot': the obstacle grid \(a circle per boundary cell\) has 5565"
    ):
        get_scenario("map:depot")
    with pytest.raises(ValueError, match="has 5001 circles, more than the cap of 5000"):
        Scenario(name="s", start=[0, 0], goal=[1, 0], centers=np.full((5001, 2), 5.0), radii=np.zeros(5001))


def test_the_planners_index_is_refused_before_it_is_built_beyond_max_bytes(paper_robot):
    from vo_gym.core.planner import WorkLimits, rollout
    from vo_gym.core.spatial import build_index

    n = 2000
    centers = np.column_stack((10 + 1e-3 * np.arange(n), np.full(n, 10.0)))
    with pytest.raises(
        ValueError, match=r"the spatial index of 2000 circles would gather \d+ candidates over"
    ):
        build_index(centers, np.full(n, 1e-4), 2.0, max_bytes=1e6)
    sc = Scenario(name="line", start=[0, 0], goal=[1, 1], centers=centers, radii=np.full(n, 1e-4))
    with pytest.raises(ValueError, match=r"pass limits=WorkLimits\(max_bytes=...\) to rollout"):
        rollout(sc, paper_robot, [0.5], record_paths=False, limits=WorkLimits(max_bytes=1e6))
    assert rollout(sc, paper_robot, [0.5], record_paths=False).reached[0]
