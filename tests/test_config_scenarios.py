"""Validated configuration and scenarios: every bad input raises a ValueError that names it."""

import json
import warnings

import numpy as np
import pytest

from vo_gym import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, Scenario, StepSizeWarning
from vo_gym.core.scenarios import PAPER_SCENARIOS, get_scenario, load_scenario


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"diameter": 0.0}, "diameter"),
        ({"diameter": -0.3}, "diameter"),
        ({"step": 0.0}, "step"),
        ({"step": -0.1}, "step"),
        ({"margin": -0.01}, "margin"),
        ({"diameter": float("nan")}, "diameter"),
        ({"step": float("inf")}, "step"),
        ({"margin": float("nan")}, "margin"),
        ({"diameter": "0.3"}, "diameter"),
        ({"margin": True}, "margin"),
    ],
)
def test_bad_robot(kwargs, field):
    with pytest.raises(ValueError, match=field) as exc:
        RobotConfig(**kwargs)
    assert repr(list(kwargs.values())[0]) in str(exc.value) or "type" in str(exc.value)


@pytest.mark.parametrize(
    "cls, kwargs",
    [
        (FieldConfig, {"zeta": 0.0}),
        (FieldConfig, {"eta": -1.0}),
        (FieldConfig, {"rho0": float("inf")}),
        (FieldConfig, {"eta": float("nan")}),
        (FitnessConfig, {"w": -1.0}),
        (FitnessConfig, {"w1": float("nan")}),
        (FitnessConfig, {"w2": float("inf")}),
        (FitnessConfig, {"S": 0.0}),
        (FitnessConfig, {"band": -0.1}),
        (FitnessConfig, {"band": float("nan")}),
        (PlannerConfig, {"budget_factor": 0}),
        (PlannerConfig, {"max_steps": 2.5}),
        (PlannerConfig, {"rho_floor": 0.0}),
    ],
)
def test_bad_field_fitness_planner(cls, kwargs):
    (name,) = kwargs
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)


def test_step_above_radius_warns_and_below_does_not():
    with pytest.warns(StepSizeWarning, match="assumption 4"):
        RobotConfig(diameter=0.3, step=0.2, margin=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        RobotConfig(diameter=0.3, step=0.15, margin=0.1)


def test_configs_round_trip_and_are_immutable():
    r = RobotConfig(0.4, 0.2, 0.4)
    assert RobotConfig.from_dict(r.to_dict()) == r
    assert r.radius == 0.2
    with pytest.raises(AttributeError):
        r.step = 0.1  # type: ignore[misc]
    with pytest.raises(ValueError, match="unknown field"):
        RobotConfig.from_dict({"diameter": 0.3, "speed": 1})


def test_paper_scenarios():
    a3 = get_scenario("paper-a3")
    np.testing.assert_array_equal(a3.start, [-2, 0])
    np.testing.assert_array_equal(a3.goal, [0.5, 0])
    np.testing.assert_array_equal(a3.centers, [[0, 0.1]])
    np.testing.assert_array_equal(a3.radii, [0.0])
    assert set(PAPER_SCENARIOS) == {"paper-a1", "paper-a2", "paper-a3"}
    with pytest.raises(ValueError, match="read-only"):
        a3.centers[0, 0] = 1.0
    with pytest.raises(AttributeError):
        a3.start = np.zeros(2)  # type: ignore[misc]
    with pytest.raises(ValueError, match="scenario must be one of"):
        get_scenario("paper-a9")


def test_obstacle_containing_start_or_goal():
    with pytest.raises(ValueError, match=r"obstacles\[0\].*contains the start"):
        Scenario(name="x", start=[0, 0], goal=[2, 0], centers=[[0.1, 0]], radii=[0.2])
    with pytest.raises(ValueError, match=r"obstacles\[1\].*contains the goal"):
        Scenario(name="x", start=[0, 0], goal=[2, 0], centers=[[1, 1], [2, 0]], radii=[0.1, 0.0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"start": [0, np.nan]}, "start"),
        ({"goal": [np.inf, 0]}, "goal"),
        ({"goal": [0, 0]}, "goal must differ"),
        ({"radii": [-0.1]}, "radius"),
        ({"radii": [np.nan]}, "radius"),
        ({"centers": [[np.nan, 1]]}, "center"),
        ({"radii": [0.1, 0.2]}, "same length"),
        ({"start": [1, 2, 3]}, "start"),
    ],
)
def test_bad_scenarios(kwargs, match):
    base = {"name": "x", "start": [0, 0], "goal": [2, 0], "centers": [[1, 1]], "radii": [0.1]}
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Scenario(**base)


