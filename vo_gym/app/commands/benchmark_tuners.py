"""``vo-gym benchmark-tuners``: every tuner on the paper's three robots x (paper-a3 + K random scenarios).

Writes ``results.csv``, ``convergence.csv``, ``table.md`` and ``convergence.png`` into ``--out``; see
:mod:`vo_gym.agents.tuning.benchmark`. The defaults (2 random scenarios, 3 seeds, 2 workers) run in a
few minutes.
"""

from __future__ import annotations

import argparse
import sys

from vo_gym.agents.pool import check_workers
from vo_gym.agents.tuning.benchmark import run_benchmark
from vo_gym.app.commands import (
    add_command,
    add_overwrite_argument,
    add_progress_argument,
    progress_from_args,
    same_named,
)
from vo_gym.app.commands.tune import option_check


def _budgets(items: list[str] | None) -> dict[str, int]:
    out: dict[str, int] = {}
    for item in items or ():
        name, sep, val = str(item).partition("=")
        try:
            if not sep:
                raise ValueError
            out[name.strip()] = int(val)
        except ValueError:
            raise ValueError(f"--budget expects TUNER=N (e.g. tpe=50), got {item!r}") from None
    return out


#: the line of ``vo-gym -h`` and the head of ``vo-gym benchmark-tuners -h``
HELP = "benchmark every tuner against the dense grid on the paper's robots and random scenarios"
DESCRIPTION = """Run each tuner with several seeds on the paper's three robot configurations x (paper-a3 + K
random scenarios); write results.csv, convergence.csv, table.md and convergence.png."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "benchmark-tuners", run, help=HELP, description=DESCRIPTION)
    p.add_argument("--out", default="benchmark-tuners", help="output folder (default ./benchmark-tuners)")
    p.add_argument(
        "--tuners", default="grid,ga,tpe,gp,cma,nsga2", help="comma-separated tuners (default all)"
    )
    p.add_argument(
        "--random", type=int, default=2, metavar="K", help="random scenarios besides paper-a3 (default 2)"
    )
    p.add_argument("--seeds", type=int, default=3, help="seeds per tuner and problem (default 3)")
    p.add_argument("--scenario-seed", type=int, default=0, help="seed of the random scenarios (default 0)")
    p.add_argument("--obstacles", type=int, default=10, help="obstacles per random scenario (default 10)")
    p.add_argument(
        "--reference-resolution",
        type=float,
        default=0.0005,
        help="resolution of the dense reference grid (default 0.0005)",
    )
    p.add_argument(
        "--budget", action="append", metavar="TUNER=N", help="override a tuner's default budget (repeatable)"
    )
    p.add_argument("--workers", type=int, default=2, help="parallel worker processes (default 2)")
    p.add_argument("--no-plot", action="store_true", help="do not draw convergence.png")
    add_progress_argument(p)
    add_overwrite_argument(p, "the files in --out")


def run(args: argparse.Namespace) -> int:
    tuners = [t.strip() for t in args.tuners.split(",") if t.strip()]
    if not tuners:
        raise ValueError(f"--tuners must name at least one tuner, got {args.tuners!r}")
    if args.random < 0:
        raise ValueError(f"--random must be >= 0, got {args.random}")
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    option_check("--workers", check_workers, args.workers)
    if not 0 < args.reference_resolution <= 0.1:
        raise ValueError(f"--reference-resolution must be in (0, 0.1], got {args.reference_resolution}")
    command = (
        "vo-gym benchmark-tuners " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["benchmark-tuners"] else ""
    )
    res = run_benchmark(
        args.out,
        tuners=tuners,
        k_random=args.random,
        budgets=_budgets(args.budget),
        n_obstacles=args.obstacles,
        progress=progress_from_args(args),
        plot=not args.no_plot,
        command=command.strip() or f"vo-gym benchmark-tuners --out {args.out}",
        **same_named(args, "seeds", "scenario_seed", "reference_resolution", "workers", "overwrite"),
    )
    with open(res["files"]["table"], encoding="utf-8") as fh:
        print(fh.read())
    print("wrote " + ", ".join(res["files"].values()))
    return 0
