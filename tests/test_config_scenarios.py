"""Validated configuration and scenarios: every bad input raises a ValueError that names it."""

import json
import warnings

import numpy as np
import pytest

from vo_gym import FieldConfig, FitnessConfig, PlannerConfig, RobotConfig, Scenario, StepSizeWarning
from vo_gym.core import generators, scenarios
from vo_gym.core.generators import _HI, _below, moving_scenario, random_scenario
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


def test_paper_scenarios(paper_a3):
    a3 = paper_a3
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
        ("goal = [1, 0]\n", "missing key 'start'"),
        ("start = [0, 0]\ngoal = [1, 0]\n[[obstacles]]\nradius = 0.1\n", "obstacles"),
        ("start = [0, 0]\ngoal = [1, 0]\n[[obstacles]]\ncenter = [0.5, 0]\nradius = -1\n", "radius"),
        ('start = [0, 0]\ngoal = [1, 0]\ncolour = "red"\n', "unknown key"),
        ('start = "here"\ngoal = [1, 0]\n', "start"),
        ("start = [0, 0]\ngoal = [1, 0]\n[field]\nrho0 = 0\n", "rho0"),
        ("start = [0, 0]\ngoal = [1, 0]\n[field]\nrho = 1\n", "unknown field"),
        (
            "start = [0, 0]\ngoal = [1, 0]\n[[obstacles]]\ncenter = [0, 0]\nradius = 0.1\n",
            "contains the start",
        ),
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
    for kwargs, name in (
        ({"diameter": 1e6}, "diameter"),
        ({"margin": 1e300}, "margin"),
        ({"step": 11.0}, "step"),
    ):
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


# -- the random scenarios: the same for a generator state as before they were drawn in blocks --------

_GENERATOR_CASES = {
    "random-default": ("random", 10, {}),
    "random-none": ("random", 0, {}),
    "random-one-fixed-radius": ("random", 1, {"radius_range": (0.2, 0.2)}),
    "random-crowded": ("random", 25, {"radius_range": (0.1, 0.5)}),
    "random-wide": ("random", 20, {"arena": 5, "clearance": 0.3, "wall_clearance": 0.5, "min_distance": 2.0}),
    "random-far-apart": ("random", 5, {"min_distance": 6.0}),
    "random-moving": ("random", 10, {"n_moving": 10, "max_speed": 0.5}),
    "random-ints": ("random", 3, {"radius_range": (0, 1), "arena": 4, "clearance": 0, "wall_clearance": 1}),
    "moving-default": ("moving", 8, {}),
    "random-lambda-tuning": ("random", 10, {"wall_clearance": 0.4}),
}


def _generator_fingerprint(bit_generator: str, seeds: range) -> dict[str, str]:
    """sha256 (16 digits) per case of every scenario drawn (two per seed, a 32-bit integer drawn between
    them on odd seeds), a failing draw's message, and the generator's state after them."""
    import hashlib

    out = {}
    for key, (kind, n, kw) in _GENERATOR_CASES.items():
        fn = random_scenario if kind == "random" else moving_scenario
        h = hashlib.sha256()
        for seed in seeds:
            rng = np.random.Generator(getattr(np.random, bit_generator)(seed))
            for j in range(2):
                sc = fn(rng, n, **kw)
                h.update(json.dumps(sc.to_dict(), sort_keys=True).encode())
                h.update(repr(sc.velocities.tolist()).encode())
                if j == 0 and seed % 2:
                    h.update(str(rng.integers(0, 2**31 - 1, dtype=np.int32)).encode())
            with pytest.raises(ValueError, match="could not (draw a start|place 200 obstacles)") as exc:
                fn(rng, 200, radius_range=(0.5, 0.9), max_tries=1)
            h.update(str(exc.value).encode())
            h.update(json.dumps(rng.bit_generator.state, sort_keys=True, default=str).encode())
        out[key] = h.hexdigest()[:16]
    return out


