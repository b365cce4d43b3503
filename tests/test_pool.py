"""The worker pool of the λ table, the tuner benchmark and the RL experiment (vo_gym.agents.pool)."""

import math
import multiprocessing
import os
import subprocess
import sys
import time
from concurrent.futures import Future
from pathlib import Path

import pytest
from _processes import alive, assert_all_end, end_all, kill_survivors

from vo_gym.agents.pool import hand_over_finished, run_tasks


def test_in_this_process_every_result_comes_with_its_task_index():
    got = []
    run_tasks(math.factorial, [3, 0, 5], 1, lambda i, r: got.append((i, r)))
    assert got == [(0, 6), (1, 1), (2, 120)]
    got.clear()
    run_tasks(abs, [-7], 4, lambda i, r: got.append((i, r, os.getpid())))  # one task: no process is started
    assert got == [(0, 7, os.getpid())]


@pytest.mark.integration
def test_in_worker_processes_every_result_comes_with_its_task_index():
    got = {}
    run_tasks(math.factorial, [3, 0, 5, 4], 2, lambda i, r: got.__setitem__(i, r))
    assert got == {0: 6, 1: 1, 2: 120, 3: 24}


@pytest.mark.integration
def test_an_error_in_a_worker_reaches_the_caller():
    with pytest.raises(ValueError, match="math domain error"):
        run_tasks(math.sqrt, [4.0, -1.0, 9.0], 2, lambda i, r: None)


@pytest.mark.integration
def test_an_interrupted_caller_ends_the_workers_instead_of_waiting_for_their_tasks():
    def interrupt(i, result):
        raise KeyboardInterrupt

    # the first task would sleep for an hour: run_tasks returns only because its worker is ended
    with pytest.raises(KeyboardInterrupt):
        run_tasks(time.sleep, [3600, 0], 2, interrupt)
    assert multiprocessing.active_children() == []


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_bad_worker_counts_are_refused(workers):
    with pytest.raises(ValueError, match="workers"):
        run_tasks(abs, [1, 2], workers, lambda i, r: None)


def _future(result=None, exc=None, done=True):
    f = Future()
    if done:
        f.set_exception(exc) if exc is not None else f.set_result(result)
    return f


def test_on_an_interrupt_every_result_that_had_arrived_is_handed_over_once():
    fs = [_future(10), _future(11), _future(exc=ValueError("failed")), _future(done=False), _future(14)]
    index = {f: i for i, f in enumerate(fs)}
    got = []
    # task 0 was handed over before the interrupt; 2 failed and 3 is still running: neither is handed over
    assert hand_over_finished(index, {fs[0]}, lambda i, r: got.append((i, r))) == [1, 4]
    assert got == [(1, 11), (4, 14)]
    delivered = set(fs[:1])

    def broken(i, r):
        raise OSError("disk full")

    assert hand_over_finished(index, delivered, broken) == []  # a failing on_result ends the hand-over
    assert fs[1] in delivered and fs[4] not in delivered


@pytest.mark.integration
def test_results_that_arrive_together_survive_an_interrupt_while_the_first_is_handed_over(monkeypatch):
    import vo_gym.agents.pool as pool

    real_wait = pool.wait

    def all_then_one(fs, timeout=None, return_when="ALL_COMPLETED"):
        done, _ = real_wait(fs, return_when="ALL_COMPLETED")  # every task has finished ...
        first = sorted(done, key=id)[0]
        return {first}, set(fs) - {first}  # ... but the first call hands over one of them

    monkeypatch.setattr(pool, "wait", all_then_one)
    got = {}

    def interrupted_once(i, r):
        got[i] = r
        if len(got) == 1:
            raise KeyboardInterrupt  # Ctrl-C while the first row is being journalled

    with pytest.raises(KeyboardInterrupt):
        run_tasks(math.factorial, [3, 4, 5], 2, interrupted_once)
    assert got == {0: 6, 1: 24, 2: 120}


def _stubborn_module(folder: Path) -> None:
    """A worker function that ignores SIGTERM and then holds the GIL for hours (one C call), so that
    neither a Python signal handler nor the watchdog thread can run in it."""
    (folder / "stubborn_worker.py").write_text(
        "import os, signal\n\n\n"
        "def hold(i):\n"
        "    signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
        "    open(os.path.join(os.environ['VO_GYM_TEST_MARKS'], str(os.getpid())), 'w').close()\n"
        "    return sum(range(10**15))\n"
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.integration
def test_workers_that_ignore_sigterm_and_hold_the_gil_end_with_their_killed_parent(
    tmp_path, headless_env, hang_timeout
):
    _stubborn_module(tmp_path)
    marks = tmp_path / "marks"
    marks.mkdir()
    env = {**headless_env, "PYTHONPATH": str(tmp_path), "VO_GYM_TEST_MARKS": str(marks)}
    code = (
        "from vo_gym.agents.pool import run_tasks\nimport stubborn_worker\n"
        "run_tasks(stubborn_worker.hold, [0, 1], 2, lambda i, r: None)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], env=env)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + hang_timeout
        while len(workers) < 2:  # each worker writes its pid once it has started to hold the GIL
            assert parent.poll() is None and time.monotonic() < deadline, "the workers did not start"
            workers = [int(p.name) for p in marks.iterdir()]
            time.sleep(0.05)
        parent.kill()
        parent.wait(timeout=hang_timeout)
        assert_all_end(workers, hang_timeout)
    finally:
        end_all(parent, workers)


@pytest.mark.integration
@pytest.mark.parametrize(
    "send",
    [
        "os.kill(os.getpid(), signal.SIGINT)",
        # the signal on another thread than the main one (the kernel may pick any thread for a Ctrl-C):
        # an unbounded wait in run_tasks never returned to run Python's handler (seen under load)
        "signal.pthread_kill(threading.get_ident(), signal.SIGINT)",
    ],
    ids=["to-the-process", "on-another-thread"],
)
def test_an_interrupt_ends_workers_that_ignore_sigterm(tmp_path, headless_env, hang_timeout, send):
    """Ctrl-C in the caller while both workers hold the GIL and ignore SIGTERM: run_tasks returns (it
    does not wait on workers that a SIGTERM would not end) and leaves no worker behind."""
    _stubborn_module(tmp_path)
    marks = tmp_path / "marks"
    marks.mkdir()
    env = {**headless_env, "PYTHONPATH": str(tmp_path), "VO_GYM_TEST_MARKS": str(marks)}
    code = """
import multiprocessing, os, signal, threading, time
from vo_gym.agents.pool import run_tasks
import stubborn_worker

def interrupt_when_both_hold():
    while len(os.listdir(os.environ["VO_GYM_TEST_MARKS"])) < 2:
        time.sleep(0.05)
    SEND

threading.Thread(target=interrupt_when_both_hold, daemon=True).start()
try:
    run_tasks(stubborn_worker.hold, [0, 1], 2, lambda i, r: None)
except KeyboardInterrupt:
    print("interrupted", len(multiprocessing.active_children()))
""".replace("SEND", send)
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=hang_timeout
    )
    try:
        assert res.stdout.split() == ["interrupted", "0"], res.stderr
        assert not any(alive(int(p.name)) for p in marks.iterdir())
    finally:
        kill_survivors(int(p.name) for p in marks.iterdir())
