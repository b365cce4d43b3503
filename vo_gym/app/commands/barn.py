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
    headroom_markdown,
    plot_disagreements,
    plot_paths,
    results_markdown,
    table_text,
)
from vo_gym.app.commands import add_command, add_json_argument
from vo_gym.app.commands.tune import (
    SCENARIO_HELP,
    add_lam_grid_argument,
    add_map_arguments,
    add_scenario_argument,
    check_lam_grid,
    robot_from_args,
    scenarios_from_args,
)
from vo_gym.core.barn import BARN_SUCCESS_RADIUS, BARN_TEST_WORLDS, BARN_TIME_LIMIT
from vo_gym.core.io import write_text_atomic

#: the line of ``vo-gym -h`` and the head of ``vo-gym barn -h``
HELP = "BARN's table: the APF controllers (and DWA, --diff-drive) on BARN's test worlds (or any set)"
DESCRIPTION = """Run the classic APF and APF with the virtual obstacle (the paper's lam, and lam tuned on
other worlds: --tuned) straight to the goal and along the global path over BARN's test worlds, and print
BARN's table: success, collision and timeout rates, mean time, mean score, path length over L_opt,
clearance, F; with --diff-drive, the same for the differential-drive robot under the classic APF, APF+VO
and DWA, with each controller's compute time per step."""


#: the robot's and the protocol's numbers, each an option (metres, seconds): name, default, help; the
#: command line of the results (:func:`_command`) names those that differ from their defaults
NUMBERS = (
    ("diameter", JACKAL.diameter,
     f"the robot's diameter (BARN's Jackal: its body's width), metres (default {JACKAL.diameter})"),
    ("step", JACKAL.step, f"the planner's constant step, metres (default {JACKAL.step})"),
    ("margin", JACKAL.margin, f"the safety margin, metres (default {JACKAL.margin})"),
    ("period", DEFAULT_PERIOD,
     f"seconds per step: the speed is step / period (default {DEFAULT_PERIOD}: 0.5 m/s)"),
    ("time_limit", BARN_TIME_LIMIT, f"seconds (default BARN's {BARN_TIME_LIMIT:g})"),
)  # fmt: skip
#: the files the command writes, each an option: its name and the suffix it must end in (FILE.json...)
OUTPUTS = {"out": ".json", "markdown": ".md", "figure": ".png", "figure_disagree": ".png"}


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "barn", run, help=HELP, description=DESCRIPTION)
    g = p.add_argument_group("worlds")
    add_scenario_argument(g, SCENARIO_HELP + " (default barn-test)")
    add_map_arguments(g)
    g = p.add_argument_group("robot and protocol")
    for name, default, text in NUMBERS:
        g.add_argument(f"--{name.replace('_', '-')}", type=float, default=default, help=text)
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
    add_lam_grid_argument(
        g,
        "--headroom",
        "also roll out a lam grid of this resolution in both modes: the best lam per world against the best "
        "single lam",
    )
    g.add_argument(
        "--dwa", action="store_true", help="add BARN's own DWA log (Gazebo) beside the table (barn-test only)"
    )
    g.add_argument(
        "--diff-drive",
        action="store_true",
        help="add the differential-drive robot (BARN's Jackal limits, 20 Hz) under the classic APF, APF with "
        "the virtual obstacle (the paper's lam; --tuned files of vo-gym tune --robot diff-drive) and DWA "
        "(BARN's parameters; a --tuned file of vo-gym tune --controller dwa), in a second table",
    )
    g = p.add_argument_group("output")

    def add_output(name: str, text: str) -> None:
        g.add_argument(f"--{name.replace('_', '-')}", metavar=f"FILE{OUTPUTS[name]}", help=text)

    add_json_argument(g, "the results as one JSON object")
    add_output("out", "write the results (docs/results/barn.json)")
    add_output("markdown", "write the table, the failures (and the headroom) in Markdown")
    add_output("figure", "write a figure of the paths over some worlds")
    g.add_argument(
        "--figure-worlds",
        metavar="NAME,...",
        help="the worlds of the figure, by name (default the first six)",
    )
    add_output(
        "figure_disagree",
        "(--diff-drive) a figure of the diff-drive APF+VO and DWA rows along the global path on the worlds "
        "where one succeeds and another fails (at most nine)",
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
    for opt, default, _ in NUMBERS:
        if getattr(args, opt) != default:
            words += [f"--{opt.replace('_', '-')}", str(getattr(args, opt))]
    for t in args.tuned:
        words += ["--tuned", t]
    if args.dwa:
        words.append("--dwa")
    if args.diff_drive:
        words.append("--diff-drive")
    for opt in ("out", "markdown", "figure", "figure_worlds", "figure_disagree"):
        if getattr(args, opt):
            words += [f"--{opt.replace('_', '-')}", getattr(args, opt)]
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    robot = robot_from_args(args)
    check_lam_grid("--headroom", args.headroom)
    if args.figure_disagree and not args.diff_drive:
        raise ValueError("--figure-disagree draws the diff-drive rows: add --diff-drive")
    for opt, suffix in OUTPUTS.items():
        v = getattr(args, opt)
        if v is not None and not v.lower().endswith(suffix):
            raise ValueError(f"--{opt.replace('_', '-')} must name a {suffix} file, got {v!r}")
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
        diff_drive=args.diff_drive,
    )
    # printed before anything is written, so that a failing write loses nothing
    if args.json:
        print(json.dumps(results), flush=True)
    else:
        print(table_text(results))
        if "headroom" in results:
            print()
            print(headroom_markdown(results))
        dd = results.get("diff_drive")
        print(
            f"seconds    {results['benchmark_seconds']:.2f} (the runs)"
            + (f", {dd['benchmark_seconds']:.2f} (the diff-drive runs)" if dd else "")
            + f", {results['seconds']:.2f} (in all)",
            flush=True,
        )
    if args.out:
        write_results(results, args.out)
    if args.markdown:
        write_text_atomic(args.markdown, results_markdown(results))
    if args.figure:
        plot_paths(bench, args.figure, worlds=figure_worlds)
    if args.figure_disagree:
        plot_disagreements(results, bench.extra["drive_run"], args.figure_disagree)
    if not args.json:
        for opt in OUTPUTS:
            if getattr(args, opt):
                print(f"wrote      {getattr(args, opt)}")
    return 0
