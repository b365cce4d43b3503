"""``vo-gym reproduce``: redraw the paper's Figures A1 to A7 and compare its optima with ours."""

from __future__ import annotations

import argparse
import sys

from vo_gym.app.commands import add_command, add_overwrite_argument
from vo_gym.app.reproduce import (
    DEFAULT_DPI,
    DEFAULT_RESOLUTION,
    READINGS_RESOLUTION,
    reproduce,
    table_markdown,
)

#: the line of ``vo-gym -h`` and the head of ``vo-gym reproduce -h``
HELP = "redraw the paper's Figures A1-A7 and its table of optima from the library"
DESCRIPTION = """Write a1.png ... a7.png (the paper's Figures A1 to A7, computed by the library), table.md and
table.csv (the paper's lambda and ours for its three robots, with clearances and margin entries), and
readings.md/.csv (lambda* under other readings of the paper, for evidence only) into DIR, then print the
table."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` subcommand to ``sub``."""
    p = add_command(sub, "reproduce", run, help=HELP, description=DESCRIPTION)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if missing)")
    p.add_argument(
        "--resolution",
        type=float,
        default=DEFAULT_RESOLUTION,
        help=f"Algorithm 2's grid resolution over [0, 1] (default {DEFAULT_RESOLUTION})",
    )
    p.add_argument(
        "--readings-resolution",
        type=float,
        default=READINGS_RESOLUTION,
        help=f"grid resolution of the alternative readings (default {READINGS_RESOLUTION})",
    )
    p.add_argument("--dpi", type=int, default=DEFAULT_DPI, help=f"figure resolution (default {DEFAULT_DPI})")
    p.add_argument("--no-figures", action="store_true", help="write the tables only (no matplotlib needed)")
    p.add_argument("--no-readings", action="store_true", help="skip the alternative readings")
    p.add_argument("--quiet", action="store_true", help="do not print the table and the files written")
    add_overwrite_argument(p, "the files in DIR")


def run(args: argparse.Namespace) -> int:
    """Handler of ``vo-gym reproduce``; returns the exit code."""
    if not args.no_figures:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print(
                "vo-gym reproduce: error: the figures need matplotlib: pip install 'vo-gym[plot]' "
                "(or pass --no-figures)",
                file=sys.stderr,
            )
            return 2
    log = None if args.quiet else (lambda line: print(line, file=sys.stderr))
    rep = reproduce(
        args.out,
        resolution=args.resolution,
        readings_resolution=args.readings_resolution,
        dpi=args.dpi,
        figures=not args.no_figures,
        readings=not args.no_readings,
        log=log,
        overwrite=args.overwrite,
    )
    if not args.quiet:
        print(table_markdown(rep.table), end="")
    return 0