#: recorded with the generator that drew every value by a call of ``rng.uniform``
_GOLDEN_PCG64 = {
    "random-default": "7c484ce63c96b9c2",
    "random-none": "ed22d60a8305f753",
    "random-one-fixed-radius": "5cc5c35d0a78ae28",
    "random-crowded": "9a618619516910a8",
    "random-wide": "65b94fafc30bb120",
    "random-far-apart": "7139f172f4cc5b1e",
    "random-moving": "860bc8da83626093",
    "random-ints": "52ff5d45c1fa6391",
    "moving-default": "1b25801fa89648e4",
    "random-lambda-tuning": "d4b1e9a881b78380",
}
_GOLDEN_MT19937 = {
    "random-default": "307fed7694ebaf10",
    "random-none": "2241eb181871715f",
    "random-one-fixed-radius": "003a628810c5068c",
    "random-crowded": "e4b943abfce6e079",
    "random-wide": "681e3c65f413c72e",
    "random-far-apart": "e553d48f462f1735",
    "random-moving": "83a7bcda65d996af",
    "random-ints": "b31f93118c77f9b7",
    "moving-default": "4c9fa8e41b1d0b2d",
    "random-lambda-tuning": "9e46b0c1050fdf77",
}


def test_random_scenarios_and_generator_states_are_those_of_one_draw_at_a_time():
    """PCG64 (drawn in blocks, then stepped back over the unused doubles, a buffered 32-bit half kept)."""
    assert _generator_fingerprint("PCG64", range(120)) == _GOLDEN_PCG64


def test_random_scenarios_from_other_bit_generators_are_unchanged():
    """A bit generator that cannot step back draws exactly the doubles used."""
    assert _generator_fingerprint("MT19937", range(30)) == _GOLDEN_MT19937


def test_a_failed_draw_leaves_the_generator_where_one_draw_at_a_time_would():
    rng = np.random.default_rng(3)
    with pytest.raises(ValueError, match="could not draw a start and a goal 7.5 m apart"):
        random_scenario(rng, 2, min_distance=7.5, max_tries=5)
    ref = np.random.default_rng(3)
    ref.random(20)  # five tries of four coordinates
    assert rng.bit_generator.state == ref.bit_generator.state


def test_the_generator_refuses_too_many_obstacles_or_tries_before_drawing(monkeypatch):
    """n_obstacles <= MAX_OBSTACLES and max_tries <= MAX_TRIES, refused in one line before a draw (an
    impossible arena with 10**12 tries hung); both can be raised."""
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    with pytest.raises(ValueError) as exc:
        random_scenario(rng, 10**9)
    assert str(exc.value) == (
        "n_obstacles must be <= 1000 (vo_gym.core.generators.MAX_OBSTACLES), got 1000000000; to go beyond, "
        "raise vo_gym.core.generators.MAX_OBSTACLES"
    )
    with pytest.raises(ValueError, match=r"max_tries must be <= 1e\+06 \(vo_gym.core.generators.MAX_TRIES\)"):
        random_scenario(rng, 10, arena=1.0, radius_range=(0.3, 0.4), clearance=5.0, max_tries=10**12)
    assert rng.bit_generator.state == state
    monkeypatch.setattr(generators, "MAX_OBSTACLES", 1001)
    assert random_scenario(rng, 1001, arena=60.0, radius_range=(0.1, 0.2)).n_obstacles == 1001
    with pytest.raises(ValueError, match="MAX_OBSTACLES"):
        generators.check_obstacle_count(1002)


_INF, _NAN = float("inf"), float("nan")
_IN_START = "contains the start [0.0, 0.0]: expected the start outside every obstacle"
_IN_GOAL = "contains the goal [1.0, 0.0]: expected the goal outside every obstacle"
_CAP = (
    "must lie within 1e+06 m of the origin (vo_gym.core.scenarios.MAX_COORDINATE; raise it to go beyond), got"
)