def test_load_toml_and_json(tmp_path):
    toml = tmp_path / "case.toml"
    toml.write_text(
        'name = "case"\nstart = [-2.0, 0.0]\ngoal = [0.5, 0.0]\n'
        "[[obstacles]]\ncenter = [0.0, 0.1]\n"
        "[[obstacles]]\ncenter = [1.0, 1.0]\nradius = 0.3\n"
        "[field]\neta = 2.0\n"
    )
    sc = load_scenario(toml)
    assert sc.name == "case" and sc.n_obstacles == 2
    np.testing.assert_array_equal(sc.radii, [0.0, 0.3])
    assert sc.gains == FieldConfig(eta=2.0)
    js = tmp_path / "case.json"
    js.write_text(json.dumps(sc.to_dict()))
    assert load_scenario(js) == sc
    assert get_scenario(str(js)) == sc


@pytest.mark.parametrize(
    "text, match",
    [
        ("start = [0, 0\n", "malformed"),
        ('goal = [1, 0]\n', "missing key 'start'"),
        ('start = [0, 0]\ngoal = [1, 0]\n[[obstacles]]\nradius = 0.1\n', "obstacles"),
        ('start = [0, 0]\ngoal = [1, 0]\n[[obstacles]]\ncenter = [0.5, 0]\nradius = -1\n', "radius"),
        ('start = [0, 0]\ngoal = [1, 0]\ncolour = "red"\n', "unknown key"),
        ('start = "here"\ngoal = [1, 0]\n', "start"),
        ('start = [0, 0]\ngoal = [1, 0]\n[field]\nrho0 = 0\n', "rho0"),
        ('start = [0, 0]\ngoal = [1, 0]\n[field]\nrho = 1\n', "unknown field"),
        ('start = [0, 0]\ngoal = [1, 0]\n[[obstacles]]\ncenter = [0, 0]\nradius = 0.1\n', "contains the start"),
    ],
)
def test_malformed_scenario_files(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ValueError, match=match) as exc:
        load_scenario(p)
    assert "bad.toml" in str(exc.value)


def test_scenario_file_errors(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")
    p = tmp_path / "case.yaml"
    p.write_text("start: [0, 0]")
    with pytest.raises(ValueError, match=".toml or .json"):
        load_scenario(p)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="malformed"):
        load_scenario(bad)


def test_robot_lengths_are_capped():
    assert RobotConfig(10.0, 0.1, 10.0).diameter == 10.0  # the cap itself is allowed
    for kwargs, name in (({"diameter": 1e6}, "diameter"), ({"margin": 1e300}, "margin"), ({"step": 11.0}, "step")):
        with pytest.raises(ValueError, match=f"{name} must be at most 10 m"):
            RobotConfig(**kwargs)


@pytest.mark.parametrize(
    "data, match",
    [
        ({"name": 17}, "name must be a string, got 17"),
        ({"description": ["x"]}, "description must be a string"),
        ({"bounds": 5}, "bounds must be a list of four numbers"),
        ({"bounds": [0, 0, 1]}, "bounds must be a list of four numbers"),
        ({"bounds": [0, 0, True, 1]}, "bounds must be a list of four numbers"),
        ({"start": [1e308, 0]}, "start must lie within 1e\\+06 m"),
        ({"bounds": [-1e7, -1, 1e7, 1]}, "bounds must lie within"),
    ],
)
def test_scenario_files_refuse_wrong_types_and_sizes(tmp_path, data, match):
    p = tmp_path / "s.json"
    p.write_text(json.dumps({"start": [0, 0], "goal": [1, 0], **data}))
    with pytest.raises(ValueError, match=match):
        load_scenario(p)


def test_a_directory_is_not_a_scenario_file(tmp_path):
    with pytest.raises(ValueError, match="is a directory"):
        get_scenario(str(tmp_path))
    (tmp_path / "x.toml").mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        load_scenario(tmp_path / "x.toml")
