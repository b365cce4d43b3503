"""Issue 17, item 2: a request beyond a cap is refused before anything is allocated. Each request of the
issue (they grew to 4-5.5 GB and were killed) runs through ``vo_gym.app.cli.main`` in a subprocess whose
address space is capped (``RLIMIT_AS``): a regression fails fast with a ``MemoryError`` (a traceback, not
the one refusal line) instead of eating the machine. No timing is measured."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

resource = pytest.importorskip("resource")

pytestmark = pytest.mark.integration  # a subprocess each (the integration tier)

#: The address space of the subprocess: its imports (numpy, numba, pymunk; torch for ``train``) need
#: under 1 GiB here; every request below asked for more than 4 GiB before its cap.
LIMIT = 3 * 2**30

SCRIPT = textwrap.dedent(
    """
    import contextlib, io, json, resource, sys
    resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
    from vo_gym.app.cli import main
    out = []
    for argv in json.loads(sys.argv[1]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv)
            except BaseException as exc:  # a MemoryError, a SystemExit of argparse
                rc = repr(exc)
        out.append([argv, rc, err.getvalue()])
    print(json.dumps(out))
    """
)


def _refused_in_bounded_memory(cases: list[tuple[list[str], str]], cwd, env, timeout) -> None:
    argvs = [argv for argv, _ in cases]
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT.format(limit=LIMIT), json.dumps(argvs)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads(proc.stdout.strip().splitlines()[-1])
    for (argv, match), (_, rc, err) in zip(cases, results, strict=True):
        lines = err.strip().splitlines()
        assert rc == 2, (argv, rc, err[-2000:])
        assert len(lines) == 1 and lines[0].startswith(f"vo-gym {argv[0]}: error: "), (argv, err[-2000:])
        assert match in lines[0], (argv, lines[0])


ROBOT = ["--diameter", "0.3", "--margin", "0.113", "--step", "0.1"]
TABLE = ["table", "--diameters", "0.3", "--steps", "0.1", "--margins", "0.1", "--out", "t"]

CORE_CASES = [
    (["check-lambda", "--lam", "0.5", "--obstacles", "2147483648"], "MAX_OBSTACLES"),
    (["check-lambda", "--lam", "0.5", "--n", "2147483648"], "MAX_SCENARIOS"),
    (["tune", *ROBOT, "--random", "1", "--obstacles", "300000000"], "MAX_OBSTACLES"),
    (["tune", *ROBOT, "--random", "100000000"], "MAX_SCENARIOS"),
    (["tune", "--diameter", "0.3", "--margin", "0.1", "--step", "5e-6"], "MAX_PATH_STEPS"),
    (["benchmark-tuners", "--out", "b", "--seeds", "100000000"], "MAX_PATH_STEPS"),
    (["benchmark-tuners", "--out", "b", "--random", "100000000"], "k_random must be <= 1000"),
    (["benchmark-tuners", "--out", "b", "--workers", "2147483648"], "MAX_WORKERS"),
    ([*TABLE, "--random", "100000000"], "MAX_SCENARIOS"),
    (["play", "--size", "4096", "--out", "p.gif"], "MAX_GIF_BYTES"),
    (["play", "--max-steps", "1000000", "--out", "p.gif"], "MAX_GIF_BYTES"),
]  # fmt: skip

RL_CASES = [
    (["train", "--out", "r", "--set", "n_envs=100000"], "MAX_N_ENVS"),
    (["train", "--out", "r", "--set", "hyperparams.buffer_size=100000000000"], "buffer_size must be"),
    (["train", "--out", "r", "--set", "hyperparams.buffer_size=100000000"], "MAX_BUFFER_BYTES"),
    (["train", "--out", "r", "--set", "hyperparams.policy_kwargs.net_arch=[200000,200000]"], "MAX_LAYERS"),
    (
        ["train", "--out", "r", "--set", "hyperparams.policy_kwargs.net_arch=[4096,4096,4096]"],
        "MAX_NET_PARAM",
    ),
]


def test_the_issues_requests_are_refused_in_bounded_memory(tmp_path, headless_env, hang_timeout):
    big = tmp_path / "big.json"  # a scenario file of 200,000 obstacles (was: read, then grew without limit)
    obstacles = ",".join('{"center": [0.5, 0.5], "radius": 0.01}' for _ in range(200_000))
    big.write_text('{"start": [0, 0], "goal": [1, 0], "obstacles": [' + obstacles + "]}")
    cases = [*CORE_CASES, (["tune", *ROBOT, "--scenario", str(big)], "MAX_VALUES")]
    _refused_in_bounded_memory(cases, tmp_path, headless_env, hang_timeout)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json"]  # nothing written


@pytest.mark.extra("rl")
def test_the_issues_training_requests_are_refused_in_bounded_memory(tmp_path, headless_env, hang_timeout):
    _refused_in_bounded_memory(RL_CASES, tmp_path, headless_env, hang_timeout)
    assert list(tmp_path.iterdir()) == []