def _after_one(center, radius):
    """Two obstacles: a harmless one (centre [2, 2], radius 0.1), then ``center`` and ``radius``."""
    return {"centers": [[2.0, 2.0], center], "radii": [0.1, radius]}


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"name": ""}, "name must be a non-empty string, got ''"),
        ({"name": 3}, "name must be a non-empty string, got 3"),
        ({"start": [0.0]}, "start must be a pair of numbers [x, y], got [0.0]"),
        ({"start": "ab"}, "start must be a pair of numbers [x, y], got 'ab'"),
        ({"start": [_NAN, 0.0]}, "start must be finite, got [nan, 0.0]"),
        ({"start": [2e6, 0.0]}, f"start {_CAP} [2000000.0, 0.0]"),
        ({"goal": [0.0, _INF]}, "goal must be finite, got [0.0, inf]"),
        ({"goal": [0.0, -3e6]}, f"goal {_CAP} [0.0, -3000000.0]"),
        ({"goal": [0.0, 0.0]}, "goal must differ from start, both are [0.0, 0.0]"),
        ({"goal": [-0.0, 0.0]}, "goal must differ from start, both are [0.0, 0.0]"),
        (
            {"centers": [[1.0, 2.0]], "radii": [0.1, 0.2]},
            "centers and radii must have the same length, got 1 centres and 2 radii",
        ),
        (
            {"centers": "x", "radii": [0.1]},
            "centers must be an (n, 2) array and radii an (n,) array, got 'x' and [0.1]",
        ),
        (_after_one([_NAN, 1.0], 0.1), "obstacles[1].center must be finite, got [nan, 1.0]"),
        (_after_one([3.0, _INF], 0.1), "obstacles[1].center must be finite, got [3.0, inf]"),
        (_after_one([3.0, 3.0], -0.1), "obstacles[1].radius must be finite and >= 0, got np.float64(-0.1)"),
        (
            {"centers": [[2.0, 2.0], [3.0, 3.0]], "radii": [_NAN, 0.1]},
            "obstacles[0].radius must be finite and >= 0, got np.float64(nan)",
        ),
        (_after_one([3.0, 3.0], _INF), "obstacles[1].radius must be finite and >= 0, got np.float64(inf)"),
        (_after_one([3e6, 3.0], 0.1), f"obstacles[1].center {_CAP} [3000000.0, 3.0]"),
        (_after_one([3.0, 3.0], 2e6), f"obstacles[1].radius {_CAP} [2000000.0]"),
        (_after_one([0.05, 0.0], 0.1), f"obstacles[1] (center [0.05, 0.0], radius 0.1) {_IN_START}"),
        (_after_one([1.0, 0.0], 0.0), f"obstacles[1] (center [1.0, 0.0], radius 0.0) {_IN_GOAL}"),
        (_after_one([1.0, 0.5], 0.5), f"obstacles[1] (center [1.0, 0.5], radius 0.5) {_IN_GOAL}"),
        (
            {"centers": [[0.0, 0.5], [1.0, 0.0]], "radii": [0.5, 0.1]},
            f"obstacles[0] (center [0.0, 0.5], radius 0.5) {_IN_START}",
        ),
        (
            {"centers": [[5.0, 5.0], [1.0, 0.0], [_NAN, 0.0]], "radii": [0.1, 0.1, 0.1]},
            f"obstacles[1] (center [1.0, 0.0], radius 0.1) {_IN_GOAL}",
        ),
        (
            {"centers": [[5.0, 5.0], [9.0, 0.0], [1.0, 0.0]], "radii": [-1.0, 0.1, 0.1]},
            "obstacles[0].radius must be finite and >= 0, got np.float64(-1.0)",
        ),
        (
            {"centers": [[3e6, 5.0], [0.0, 0.0]], "radii": [0.1, 0.1]},
            f"obstacles[0].center {_CAP} [3000000.0, 5.0]",
        ),
        (
            {"centers": [[2.0, 2.0]], "radii": [0.1], "velocities": [1.0, 2.0, 3.0]},
            "velocities must have the shape of centers (1, 2), got [1.0, 2.0, 3.0]",
        ),
        (
            {"centers": [[2.0, 2.0]], "radii": [0.1], "velocities": [[_NAN, 0.0]]},
            "velocities must be finite, got [[nan, 0.0]]",
        ),
        (
            {"centers": [[2.0, 2.0]], "radii": [0.1], "velocities": [[0.0, _INF]]},
            "velocities must be finite, got [[0.0, inf]]",
        ),
        ({"gains": {"zeta": 1.0}}, "gains must be a FieldConfig or None, got {'zeta': 1.0}"),
        (
            {"bounds": (0.0, 0.0, 1.0)},
            "bounds must be (xmin, ymin, xmax, ymax) with xmin < xmax and ymin < ymax, got (0.0, 0.0, 1.0)",
        ),
        ({"bounds": 5}, "bounds must be (xmin, ymin, xmax, ymax), got 5"),
        ({"bounds": (0, 0, "x", 1)}, "bounds[2] must be a real number, got 'x' of type str"),
        (
            {"bounds": (-1.0, -1.0, 1.0, -2.0)},
            "bounds must be (xmin, ymin, xmax, ymax) with xmin < xmax and ymin < ymax, got (-1.0, -1.0, 1.0, "
            "-2.0)",
        ),
        ({"bounds": (-1.0, -1.0, 2e6, 1.0)}, f"bounds {_CAP} [-1.0, -1.0, 2000000.0, 1.0]"),
        ({"bounds": (-1.0, _NAN, 2.0, 1.0)}, "bounds[1] must be finite, got nan"),
        (
            {"bounds": (-1.0, -1.0, 1.0, 1.0, 3.0)},
            "bounds must be (xmin, ymin, xmax, ymax) with xmin < xmax and ymin < ymax, got (-1.0, -1.0, 1.0, "
            "1.0, 3.0)",
        ),
    ],
)
def test_every_bad_scenario_input_raises_its_one_line_message(kwargs, message):
    """The first failing check in the order start, goal, then obstacle by obstacle (centre finite, radius
    finite and >= 0, centre and radius within MAX_COORDINATE, start and goal outside), then velocities
    and bounds; checked on all the obstacles at once, the offender then located."""
    with pytest.raises(ValueError) as exc:
        Scenario(**{"name": "t", "start": [0.0, 0.0], "goal": [1.0, 0.0], **kwargs})
    assert str(exc.value) == message


