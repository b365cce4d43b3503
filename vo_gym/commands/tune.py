"""``vo-gym tune``: the optimal robot size factor lam for a robot on a scenario (Algorithm 2)."""

from __future__ import annotations

import argparse
import json
import math
import warnings

from ..config import RobotConfig


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tune",
        help="tune lam for a robot (the paper's Algorithm 2 by default)",
        description="Find the lam that minimises the paper's fitness F for a robot on a scenario.",
    )
    p.add_argument("--diameter", type=float, required=True, help="robot diameter, metres")
    p.add_argument("--margin", type=float, required=True, help="safety margin, metres")
    p.add_argument("--step", type=float, required=True, help="step size, metres")
    p.add_argument("--scenario", default="paper-a3", help="a scenario name or a .toml/.json file (default paper-a3)")
    p.add_argument("--resolution", type=float, default=0.01, help="grid resolution over [0, 1] (default 0.01)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write a figure like the paper's Figure A6")
    p.set_defaults(func=run)


def _fmt(result: dict) -> str:
    lines = [
        f"lambda*    {result['lambda']:.4g}",
        f"F*         {result['fitness']:.6g}",
        f"alphapath  {result['alphapath']:.6g}",
        f"d          {result['d']:.6g}",
        f"min safe   {result['min_safe']:+.4f} m",
        f"reached    {'yes' if result['reached'] else 'no'}",
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from agents.grid import algorithm2

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = RobotConfig(diameter=args.diameter, step=args.step, margin=args.margin)
    for w in caught:
        print(f"warning: {w.message}", file=__import__("sys").stderr)
    g = algorithm2(robot, args.scenario, resolution=args.resolution)
    result = g.summary()
    result.update(
        method="grid",
        scenario=g.rollout.scenario.name,
        diameter=robot.diameter,
        margin=robot.margin,
        step=robot.step,
        evaluations=int(len(g.grid)),
    )
    if args.plot:
        from ..plotting import plot_tuning

        plot_tuning(g.rollout, g.index, args.plot)
        result["plot"] = str(args.plot)
    if args.json:
        assert all(not isinstance(v, float) or math.isfinite(v) for v in result.values())
        print(json.dumps(result))
    else:
        print(_fmt(result))
        if args.plot:
            print(f"figure     {args.plot}")
    return 0
