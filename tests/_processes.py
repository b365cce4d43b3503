"""Helpers of the tests that start processes: whether a process lives (Linux: reads ``/proc``), a wait
for an event, the check that workers end, and the cleanup of the processes that outlived a test."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterable
from pathlib import Path


def alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def wait_for(condition: Callable[[], bool], seconds: float, poll: float = 0.02) -> bool:
    """Poll ``condition()`` until it holds (True) or ``seconds`` have passed (False): a wait for an
    event, whose bound (the ``hang_timeout`` fixture) is only there to end a test that would hang."""
    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll)
    return True


def assert_all_end(pids: Iterable[int], seconds: float) -> None:
    """Wait until none of the workers ``pids`` is alive; fail if one still is after ``seconds``."""
    pids = list(pids)
    assert wait_for(lambda: not any(alive(p) for p in pids), seconds, poll=0.05), (
        "workers outlived their parent"
    )


def end_all(proc: subprocess.Popen, pids: Iterable[int]) -> None:
    """A test's cleanup: kill ``proc`` if it still runs, SIGKILL those of ``pids`` that are still alive."""
    if proc.poll() is None:
        proc.kill()
    kill_survivors(pids)


def kill_survivors(pids: Iterable[int]) -> None:
    """SIGKILL those of ``pids`` that are still alive (a test's cleanup)."""
    for pid in pids:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
