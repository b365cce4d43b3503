"""``vo-gym check-lambda``: how a lam does on many random scenarios (the paper's robustness claim).

The paper says the lam tuned on its test case "should be suitable for any other test case". This
command measures it: for each lam given, on ``--n`` random scenarios of the env's generator (or on the
``--scenario`` ones), the success rate (goal reached without a collision; ``--collision-blind``: goal
reached), the rate of reaching the goal, the collision rate, how often and how deep the robot enters the
safety margin, the mean F of the paths that reach the goal, and the path length over the straight
start-goal distance. ``--oracle R`` also tunes each scenario on a grid of resolution R and reports the
mean regret of the lam against those per-scenario optima.
"""

from __future__ import annotations

import argparse
import json

from vo_gym.agents.tuning.objective import build_scenarios, lambda_report
from vo_gym.app.commands import add_command, add_json_argument
from vo_gym.app.commands.tune import (
    SCENARIO_HELP,
    add_collision_argument,
    add_lam_grid_argument,
    add_robot_arguments,
    add_scenario_argument,
    add_world_arguments,
    check_lam_grid,
    check_random_options,
    collisions_from_args,
    finite_or_none,
    guide_from_args,
    robot_from_args,
    scenarios_from_args,
)


def _lams(text: str) -> list[float]:
    out = []
    for item in str(text).split(","):
        item = item.strip()
        try:
            v = float(item)
        except ValueError:
            raise ValueError(
                f"--lam must be a number or a comma-separated list of numbers, got {text!r}"
            ) from None
        if not v >= 0 or v == float("inf"):
            raise ValueError(f"--lam values must be finite and >= 0, got {item!r}")
        out.append(v)
    return out


#: the line of ``vo-gym -h`` and the head of ``vo-gym check-lambda -h``
HELP = "measure a lam on N random scenarios: success, collisions, margin violations, F, path length"
DESCRIPTION = """Report how a lam (or several, comma-separated) does on random scenarios of the
env's generator."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "check-lambda", run, help=HELP, description=DESCRIPTION)
    p.add_argument(
        "--lam", required=True, help="the lam to check, or several separated by commas (e.g. 0.46,0.2)"
    )
    p.add_argument("--n", type=int, default=100, help="number of random scenarios (default 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random scenarios (default 0)")
    p.add_argument("--obstacles", type=int, default=10, help="obstacles per random scenario (default 10)")
    add_scenario_argument(p, "check on these scenarios instead of random ones: " + SCENARIO_HELP)
    add_world_arguments(p)
    add_robot_arguments(p, required=False)
    add_lam_grid_argument(
        p, "--oracle", "also tune every scenario on a lam grid of this resolution and report the regret"
    )
    add_collision_argument(p)
    add_json_argument(p)


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _num(x, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def run(args: argparse.Namespace) -> int:
    lams = _lams(args.lam)
    if args.n < 1:
        raise ValueError(f"--n must be >= 1 (scenarios), got {args.n}")
    check_random_options("--n", args.n, args.obstacles)
    check_lam_grid("--oracle", args.oracle)
    robot = robot_from_args(args)
    guide, lookahead = guide_from_args(args)
    if args.scenario:
        scenarios = scenarios_from_args(args, robot)
        source = ", ".join(args.scenario)
        if len(scenarios) > len(args.scenario):
            source += f" ({len(scenarios)} scenarios)"
    else:
        if args.pairs is not None or args.start is not None or args.goal is not None:
            raise ValueError("--pairs, --start and --goal apply to a map given with --scenario")
        scenarios = build_scenarios(None, n_random=args.n, seed=args.seed, n_obstacles=args.obstacles)
        source = f"{args.n} random scenarios (seed {args.seed}, {args.obstacles} obstacles)"
    collisions = collisions_from_args(args)
    rows = lambda_report(
        lams, robot, scenarios, oracle_resolution=args.oracle, collisions=collisions, guide=guide,
        lookahead=lookahead,
    )  # fmt: skip
    mode = "direct" if guide is None else f"global-path, lookahead {lookahead:g} m"
    if args.json:
        out = {
            "diameter": robot.diameter,
            "step": robot.step,
            "margin": robot.margin,
            "scenarios": source,
            "mode": "direct" if guide is None else "global-path",
            "lookahead": None if guide is None else lookahead,
            "collisions": collisions,
            "results": [finite_or_none(r) for r in rows],
        }
        print(json.dumps(out))
        return 0
    rule = (
        "collision-blind: success = goal reached"
        if collisions == "allow"
        else "success = goal reached without a collision"
    )
    print(
        f"robot: diameter {robot.diameter} m, step {robot.step} m, margin {robot.margin} m; on {source} "
        f"({mode}; {rule})"
    )
    head = [
        "lambda",
        "success",
        "reached",
        "collision",
        "in margin",
        "depth m",
        "mean F",
        "median F",
        "length/line",
    ]
    if args.oracle:
        head += ["oracle F", "regret"]
    print("  ".join(f"{h:>11}" for h in head))
    for r in rows:
        cells = [
            _num(r["lambda"]),
            _pct(r["success_rate"]),
            _pct(r["reached_rate"]),
            _pct(r["collision_rate"]),
            _pct(r["margin_violation_rate"]),
            _num(r["mean_violation_depth"], ".4f"),
            _num(r["mean_fitness"]),
            _num(r["median_fitness"]),
            _num(r["length_ratio"], ".3f"),
        ]
        if args.oracle:
            cells += [_num(r["oracle_mean_fitness"]), _num(r["mean_regret"])]
        print("  ".join(f"{c:>11}" for c in cells))
    return 0