def test_raising_the_coordinate_cap_admits_larger_scenarios(monkeypatch):
    kwargs = {"name": "t", "start": [0.0, 0.0], "goal": [2e6, 0.0], "centers": [[3e6, 0.0]], "radii": [5e5]}
    with pytest.raises(ValueError, match="goal must lie within"):
        Scenario(**kwargs)
    monkeypatch.setattr(scenarios, "MAX_COORDINATE", 1e7)
    sc = Scenario(**kwargs, bounds=(-4e6, -1.0, 4e6, 1.0))
    assert sc.radii.tolist() == [5e5] and sc.bounds == (-4e6, -1.0, 4e6, 1.0)


def test_obstacle_just_touching_the_start_is_refused_and_just_clear_accepted():
    """The containment test is ``distance <= radius``: a start on the circle is inside."""
    with pytest.raises(ValueError, match=r"obstacles\[0\].*contains the start"):
        Scenario(name="t", start=[0.0, 0.0], goal=[10.0, 0.0], centers=[[3.0, 4.0]], radii=[5.0])
    sc = Scenario(
        name="t", start=[0.0, 0.0], goal=[10.0, 0.0], centers=[[3.0, 4.0]], radii=[np.nextafter(5.0, 0.0)]
    )
    assert sc.n_obstacles == 1


def test_the_generators_distance_tests_decide_as_numpys_hypot_where_math_hypot_differs():
    """math.hypot and numpy.hypot differ in the last bit on some pairs; at such a limit numpy's decides."""
    import math

    rng = np.random.default_rng(0)
    x, y = rng.uniform(-6, 6, 20000), rng.uniform(-6, 6, 20000)
    pairs = [(a, b) for a, b in zip(x.tolist(), y.tolist()) if math.hypot(a, b) != float(np.hypot(a, b))]
    assert len(pairs) > 20
    for dx, dy in pairs[:200]:
        h, ref = math.hypot(dx, dy), float(np.hypot(dx, dy))
        for limit in (ref, h, np.nextafter(ref, 0.0), np.nextafter(ref, 10.0), 0.5 * ref, 2.0 * ref):
            if h <= limit * _HI:
                assert _below(h, float(limit), dx, dy) == (ref < limit)
            else:  # the generator does not ask: numpy's hypot is above the limit too
                assert ref > limit


#: the array fields of a Scenario
_ARRAYS = ("start", "goal", "centers", "radii", "velocities")


