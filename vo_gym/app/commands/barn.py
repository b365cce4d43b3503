"""``vo-gym barn``: BARN's table for the paper's planner on BARN's test worlds (or any set of worlds).

Runs the classic APF and APF with the virtual obstacle at the paper's lam, each straight to the goal and
along the global path, and the controllers tuned elsewhere (``--tuned FILE``: what ``vo-gym tune --json``
printed, tuned on other worlds), under BARN's protocol, and prints BARN's table; ``--out`` writes the JSON
(``docs/results/barn.json``), ``--markdown`` the table, ``--figure`` the paths. See
:func:`vo_gym.agents.benchmarks.barn.barn_benchmark`.
"""

from __future__ import annotations

import argparse
import json
import shlex

from vo_gym.agents.benchmarks.barn import (
    DEFAULT_PERIOD,
    JACKAL,
    MAP_SUCCESS_RADIUS,
    Protocol,
    barn_benchmark,
    write_results,
)
from vo_gym.agents.benchmarks.report import (
    failures_markdown,
    headroom_markdown,
    plot_paths,
    table_markdown,
    table_text,
)
from vo_gym.app.commands import add_command
from vo_gym.app.commands.tune import SCENARIO_HELP, add_map_arguments, robot_from_args, scenarios_from_args
from vo_gym.core.barn import BARN_SUCCESS_RADIUS, BARN_TEST_WORLDS, BARN_TIME_LIMIT
from vo_gym.core.io import write_text_atomic

