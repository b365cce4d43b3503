"""``vo-gym table``: the optimal lam for every combination of diameters, steps and margins.

Writes ``FILE.csv`` (appended row by row, the run's journal), ``FILE.json`` and the heatmap
``FILE.png``; runs the combinations in parallel worker processes, or on Ray with ``--ray ADDRESS``
(``--ray local`` starts a local Ray instance). An interrupted run, started again with the same
arguments, computes only the rows that are missing: ``FILE.meta.json`` (the settings) is what makes the
files the table's own; any other existing file of these names is refused unless ``--overwrite``.
See :mod:`vo_gym.agents.tuning.table`.
"""

from __future__ import annotations

import argparse

from vo_gym.agents.pool import check_workers
from vo_gym.agents.tuning.table import TableSpec, make_table, parse_values
from vo_gym.app.commands import add_command, add_overwrite_argument
from vo_gym.app.commands.tune import (
    add_objective_arguments,
    add_tuner_arguments,
    objective_from_args,
    option_check,
    tuner_options,
)
from vo_gym.core.paper import DEFAULT_ROBOT

#: the line of ``vo-gym -h`` and the head of ``vo-gym table -h``
HELP = "the lam table: tune every combination of diameters x steps x margins (parallel, resumable)"
DESCRIPTION = """Tune lam for every combination of robot diameters, steps and margins; write CSV, JSON and a
heatmap. Values are comma-separated lists or START:STOP:STEP ranges (STOP included), metres."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "table", run, help=HELP, description=DESCRIPTION)
    p.add_argument("--diameters", required=True, help="robot diameters, e.g. 0.3,0.4,0.7 or 0.2:0.8:0.1")
    p.add_argument("--steps", required=True, help="step sizes, e.g. 0.1,0.2")
    p.add_argument("--margins", required=True, help="safety margins, e.g. 0.1,0.2,0.3")
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="output stem, taken literally (lam_0.1 writes lam_0.1.csv): FILE.csv, FILE.json, FILE.png and "
        "FILE.meta.json (the run's settings, which make the files the table's own when it resumes)",
    )
    p.add_argument(
        "--workers", type=int, default=None, help="parallel worker processes or Ray CPUs (default: all cores)"
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="run the rows as Ray tasks on the cluster at ADDRESS ('local' starts a local Ray instance)",
    )
    p.add_argument(
        "--skip-step-over-radius",
        action="store_true",
        help="leave out the combinations whose step exceeds the radius (default: keep them, flagged)",
    )
    p.add_argument("--no-plot", action="store_true", help="do not draw the heatmap")
    add_overwrite_argument(p, "the table's files (and start it again)")
    add_tuner_arguments(p, storage=False)
    add_objective_arguments(p)


def run(args: argparse.Namespace) -> int:
    opts = tuner_options(args)
    opts.pop("seed", None)
    progress = opts.pop("progress")
    spec = TableSpec(
        diameters=tuple(parse_values(args.diameters, "diameters")),
        steps=tuple(parse_values(args.steps, "steps")),
        margins=tuple(parse_values(args.margins, "margins")),
        method=args.method,
        objective=objective_from_args(args, DEFAULT_ROBOT),  # a placeholder robot: each row sets its own
        budget=args.budget,
        seed=args.seed,
        skip_step_over_radius=args.skip_step_over_radius,
        tuner_options=tuple(sorted(opts.items())),
    )
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None:
        option_check("--workers", check_workers, args.workers)
    res = make_table(
        spec,
        args.out,
        workers=args.workers,
        ray=args.ray,
        progress=progress,
        plot=not args.no_plot,
        overwrite=args.overwrite,
    )
    rows = res["rows"]
    print(f"{len(rows)} rows ({res['computed']} computed now, {res['resumed']} from an earlier run)")
    head = (
        f"{'diameter':>9} {'step':>6} {'margin':>7} {'lambda':>8} {'F':>10} {'min safe':>9}  "
        "reached  collided"
    )
    print(head)
    for r in rows:
        flag = "" if r["step_le_radius"] else "  (step > radius)"
        print(
            f"{r['diameter']:>9g} {r['step']:>6g} {r['margin']:>7g} {r['lambda']:>8.4f} "
            f"{r['fitness']:>10.5g} {r['min_safe']:>+9.4f}  {'yes' if r['reached'] else 'no':<7}  "
            f"{'yes' if r['collided'] else 'no'}{flag}"
        )
    print(f"wrote {res['csv']}, {res['json']}" + (f", {res['png']}" if "png" in res else ""))
    return 0