def test_generated_scenarios_equal_the_checked_construction_of_their_values(monkeypatch):
    """random_scenario builds its scenarios unchecked only where every check holds by construction; they
    equal Scenario(...) of the same values, with owned read-only float64 arrays, and the other cases go
    through Scenario's checks."""
    for kind, n, kw in _GENERATOR_CASES.values():
        fn = generators.random_scenario if kind == "random" else generators.moving_scenario
        rng = np.random.default_rng(7)
        for _ in range(20):
            sc = fn(rng, n, **kw)
            values = {key: getattr(sc, key).tolist() for key in _ARRAYS}
            ref = Scenario(name=sc.name, bounds=sc.bounds, description=sc.description, **values)
            assert sc.to_dict() == ref.to_dict() and sc.gains is None
            assert type(sc.bounds) is tuple and all(type(b) is float for b in sc.bounds)
            for key in _ARRAYS:
                a, b = getattr(sc, key), getattr(ref, key)
                assert a.dtype == np.float64 and a.shape == b.shape and a.flags.c_contiguous
                assert not a.flags.writeable and a.flags.owndata
    calls = []
    original = Scenario._unchecked
    monkeypatch.setattr(Scenario, "_unchecked", classmethod(lambda cls, *a: calls.append(1) or original(*a)))
    generators.random_scenario(np.random.default_rng(0), 5)
    assert len(calls) == 1
    generators.random_scenario(np.random.default_rng(0), 5, clearance=0.0)  # r + 0 = r: checked
    generators.random_scenario(np.random.default_rng(0), 5, arena=6e5)  # near the size cap: checked
    assert len(calls) == 1
    with pytest.raises(ValueError, match="name must be a non-empty string, got ''"):
        generators.random_scenario(np.random.default_rng(0), 5, name="")


def test_random_scenario_checks_new_arguments_and_reuses_the_checks_of_the_same_objects(monkeypatch):
    calls = []
    original = generators._check_arguments
    monkeypatch.setattr(generators, "_check_arguments", lambda *a: calls.append(a) or original(*a))
    monkeypatch.setattr(generators, "_LAST_ARGUMENTS", [None])
    rng = np.random.default_rng(0)
    radius_range = (0.1, 0.3)
    for _ in range(3):
        generators.random_scenario(rng, 4, radius_range=radius_range)
    assert len(calls) == 1  # the same objects: checked once
    for bad, match in (
        ({"radius_range": [0.3, 0.1]}, "radius_range must be"),
        ({"radius_range": (True, 0.3)}, r"radius_range\[0\] must be a real number"),
        ({"arena": -1.0}, "arena must be > 0"),
        ({"clearance": float("nan")}, "clearance must be finite"),
    ):
        with pytest.raises(ValueError, match=match):
            generators.random_scenario(rng, 4, **{"radius_range": radius_range, **bad})
    generators.random_scenario(
        rng, 4, radius_range=tuple([0.1, 0.3])
    )  # equal values, another object: checked
    assert len(calls) == 6
    # a list's values may change under the same identity: never reused
    values = [0.1, 0.3]
    generators.random_scenario(rng, 4, radius_range=values)
    values[0] = 0.5
    with pytest.raises(ValueError, match="radius_range must be"):
        generators.random_scenario(rng, 4, radius_range=values)


def test_check_random_arguments_takes_random_scenarios_keywords_defaults_and_errors(monkeypatch):
    """check_random_arguments checks what random_scenario would, with its defaults, without a draw."""
    calls = []
    original = generators._check_arguments
    monkeypatch.setattr(
        generators, "_check_arguments", lambda *a, **k: calls.append((a, k)) or original(*a, **k)
    )
    monkeypatch.setattr(generators, "_LAST_ARGUMENTS", [None])
    assert generators.check_random_arguments() is None
    assert generators.check_random_arguments(3, wall_clearance=0.4, name="ignored") is None
    generators.random_scenario(np.random.default_rng(0), 3, wall_clearance=0.4)
    defaults = (10, (0.1, 0.4), 3.0, 0.5, 0.25, None, 0.0, 0, 1000)
    mine = (3, (0.1, 0.4), 3.0, 0.5, 0.4, None, 0.0, 0, 1000)
    keys = "n_obstacles radius_range arena clearance wall_clearance min_distance max_speed n_moving max_tries"
    assert calls == [((), dict(zip(keys.split(), defaults))), ((), dict(zip(keys.split(), mine))), (mine, {})]
    for bad, match in (
        ({"wall_clearance": 3.0}, "wall_clearance must be below the arena's half width 3.0, got 3.0"),
        ({"n_moving": 11}, r"n_moving must be <= n_obstacles \(10\), got 11"),
        ({"max_tries": 0}, "max_tries must be > 0"),
    ):
        with pytest.raises(ValueError, match=match):
            generators.check_random_arguments(**bad)
        with pytest.raises(ValueError, match=match):
            generators.random_scenario(np.random.default_rng(0), **bad)
    with pytest.raises(TypeError, match="unexpected keyword argument 'arena_size'"):
        generators.check_random_arguments(arena_size=2.0)