#: the line of ``vo-gym -h`` and the head of ``vo-gym barn -h``
HELP = "BARN's table: the APF controllers on BARN's test worlds (or any set) under BARN's protocol"
DESCRIPTION = """Run the classic APF and APF with the virtual obstacle (the paper's lam, and lam tuned on
other worlds: --tuned) straight to the goal and along the global path over BARN's test worlds, and print
BARN's table: success, collision and timeout rates, mean time, mean score, path length over L_opt,
clearance, F."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "barn", run, help=HELP, description=DESCRIPTION)
    g = p.add_argument_group("worlds")
    g.add_argument(
        "--scenario",
        action="append",
        metavar="NAME|SET|FILE",
        help=SCENARIO_HELP + " (default barn-test)",
    )
    add_map_arguments(g)
    g = p.add_argument_group("robot and protocol")
    for name, default, what in (
        ("diameter", JACKAL.diameter, "the robot's diameter (BARN's Jackal: its body's width)"),
        ("step", JACKAL.step, "the planner's constant step"),
        ("margin", JACKAL.margin, "the safety margin"),
    ):
        g.add_argument(f"--{name}", type=float, default=default, help=f"{what}, metres (default {default})")
    g.add_argument(
        "--period",
        type=float,
        default=DEFAULT_PERIOD,
        help=f"seconds per step: the speed is step / period (default {DEFAULT_PERIOD}: 0.5 m/s)",
    )
    g.add_argument(
        "--time-limit",
        type=float,
        default=BARN_TIME_LIMIT,
        help=f"seconds (default BARN's {BARN_TIME_LIMIT:g})",
    )
    g.add_argument(
        "--success-radius",
        type=float,
        default=None,
        help=f"metres (default BARN's {BARN_SUCCESS_RADIUS:g} on BARN's worlds, {MAP_SUCCESS_RADIUS:g} "
        "otherwise: nav2's goal tolerance)",
    )
    g = p.add_argument_group("controllers and extras")
    g.add_argument(
        "--tuned",
        action="append",
        default=[],
        metavar="FILE.json",
        help="a controller tuned on other worlds: the JSON that vo-gym tune --json printed (repeatable)",
    )
    g.add_argument(
        "--headroom",
        type=float,
        default=None,
        metavar="RES",
        help="also roll out a lam grid of this resolution in both modes: the best lam per world against the "
        "best single lam",
    )
    g.add_argument(
        "--dwa", action="store_true", help="add BARN's own DWA log (Gazebo) beside the table (barn-test only)"
    )
    g = p.add_argument_group("output")
    g.add_argument("--json", action="store_true", help="print the results as one JSON object")
    g.add_argument("--out", metavar="FILE.json", help="write the results (docs/results/barn.json)")
    g.add_argument(
        "--markdown", metavar="FILE.md", help="write the table, the failures (and the headroom) in Markdown"
    )
    g.add_argument("--figure", metavar="FILE.png", help="write a figure of the paths over some worlds")
    g.add_argument(
        "--figure-worlds",
        metavar="NAME,...",
        help="the worlds of the figure, by name (default the first six)",
    )


def _command(args: argparse.Namespace) -> str:
    """The command line that gives these results (the options that differ from their defaults)."""
    words = ["vo-gym", "barn"]
    for s in args.scenario or []:
        words += ["--scenario", s]
    for opt in ("pairs", "pair_seed", "start", "goal", "success_radius", "headroom"):
        v = getattr(args, opt)
        if v is not None and not (opt == "pair_seed" and args.pairs is None):
            words += [f"--{opt.replace('_', '-')}", str(v)]
    for opt, default in (("diameter", JACKAL.diameter), ("step", JACKAL.step), ("margin", JACKAL.margin),
                         ("period", DEFAULT_PERIOD), ("time_limit", BARN_TIME_LIMIT)):  # fmt: skip
        if getattr(args, opt) != default:
            words += [f"--{opt.replace('_', '-')}", str(getattr(args, opt))]
    for t in args.tuned:
        words += ["--tuned", t]
    if args.dwa:
        words.append("--dwa")
    for opt in ("out", "markdown", "figure", "figure_worlds"):
        if getattr(args, opt):
            words += [f"--{opt.replace('_', '-')}", getattr(args, opt)]
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    robot = robot_from_args(args)
    if args.headroom is not None and not 0 < args.headroom <= 1:
        raise ValueError(f"--headroom must be a lam grid resolution in (0, 1], got {args.headroom}")
    for opt, suffix in (("out", ".json"), ("markdown", ".md"), ("figure", ".png")):
        v = getattr(args, opt)
        if v is not None and not v.lower().endswith(suffix):
            raise ValueError(f"--{opt} must name a {suffix} file, got {v!r}")
    specs = args.scenario or ["barn-test"]
    args.scenario = specs
    scenarios = list(scenarios_from_args(args, robot))
    barn_only = all(sc.name.startswith("barn:") for sc in scenarios)
    radius = args.success_radius
    if radius is None:
        radius = BARN_SUCCESS_RADIUS if barn_only else MAP_SUCCESS_RADIUS
    protocol = Protocol(period=args.period, time_limit=args.time_limit, success_radius=radius)
    if args.dwa and [sc.name for sc in scenarios] != [f"barn:{i}" for i in BARN_TEST_WORLDS]:
        raise ValueError(
            "--dwa adds BARN's DWA log of its 50 test worlds: it needs --scenario barn-test alone"
        )
    figure_worlds = None
    if args.figure_worlds:
        names = [n.strip() for n in args.figure_worlds.split(",") if n.strip()]
        known = [sc.name for sc in scenarios]
        unknown = [n for n in names if n not in known]
        if unknown or not names:
            raise ValueError(
                f"--figure-worlds must name evaluated worlds (e.g. {','.join(known[:3])}), "
                f"got {args.figure_worlds!r}"
            )
        figure_worlds = [known.index(n) for n in names]
    label = ", ".join(specs)
    if args.pairs is not None:
        last = args.pair_seed + args.pairs - 1
        label += f"; {args.pairs} start-goal pairs a map, seeds {args.pair_seed} to {last}"
    results, bench = barn_benchmark(
        scenarios,
        tuned=args.tuned,
        robot=robot,
        protocol=protocol,
        label=label,
        command=_command(args),
        headroom=args.headroom,
        dwa=args.dwa,
    )
    # printed before anything is written, so that a failing write loses nothing
    if args.json:
        print(json.dumps(results), flush=True)
    else:
        print(table_text(results))
        if "headroom" in results:
            print()
            print(headroom_markdown(results))
        print(
            f"seconds    {results['benchmark_seconds']:.2f} (the runs), {results['seconds']:.2f} (in all)",
            flush=True,
        )
    if args.out:
        write_results(results, args.out)
    if args.markdown:
        text = table_markdown(results) + "\n\n" + failures_markdown(results) + "\n"
        if "headroom" in results:
            text += "\n" + headroom_markdown(results) + "\n"
        write_text_atomic(args.markdown, text)
    if args.figure:
        plot_paths(bench, args.figure, worlds=figure_worlds)
    if not args.json:
        for opt in ("out", "markdown", "figure"):
            if getattr(args, opt):
                print(f"wrote      {getattr(args, opt)}")
    return 0
