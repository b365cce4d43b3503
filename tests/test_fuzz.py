"""Issue 17, item 9: property-based tests (Hypothesis) of what a careless or hostile user passes.

Three surfaces, each with one property:

- **scenario files** (JSON and TOML, valid and broken: huge integers, integers beyond Python's digit
  limit, booleans, complex-looking strings, deep nesting, wrong shapes) and **data files** (YAML too, as
  ``config.yml`` is read): a :class:`~vo_gym.core.scenarios.Scenario` whose numbers are finite, or one
  ``ValueError`` line;
- **env arguments** of both envs, single and native vector: the env is made, reset and stepped with
  finite observations and rewards, or one ``ValueError`` line;
- **CLI arguments** of every subcommand, drawn from its own parser (every option, hostile values), run
  in-process through :func:`vo_gym.app.cli.main` with stderr captured: success, or an exit code of 1 or
  2 with one line ``vo-gym CMD: error: ...`` (after argparse's usage for a parse error), never a
  traceback. The work a command would start once its arguments are accepted (the planner, a training's
  ``learn``, a benchmark's problems) is replaced by a sentinel: reaching it is success.

The memory property (a refused request allocates nothing) runs in a subprocess under ``RLIMIT_AS``:
tests/test_bounds_memory.py.

The default run draws a few examples of each (seconds); the slow tier (``-m slow``) draws thousands.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("hypothesis", reason="hypothesis (the dev extra) is not installed")

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import vo_gym  # noqa: F401  (registers the envs)
from vo_gym.core import datafiles
from vo_gym.core.scenarios import Scenario, load_scenario

FAST = settings(
    max_examples=8, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck), database=None
)
FULL = settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck), database=None)
FULL_ENV = settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck), database=None)


def _one_line_value_error(exc: BaseException) -> None:
    assert isinstance(exc, ValueError), f"{type(exc).__name__}: {exc}"
    text = str(exc)
    assert text and "\n" not in text, repr(text)


# -- values ---------------------------------------------------------------------------------------------
HUGE_INTS = st.sampled_from([2**31, 2**63, 2**64, 10**30, -(10**30), int("1" + "0" * 400), -(2**1100)])
NUMBERS = st.one_of(
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-10, 10),
    HUGE_INTS,
)
SCALARS = st.one_of(
    NUMBERS, st.booleans(), st.none(), st.text(max_size=8), st.sampled_from(["1", "0.5", "nan"])
)


def _nested(depth: int) -> Any:
    value: Any = 0
    for _ in range(depth):
        value = [value]
    return value


VALUES = st.recursive(
    SCALARS,
    lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)
POINTS = st.one_of(st.lists(NUMBERS, min_size=2, max_size=2), VALUES)
OBSTACLE = st.fixed_dictionaries(
    {"center": POINTS},
    optional={"radius": st.one_of(NUMBERS, VALUES), "velocity": POINTS, "group": VALUES},
)
SCENARIO = st.fixed_dictionaries(
    {"start": POINTS, "goal": POINTS},
    optional={
        "name": st.one_of(st.text(max_size=10), VALUES),
        "obstacles": st.one_of(st.lists(OBSTACLE, max_size=4), VALUES),
        "field": st.one_of(st.dictionaries(st.sampled_from(["zeta", "eta", "rho0", "x"]), NUMBERS), VALUES),
        "bounds": VALUES,
        "deep": st.integers(0, 200).map(_nested),  # beyond datafiles.MAX_DEPTH; deeper: BROKEN
    },
)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return '""'  # None: TOML has no null


def _toml(data: dict) -> str:
    return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in data.items())


def _json(data: Any) -> str:
    import sys

    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 20_000))  # json.dumps of a deep list (the file, not the reader)
    try:
        return json.dumps(data)
    finally:
        sys.setrecursionlimit(old)


#: Nesting depths: around datafiles.MAX_DEPTH (64), around Python's recursion limit (1000), and the
#: issue's TOML of 100,000 levels (rare: a parser's recursion to its limit is slow).
DEPTHS = st.one_of(st.integers(1, 1200), st.sampled_from([64, 65, 999, 1001, 3002]), st.just(100_000))
BROKEN = st.one_of(
    st.text(max_size=40),
    st.binary(max_size=40).map(lambda b: b.decode("latin-1")),
    DEPTHS.map(lambda n: "[" * n + "]" * n),
    DEPTHS.map(lambda n: "a = " + "[" * n + "]" * n),
    DEPTHS.map(lambda n: '{"a": ' * n + "1" + "}" * n),
    st.just('{"start": [1' + "0" * 5000 + ', 0], "goal": [1, 0]}'),  # beyond the digit limit
    st.just("start = [1" + "0" * 400 + ", 0]\ngoal = [1, 0]\n"),
)


def _check_scenario_file(path: Path) -> None:
    try:
        sc = load_scenario(path)
    except Exception as exc:  # noqa: BLE001 -- the property: a ValueError of one line, nothing else
        _one_line_value_error(exc)
        return
    assert isinstance(sc, Scenario)
    assert np.isfinite(sc.start).all() and np.isfinite(sc.goal).all()
    assert np.isfinite(sc.centers).all() and np.isfinite(sc.radii).all()


def _scenario_files(data: dict | str, fmt: str, tmp: Path) -> None:
    text = data if isinstance(data, str) else (_json(data) if fmt == "json" else _toml(data))
    path = tmp / f"s.{fmt}"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _check_scenario_file(path)


def _scenario_property(data: Any, fmt: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        _scenario_files(data, fmt, Path(d))


@FAST
@given(data=st.one_of(SCENARIO, BROKEN), fmt=st.sampled_from(["json", "toml"]))
def test_fuzz_scenario_files_sample(data, fmt):
    _scenario_property(data, fmt)


@pytest.mark.slow
@FULL
@given(data=st.one_of(SCENARIO, BROKEN), fmt=st.sampled_from(["json", "toml"]))
def test_fuzz_scenario_files(data, fmt):
    _scenario_property(data, fmt)


def _data_property(text: str, fmt: str) -> None:
    try:
        datafiles.parse(text, fmt, where="fuzz")
    except Exception as exc:  # noqa: BLE001
        _one_line_value_error(exc)


YAML_TEXT = st.one_of(
    BROKEN,
    DEPTHS.map(lambda n: "a: " + "[" * n + "]" * n),
    DEPTHS.map(lambda n: "- " * n + "1"),
    st.integers(1, 40).map(
        lambda n: (
            "a: &a [1]\n"
            + "".join(f"a{i}: &a{i} [*a{i - 1 if i else ''}, *a{i - 1 if i else ''}]\n" for i in range(n))
        )
    ),
    st.just("a: !!python/object/apply:os.system ['true']"),
    st.just("a: 1" + "0" * 5000),
)


@FAST
@given(text=YAML_TEXT)
def test_fuzz_yaml_sample(text):
    _data_property(text, "yaml")


@pytest.mark.slow
@FULL
@given(text=YAML_TEXT, fmt=st.sampled_from(["yaml", "json", "toml"]))
def test_fuzz_data_files(text, fmt):
    _data_property(text, fmt)


# -- env arguments -----------------------------------------------------------------------------------------
ENV_VALUES = st.one_of(
    NUMBERS,
    st.booleans(),
    st.none(),
    st.text(max_size=6),
    st.sampled_from([0.5 + 1j, "random", "moving", "paper-a3", "lidar", "exact", [0.1, 0.2], {}]),
)
VO_KWARGS = {
    "scenario": st.one_of(st.sampled_from(["random", "moving", "paper-a3", "nope", ""]), ENV_VALUES),
    "diameter": ENV_VALUES,
    "step": ENV_VALUES,
    "margin": ENV_VALUES,
    "sensing": ENV_VALUES,
    "lam": ENV_VALUES,
    "max_steps": ENV_VALUES,
    "n_obstacles": st.one_of(st.integers(-2, 1000), ENV_VALUES),
    "lidar_beams": st.one_of(st.integers(-2, 3600), ENV_VALUES),
    "lidar_range": ENV_VALUES,
    "dt": ENV_VALUES,
    "substeps": st.one_of(st.integers(-2, 50), ENV_VALUES),
    "loop_speed": ENV_VALUES,
    "progress_weight": ENV_VALUES,
    "reach_bonus": ENV_VALUES,
    "collision_penalty": ENV_VALUES,
    "max_goal_distance": ENV_VALUES,
    "render_size": ENV_VALUES,
    "virtual_obstacle": ENV_VALUES,
    "guide": ENV_VALUES,
    "scenario_options": st.one_of(
        st.dictionaries(st.sampled_from(["max_tries", "n_obstacles", "x"]), ENV_VALUES), ENV_VALUES
    ),
}
LT_KWARGS = {
    "scenario": st.one_of(st.sampled_from(["random", "paper-a3", "nope"]), ENV_VALUES),
    "n_obstacles": st.one_of(st.integers(-2, 1000), ENV_VALUES),
    "diameter": st.one_of(ENV_VALUES, st.tuples(NUMBERS, NUMBERS)),
    "step": st.one_of(ENV_VALUES, st.tuples(NUMBERS, NUMBERS)),
    "margin": st.one_of(ENV_VALUES, st.tuples(NUMBERS, NUMBERS)),
    "randomize": ENV_VALUES,
    "step_le_radius": ENV_VALUES,
    "failure_penalty": ENV_VALUES,
    "collision_blind": ENV_VALUES,
    "record_path": ENV_VALUES,
}
ENV_KWARGS = {"vo_gym/VirtualObstacle-v0": VO_KWARGS, "vo_gym/LambdaTuning-v0": LT_KWARGS}


def _kwargs(env_id: str):
    table = ENV_KWARGS[env_id]
    return st.lists(st.sampled_from(sorted(table)), max_size=3, unique=True).flatmap(
        lambda keys: st.fixed_dictionaries({k: table[k] for k in keys})
    )


ACTIONS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.5 + 1j, True, None, "0.5", [0.5], [[0.5]], [0.5, 0.5]]),
)


def _finite(*arrays: Any) -> bool:
    return all(np.isfinite(np.asarray(a, dtype=np.float64)).all() for a in arrays)


def _env_property(env_id: str, kwargs: dict, vector: bool, action: Any) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if vector:
                env = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
            else:
                env = gym.make(env_id, **kwargs)
    except Exception as exc:  # noqa: BLE001
        _one_line_value_error(exc)
        return
    try:
        obs, _ = env.reset(seed=0)
        assert _finite(obs)
        good = np.full((2, 1) if vector else (1,), 0.5, dtype=np.float32)
        obs, reward, *_ = env.step(good)
        assert _finite(obs, reward)
        env.reset(seed=1)
        bad = np.full((2, 1), action, dtype=object) if vector and not isinstance(action, list) else action
        try:
            obs, reward, *_ = env.unwrapped.step(bad) if not vector else env.step(bad)
        except Exception as exc:  # noqa: BLE001
            _one_line_value_error(exc)
        else:
            assert _finite(obs, reward)
    finally:
        env.close()


ENV_CASES = dict(
    env_id=st.sampled_from(sorted(ENV_KWARGS)),
    vector=st.booleans(),
    action=ACTIONS,
    data=st.data(),
)


@FAST
@given(**ENV_CASES)
def test_fuzz_env_arguments_sample(env_id, vector, action, data):
    _env_property(env_id, data.draw(_kwargs(env_id)), vector, action)


@pytest.mark.slow
@FULL_ENV
@given(**ENV_CASES)
def test_fuzz_env_arguments(env_id, vector, action, data):
    _env_property(env_id, data.draw(_kwargs(env_id)), vector, action)


# -- CLI arguments -----------------------------------------------------------------------------------------
class Reached(BaseException):
    """The work a command starts once its arguments are accepted (not caught by the CLI)."""


def _reached(*args, **kwargs):
    raise Reached


#: What each command would start once its arguments are accepted (module, attribute).
WORK = {
    "tune": [("vo_gym.agents.tuning.objective", "rollout_batch")],
    "check-lambda": [("vo_gym.agents.tuning.objective", "rollout_batch")],
    "table": [
        ("vo_gym.agents.tuning.table", "run_tasks"),
        ("vo_gym.agents.tuning.table", "tune_rows"),
        ("vo_gym.agents.tuning.table", "tune_row"),
    ],
    "benchmark-tuners": [("vo_gym.agents.tuning.benchmark", "make_problems")],
    "reproduce": [("vo_gym.app.reproduce.report", "reproduce_table")],
    "play": [("vo_gym.app.commands.play", "_play")],
    "train": [("stable_baselines3", "learn")],  # every algorithm's learn (each overrides its base's)
    "evaluate": [("vo_gym.agents.rl.evaluate", "load_run")],
    "rl-experiment": [("vo_gym.app.commands.rl_experiment", "run_step")],
    "barn": [("vo_gym.app.commands.barn", "barn_benchmark")],
}
#: Arguments that make a command runnable, unless the fuzzer gives the option itself.
BASE = {
    "tune": {"--diameter": "0.3", "--margin": "0.113", "--step": "0.1"},
    "check-lambda": {"--lam": "0.5", "--n": "2"},
    "table": {
        "--diameters": "0.3",
        "--steps": "0.1",
        "--margins": "0.113",
        "--out": "t/tab",
        "--workers": "1",
    },
    "reproduce": {"--out": "r", "--no-figures": None, "--quiet": None},
    "play": {"--out": "p.gif"},
    "train": {"--out": "run", "--timesteps": "64"},
    "evaluate": {"--run": "nowhere"},
    "benchmark-tuners": {"--out": "b", "--workers": "1"},
    "rl-experiment": {},
    "barn": {"--scenario": "barn:0", "--out": "barn.json"},
}
#: Options left alone: they reach a network (``--ray``, ``--storage``) or the checkout (``--write-docs``).
SKIP = {"--ray", "--storage", "--study-name", "--write-docs", "--root", "--extra-root", "--episodes-dir"}

HOSTILE = st.sampled_from(
    [
        "0", "1", "-1", "2", "2147483648", "9" * 30, "1" + "0" * 5000, "nan", "inf", "-inf", "1e400",
        "1e-300", "5e-6", "0.5", "", " ", "abc", "../x", "a" * 300, "1,2", "0:1:0.1", "0:1e9:1e-9",
        "random", "paper-a3", "moving", "map:nope", "{}", "[[[[", "x.gif", "x.mp4", "lam=1e300",
        "n_envs=100000", "hyperparams.buffer_size=100000000000", "device=foo", "grid", "tpe", "ppo", "sac",
        "final", "mean", "worst", "lam", "lam,eta", "eta=0:1e300", "lam=1:0",
    ]
)  # fmt: skip


def _commands() -> dict[str, argparse.ArgumentParser]:
    from vo_gym.app.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


COMMANDS = _commands()


def _options(cmd: str) -> list[argparse.Action]:
    return [
        a
        for a in COMMANDS[cmd]._actions
        if not isinstance(a, argparse._HelpAction) and not (set(a.option_strings) & SKIP)
    ]


def _value(action: argparse.Action):
    choices = [str(c) for c in action.choices] if action.choices else []
    return st.one_of(HOSTILE, st.text(max_size=12), *([st.sampled_from(choices)] if choices else []))


@st.composite
def argvs(draw, cmd: str | None = None) -> list[str]:
    cmd = cmd or draw(st.sampled_from(sorted(COMMANDS)))
    actions = _options(cmd)
    chosen = draw(st.lists(st.sampled_from(actions), max_size=4, unique_by=id))
    argv, given_ = [cmd], set()
    positional = [a for a in actions if not a.option_strings]
    for a in positional:  # rl-experiment's step
        argv.append(draw(_value(a)))
    for a in chosen:
        if not a.option_strings:
            continue
        opt = draw(st.sampled_from(a.option_strings))
        given_.update(a.option_strings)
        if a.nargs == 0:
            argv.append(opt)
        else:
            argv += [opt, draw(_value(a))]
    for opt, value in BASE[cmd].items():
        if opt not in given_:
            argv += [opt] if value is None else [opt, value]
    return argv


def _sb3_classes() -> list[type]:
    """The SB3 algorithm classes and their bases (each may define its own ``learn``)."""
    import stable_baselines3 as sb3

    return sorted(
        {c for algo in (sb3.PPO, sb3.SAC, sb3.TD3, sb3.A2C, sb3.DDPG) for c in algo.__mro__}, key=str
    )


def _run_cli(argv: list[str]) -> None:
    """The property: ``main(argv)`` succeeds (or reaches the work), or fails with one error line."""
    import importlib

    from vo_gym.app.cli import main

    cmd = argv[0]
    if cmd in ("train", "evaluate", "rl-experiment"):
        pytest.importorskip("stable_baselines3", reason="the rl extra is not installed")
    patches = []
    for module, attr in WORK[cmd]:
        if module == "stable_baselines3":
            patches += [(cls, attr, cls.__dict__[attr]) for cls in _sb3_classes() if attr in cls.__dict__]
        else:
            obj = importlib.import_module(module)
            patches.append((obj, attr, getattr(obj, attr)))
    err, out = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)
        for obj, attr, _ in patches:
            setattr(obj, attr, _reached)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    rc = main(argv)
                except Reached:
                    return
                except SystemExit as exc:  # argparse: usage, then one error line
                    rc = exc.code
                    lines = err.getvalue().strip().splitlines()
                    assert rc == 2 and lines, (argv, rc, err.getvalue())
                    assert lines[0].startswith("usage: ") and "Traceback" not in err.getvalue(), (
                        err.getvalue()
                    )
                    assert lines[-1].startswith(f"vo-gym {cmd}: error: "), lines[-1]
                    return
        finally:
            for obj, attr, old in patches:
                setattr(obj, attr, old)
            os.chdir(cwd)
    text = err.getvalue()
    if rc == 0:
        assert "Traceback" not in text, text
        return
    # the command's own warnings (``warning: step=... exceeds the robot radius``) may come first
    lines = [line for line in text.strip().splitlines() if not line.startswith("warning: ")]
    assert rc in (1, 2), (argv, rc, text)
    assert len(lines) == 1 and lines[0].startswith(f"vo-gym {cmd}: error: "), (argv, text)


@FAST
@given(argv=argvs())
def test_fuzz_cli_sample(argv):
    _run_cli(argv)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", sorted(COMMANDS))
@settings(max_examples=500, deadline=None, suppress_health_check=list(HealthCheck), database=None)
@given(data=st.data())
def test_fuzz_cli(cmd, data):
    _run_cli(data.draw(argvs(cmd)))
