"""Worker processes: the one pool of the λ table, the tuner benchmark and the RL experiment.

:func:`run_tasks` computes ``fn(task)`` for every task and hands each result to ``on_result`` as it
arrives (in the order they finish, with the task's index). With ``workers`` 1 or a single task it
runs them here, one after the other; otherwise in at most ``workers`` processes started with
``spawn`` (a fresh interpreter each, the same on every platform), so ``fn`` and the tasks must be
picklable: a module-level function and plain data.

A worker ends when its parent does, however the parent ends (SIGTERM, SIGKILL, a crash), so that no
orphan keeps computing a table row or training a policy: see :func:`die_with_parent`. When ``fn``
or ``on_result`` raises, or the caller is interrupted (Ctrl-C, the command line's SIGTERM), the tasks
not started yet are cancelled, the workers are ended at once with SIGKILL (the results of the tasks in
progress would reach no one, and a worker holds nothing to save) and the exception propagates. On an
interrupt, the results that had arrived but not reached ``on_result`` yet (several tasks may finish
together) are handed over first (:func:`hand_over_finished`): the λ table journals every row that was
finished.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, TypeVar

from vo_gym.core.config import check_real

__all__ = [
    "run_tasks",
    "hand_over_finished",
    "die_with_parent",
    "check_workers",
    "WATCHDOG_SECONDS",
    "SIGNAL_POLL_SECONDS",
    "MAX_WORKERS",
]

T = TypeVar("T")
R = TypeVar("R")

#: How often (seconds) a worker's watchdog checks that its parent is alive.
WATCHDOG_SECONDS = 0.5
#: How often (seconds) the parent, waiting for results, lets Python run the handler of a signal that
#: arrived on another of its threads.
SIGNAL_POLL_SECONDS = 0.2
#: The most worker processes (or local Ray CPUs) one request may start: each is a Python interpreter
#: with numpy, numba and the planner loaded (about 150 MB). Raise it to go beyond.
MAX_WORKERS: int = 64


def check_workers(workers: Any, name: str = "workers") -> int:
    """``workers`` as a whole number in ``[1, MAX_WORKERS]``; a one-line ``ValueError`` naming ``name``
    otherwise."""
    n = int(check_real(name, workers, positive=True, integer=True))
    if n > MAX_WORKERS:
        raise ValueError(
            f"{name} must be <= {MAX_WORKERS} (vo_gym.agents.pool.MAX_WORKERS: each worker is a process of "
            f"its own), got {workers!r}; to go beyond, raise vo_gym.agents.pool.MAX_WORKERS"
        )
    return n


def die_with_parent(parent: int) -> None:
    """Worker initializer: end this process when the parent ``parent`` dies (SIGTERM, SIGKILL...).

    On Linux the kernel delivers SIGKILL on the parent's death (``prctl(PR_SET_PDEATHSIG)``): a signal
    that no handler can ignore or delay, even while the worker holds the GIL in a long call of C code
    (a SIGTERM would wait for a Python handler that a library may have installed, or be ignored).
    Everywhere, a daemon thread polls ``os.getppid()`` and exits the process once it changes (the
    orphan is re-parented), which also covers a parent that died before the prctl call.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(WATCHDOG_SECONDS)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="vo-gym-parent-watchdog", daemon=True).start()


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    workers: int,
    on_result: Callable[[int, R], Any],
) -> None:
    """``on_result(i, fn(tasks[i]))`` for every task, here or in ``workers`` spawned processes.

    ``workers`` is a whole number in ``[1, MAX_WORKERS]`` (``ValueError`` otherwise); at most
    ``len(tasks)`` processes are started.
    """
    n = check_workers(workers)
    tasks = list(tasks)
    if n == 1 or len(tasks) <= 1:
        for i, task in enumerate(tasks):
            on_result(i, fn(task))
        return
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(
        max_workers=min(n, len(tasks)),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=die_with_parent,
        initargs=(os.getpid(),),
    )
    index: dict[Future, int] = {}
    delivered: set[Future] = set()
    try:
        index = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        pending = set(index)
        while pending:
            # a bounded wait: a signal that the kernel hands to another thread (the executor's, or one of
            # the caller's) runs its Python handler only when the main thread runs bytecode again; an
            # unbounded wait would never return to let SIGTERM or Ctrl-C end the run
            finished, pending = wait(pending, timeout=SIGNAL_POLL_SECONDS, return_when=FIRST_COMPLETED)
            for f in finished:
                delivered.add(f)  # handed over once, even if on_result is interrupted part way
                on_result(index[f], f.result())
    except BaseException as exc:
        # end the workers now rather than wait for the tasks in progress (their results would come too late)
        # SIGKILL: a worker holds nothing to save (only the caller writes), and it cannot ignore it
        workers = set(multiprocessing.active_children()) - before
        for p in workers:
            p.kill()
        for p in workers:
            p.join()
        if not isinstance(exc, Exception):  # an interrupt (Ctrl-C, SIGTERM), not a failure
            hand_over_finished(index, delivered, on_result)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def hand_over_finished(
    index: dict[Future, int], delivered: set[Future], on_result: Callable[[int, Any], Any]
) -> list[int]:
    """On an interrupt: ``on_result`` for every task whose result had arrived but was not handed over
    yet (``index`` maps each future to its task's index, ``delivered`` holds those handed over), in
    the order of the tasks, so that no finished result is lost. Failed and unfinished tasks are
    skipped; if ``on_result`` raises, the others are skipped too (the interrupt propagates anyway).
    Returns the indices handed over."""
    done = []
    for f, i in sorted(index.items(), key=lambda item: item[1]):
        if f in delivered or not f.done() or f.cancelled() or f.exception() is not None:
            continue
        delivered.add(f)
        try:
            on_result(i, f.result())
        except BaseException:
            break
        done.append(i)
    return done
