"""What the benchmark scripts share: the best time of repeated calls, pinning to cores, and the line
that says where a benchmark ran (import it from a script in this folder: ``from _bench import ...``)."""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable

import numpy as np


def timing_parser(doc: str, *, sizes: str, sizes_help: str) -> argparse.ArgumentParser:
    """A script's parser with the options of a timing over sizes: ``--sizes``, ``--repeats`` (the best
    kept) and ``--cores`` (see :func:`parse_timing`)."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default=sizes, help=sizes_help)
    ap.add_argument("--repeats", type=int, default=5, help="timed repeats per measurement (best kept)")
    ap.add_argument("--cores", default="0", help="pin to these cores ('' to not pin)")
    return ap


def parse_timing(ap: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """The arguments of a :func:`timing_parser` parser; ``--repeats`` checked, the process pinned."""
    args = ap.parse_args(argv)
    if args.repeats < 1:
        raise SystemExit(f"--repeats must be >= 1, got {args.repeats}")
    pin(args.cores)
    return args


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """The best wall time of ``repeats`` calls, seconds (the least disturbed run)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def pin(cores: str) -> None:
    """Pin this process (and what it starts) to the comma-separated ``cores``; ``''`` leaves it as it is."""
    if cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {int(c) for c in cores.split(",")})


def add_pin_argument(p: argparse.ArgumentParser, note: str = "") -> None:
    """``--pin``: pin the process to one core (:func:`pin_one_core`); ``note`` is added to the help."""
    p.add_argument("--pin", action="store_true", help="pin the process to one core" + note)


def pin_one_core() -> int | None:
    """Pin this process to the lowest of the cores it may run on; that core (``None`` where processes
    cannot be pinned)."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    cpu = min(os.sched_getaffinity(0))
    pin(str(cpu))
    return cpu


def print_header(*columns: str) -> None:
    """Print a table's header (the ``columns``, joined by a space) and a rule under it."""
    header = " ".join(columns)
    print(header)
    print("-" * len(header))


def machine(*, load: bool = False, **versions: str) -> str:
    """``python X, numpy Y, <name> <version>..., cores [...]`` (and the load average with ``load``)."""
    parts = [f"python {platform.python_version()}", f"numpy {np.__version__}"]
    parts += [f"{name} {v}" for name, v in versions.items()]
    parts.append(f"cores {sorted(os.sched_getaffinity(0))}")
    if load:
        parts.append(f"load {os.getloadavg()[0]:.2f}")
    return ", ".join(parts)
