"""``vo-gym tune``: the optimal robot size factor lam (and optionally eta, rho0) for a robot.

The paper's Algorithm 2 (``--method grid``, the default) or another tuner of :mod:`vo_gym.agents`
(``ga, tpe, gp, cma, nsga2``) on one scenario or on a set (``--scenario`` repeated, a set such as
``barn-train``, ``--random N``, a map's start-goal pairs ``--pairs N``), aggregated by mean or worst
case, straight to the goal or along a global path (``--guide global-path --lookahead L``). The argument
helpers here are shared by ``vo-gym table``, ``vo-gym check-lambda`` and ``vo-gym barn``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vo_gym.agents.tuning.base import get_tuner
from vo_gym.agents.tuning.objective import (
    DEFAULT_PENALTY,
    DriveObjective,
    Objective,
    build_scenarios,
    parse_bounds,
    parse_params,
)
from vo_gym.agents.tuning.plots import plot_history, plot_pareto
from vo_gym.app.commands import (
    add_command,
    add_json_argument,
    add_overwrite_argument,
    add_progress_argument,
    progress_from_args,
)
from vo_gym.core.config import FitnessConfig, RobotConfig
from vo_gym.core.diffdrive import DiffDriveConfig
from vo_gym.core.generators import check_obstacle_count, check_scenario_count
from vo_gym.core.io import check_new_files
from vo_gym.core.paper import DEFAULT_ROBOT
from vo_gym.core.planner import DEFAULT_LOOKAHEAD, reroll, rollout
from vo_gym.sim.plotting import plot_tuning

#: the tuners' names, as :func:`vo_gym.agents.tuning.tuner_names` (not imported here: the command line
#: starts without loading the tuners; a test checks that both agree)
METHODS = ("grid", "ga", "tpe", "gp", "cma", "nsga2")


# -- shared argument groups ------------------------------------------------------------------------
def add_choice_argument(g, flag: str, choices: tuple[str, ...], *, help: str) -> None:
    """``flag`` taking one of ``choices``, the first by default, shown as ``a|b|c`` in the help; the value is
    checked where it is read (:func:`check_choice`), so that a wrong name is the command's one-line error."""
    g.add_argument(flag, default=choices[0], metavar="|".join(choices), help=help)


def check_choice(flag: str, value: str, choices: tuple[str, ...]) -> None:
    """Refuse a ``value`` of ``flag`` (an :func:`add_choice_argument` option) that is none of ``choices``."""
    if value not in choices:
        raise ValueError(f"{flag} must be one of {', '.join(choices)}, got {value!r}")


def add_robot_arguments(p: argparse.ArgumentParser, *, required: bool = True) -> None:
    """``--diameter --margin --step`` (metres); required, or defaulting to the paper's first robot."""
    for name, default, what in (
        ("diameter", DEFAULT_ROBOT.diameter, "robot diameter"),
        ("margin", DEFAULT_ROBOT.margin, "safety margin"),
        ("step", DEFAULT_ROBOT.step, "step size"),
    ):
        if required:
            p.add_argument(f"--{name}", type=float, required=True, help=f"{what}, metres")
        else:
            p.add_argument(
                f"--{name}", type=float, default=default, help=f"{what}, metres (default {default})"
            )


def add_collision_argument(p) -> None:
    """``--collision-blind``: count a path through an obstacle as a success (the paper's choice)."""
    p.add_argument(
        "--collision-blind",
        action="store_true",
        help="the paper's collision-blind choice: a path that overlaps an obstacle counts with its F "
        "(default: it is a failure, so no lam whose path runs through an obstacle is returned)",
    )


def collisions_from_args(args: argparse.Namespace) -> str:
    return "allow" if getattr(args, "collision_blind", False) else "fail"


#: what ``--scenario`` takes, for the help texts
SCENARIO_HELP = (
    "a scenario: paper-a1, paper-a2, paper-a3, barn:0..barn:299 (BARN's worlds), the sets barn-train and "
    "barn-test, map:depot (map:warehouse, map:tb3_sandbox, map:turtlebot3_world) or a map_server .yaml "
    "file, or a .toml/.json file; repeat for a set"
)


def add_scenario_argument(g, help: str) -> None:
    """``--scenario NAME|SET|FILE``, repeatable (a set); ``help`` tells it with :data:`SCENARIO_HELP`."""
    g.add_argument("--scenario", action="append", metavar="NAME|SET|FILE", help=help)


def add_world_arguments(g) -> None:
    """``--pairs --pair-seed --start --goal`` (the start and goal on a map, :func:`add_map_arguments`) and
    ``--guide --lookahead`` (the mode: straight to the goal or along a global path)."""
    add_map_arguments(g)
    g.add_argument(
        "--guide",
        choices=("direct", "global-path"),
        default="direct",
        help="direct: the field pulls straight to the goal (the paper's mode, default); global-path: "
        "towards a point --lookahead metres ahead on a global path planned on the grid",
    )
    g.add_argument(
        "--lookahead",
        type=float,
        default=None,
        metavar="L",
        help=f"the lookahead along the global path, metres (default {DEFAULT_LOOKAHEAD}; "
        "--params ...,lookahead tunes it)",
    )


def add_map_arguments(g) -> None:
    """``--pairs --pair-seed --start --goal``: the starts and goals on a map scenario."""
    g.add_argument(
        "--pairs",
        type=int,
        metavar="N",
        help="on a map scenario: N start-goal pairs, drawn from the seeds S..S+N-1 (--pair-seed) in free "
        "space clear of the obstacles by the robot's radius plus margin (at least 0.3 m), at least 2 m apart",
    )
    g.add_argument(
        "--pair-seed", type=int, default=0, metavar="S", help="the first seed of --pairs (default 0)"
    )
    g.add_argument("--start", metavar="X,Y", help="the start on a map scenario, metres (with --goal)")
    g.add_argument("--goal", metavar="X,Y", help="the goal on a map scenario, metres (with --start)")


def _xy(text: str | None, name: str):
    if text is None:
        return None
    parts = str(text).split(",")
    try:
        x, y = (float(v) for v in parts)
    except ValueError:
        raise ValueError(f"--{name} must be two numbers X,Y (metres), got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"--{name} must be finite, got {text!r}")
    return [x, y]


def guide_from_args(args: argparse.Namespace) -> tuple[str | None, float]:
    """``(guide, lookahead)`` of the objective: ``None`` or ``"plan"``, and the lookahead (metres)."""
    guide = None if args.guide == "direct" else "plan"
    if args.lookahead is not None and guide is None:
        raise ValueError(f"--lookahead is for --guide global-path, got --guide {args.guide}")
    if args.lookahead is not None and not (math.isfinite(args.lookahead) and args.lookahead > 0):
        raise ValueError(f"--lookahead must be a finite number > 0 (metres), got {args.lookahead}")
    return guide, DEFAULT_LOOKAHEAD if args.lookahead is None else float(args.lookahead)


def add_lam_grid_argument(g, flag: str, help: str) -> None:
    """``flag RES``: also a grid over lam of this resolution (none by default; :func:`check_lam_grid`)."""
    g.add_argument(flag, type=float, default=None, metavar="RES", help=help)


def check_lam_grid(flag: str, resolution: float | None) -> None:
    """Refuse a resolution of an :func:`add_lam_grid_argument` option outside (0, 1]."""
    if resolution is not None and not 0 < resolution <= 1:
        raise ValueError(f"{flag} must be a lam grid resolution in (0, 1], got {resolution}")


def add_objective_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("objective (scenario set, aggregation, fitness weights)")
    add_scenario_argument(g, SCENARIO_HELP + " (default paper-a3 unless --random is given)")
    add_world_arguments(g)
    g.add_argument(
        "--random",
        type=int,
        default=0,
        metavar="N",
        help="add N random scenarios from the env's generator (robust lam)",
    )
    g.add_argument(
        "--scenario-seed", type=int, default=0, metavar="S", help="seed of the random scenarios (default 0)"
    )
    g.add_argument(
        "--obstacles", type=int, default=10, metavar="K", help="obstacles per random scenario (default 10)"
    )
    g.add_argument(
        "--aggregate",
        choices=("mean", "worst"),
        default="mean",
        help="combine the scenarios' F by their mean or the worst (default mean)",
    )
    g.add_argument(
        "--penalty",
        type=float,
        default=None,
        help="F counted for a scenario whose goal is not reached (default 1000)",
    )
    add_collision_argument(g)
    g.add_argument("--w1", type=float, default=1.0, help="weight of alphapath in F (default 1)")
    g.add_argument("--w2", type=float, default=1.0, help="weight of d in F (default 1)")


def add_tuner_arguments(p: argparse.ArgumentParser, *, storage: bool = True) -> None:
    g = p.add_argument_group("tuner")
    add_choice_argument(
        g,
        "--method",
        METHODS,
        help="grid (the paper's Algorithm 2, default), ga (pymoo), tpe or gp (Optuna), cma (pycma), "
        "nsga2 (pymoo, Pareto front of alphapath and d)",
    )
    g.add_argument(
        "--budget",
        type=int,
        default=None,
        metavar="N",
        help="evaluations (default per method: grid 101, ga 300, tpe 100, gp 30, cma 150, nsga2 400 "
        "for lam alone)",
    )
    g.add_argument("--seed", type=int, default=0, help="the tuner's seed (default 0)")
    g.add_argument(
        "--params",
        default=None,
        metavar="lam[,eta][,rho0][,lookahead]",
        help="parameters to tune (default lam); eta and rho0 change the potential field, lookahead the point "
        "followed along the global path (with --guide global-path); with --robot diff-drive also gain (the "
        "tracking law's), and with --controller dwa DWA's weights pdist,gdist,occdist (its default) and "
        "speed, local_goal",
    )
    g.add_argument(
        "--bounds",
        action="append",
        metavar="NAME=LOW:HIGH",
        help="search bounds of a parameter (defaults lam=0:1, eta=0.1:10 log-scale, rho0=0.5:4, "
        "lookahead=0.1:2)",
    )
    g.add_argument(
        "--resolution",
        type=float,
        default=None,
        help="grid resolution in lam (grid only; default 0.01, i.e. 101 points over [0, 1])",
    )
    if storage:
        g.add_argument(
            "--storage",
            metavar="URL",
            help="an Optuna storage such as sqlite:///study.db (tpe, gp): the study resumes after an "
            "interruption and can be shared by several workers",
        )
        g.add_argument(
            "--study-name",
            metavar="NAME",
            help="the Optuna study's name (default derived from the objective)",
        )
    add_progress_argument(g)


def robot_from_args(args: argparse.Namespace) -> RobotConfig:
    """The robot, its StepSizeWarning printed as a warning line on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = RobotConfig(diameter=args.diameter, step=args.step, margin=args.margin)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return robot


def option_check(flag: str, check: Callable[[Any], Any], value: Any) -> Any:
    """``check(value)`` (a library's check), its one-line error prefixed by the option's name."""
    try:
        return check(value)
    except ValueError as exc:
        raise ValueError(f"{flag}: {exc}") from None


def check_random_options(random_flag: str, count: int, obstacles: int) -> None:
    """``--random N`` (or ``--n``) and ``--obstacles K`` within the generator's caps, named as options."""
    if count < 0:
        raise ValueError(f"{random_flag} must be >= 0, got {count}")
    if count:
        option_check(random_flag, check_scenario_count, count)
    option_check("--obstacles", check_obstacle_count, obstacles)


def scenarios_from_args(args: argparse.Namespace, robot: RobotConfig | None = None, **random):
    """The scenario set of ``--scenario`` (with ``--pairs``, ``--start``/``--goal`` on maps) and ``random``
    (``n_random``, ``seed``, ``n_obstacles`` for :func:`build_scenarios`); drawn pairs keep the robot's
    radius plus margin (at least 0.3 m) from the obstacles."""
    if args.pairs is not None and args.pairs < 1:
        raise ValueError(f"--pairs must be >= 1 (start-goal pairs), got {args.pairs}")
    if args.pair_seed < 0:
        raise ValueError(f"--pair-seed must be >= 0, got {args.pair_seed}")
    clearance = 0.3 if robot is None else max(0.3, robot.radius + robot.margin)
    return build_scenarios(
        args.scenario, pairs=args.pairs, pair_seed=args.pair_seed, min_clearance=clearance,
        start=_xy(args.start, "start"), goal=_xy(args.goal, "goal"), **random,
    )  # fmt: skip


def _objective_scenarios(args: argparse.Namespace, robot: RobotConfig):
    check_random_options("--random", args.random, args.obstacles)
    return scenarios_from_args(
        args, robot, n_random=args.random, seed=args.scenario_seed, n_obstacles=args.obstacles
    )


#: ``--robot``: the paper's holonomic constant-step robot, or the differential-drive robot (BARN's Jackal)
ROBOT_MODELS = ("holonomic", "diff-drive")
#: ``--controller``: the APF (with the virtual obstacle) or the Dynamic Window Approach (diff-drive only)
CONTROLLER_CHOICES = ("apf", "dwa")
#: the disc and margin of the differential-drive robot by default: BARN's Jackal (its body's width)
DRIVE_DIAMETER, DRIVE_MARGIN = 0.43, 0.05


def add_drive_arguments(p: argparse.ArgumentParser) -> None:
    """``--robot --controller --time-limit``: the differential-drive robot and its controller."""
    g = p.add_argument_group("robot model and controller")
    add_choice_argument(
        g,
        "--robot",
        ROBOT_MODELS,
        help="holonomic: the paper's constant-step robot (default; needs --diameter --margin --step); "
        f"diff-drive: BARN's Jackal (0.5 m/s, 1.57 rad/s, 20 Hz; --diameter default {DRIVE_DIAMETER}, "
        f"--margin {DRIVE_MARGIN})",
    )
    add_choice_argument(
        g,
        "--controller",
        CONTROLLER_CHOICES,
        help="apf: the potential field with the virtual obstacle (params lam,eta,rho0,lookahead,gain); dwa: "
        "the Dynamic Window Approach (diff-drive only; params pdist,gdist,occdist,speed,local_goal)",
    )
    g.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="diff-drive: the budget of a run, seconds (default ten times the start-goal distance at full "
        "speed; BARN's is 100)",
    )


def drive_from_args(args: argparse.Namespace) -> tuple[str, str]:
    """``(robot model, controller)`` of ``--robot --controller``, checked: DWA drives the diff-drive robot
    only; the holonomic robot needs ``--diameter --margin --step``, the diff-drive robot takes no step."""
    model = getattr(args, "robot", "holonomic")
    ctrl = getattr(args, "controller", "apf")
    check_choice("--robot", model, ROBOT_MODELS)
    check_choice("--controller", ctrl, CONTROLLER_CHOICES)
    if ctrl == "dwa" and model != "diff-drive":
        raise ValueError(
            "--controller dwa drives the differential-drive robot: add --robot diff-drive (the paper's "
            "holonomic robot has no velocities to sample)"
        )
    tl = getattr(args, "time_limit", None)
    if model == "diff-drive":
        if getattr(args, "step", None) is not None:
            raise ValueError(
                "--step is the holonomic robot's: the diff-drive robot covers max speed x period per period "
                f"(0.025 m), got --step {args.step}"
            )
        if tl is not None and not (math.isfinite(tl) and tl > 0):
            raise ValueError(f"--time-limit must be a finite number > 0 (seconds), got {tl}")
    else:
        if tl is not None:
            raise ValueError(f"--time-limit is for --robot diff-drive, got --time-limit {tl}")
        missing = [f"--{k}" for k in ("diameter", "margin", "step") if getattr(args, k, 0.0) is None]
        if missing:
            raise ValueError(
                f"the holonomic robot needs {', '.join(missing)} (metres), unless --amortised RUN"
            )
    return model, ctrl


def objective_from_args(args: argparse.Namespace, robot: RobotConfig):
    model, ctrl = drive_from_args(args)
    params = parse_params(args.params, parse_bounds(args.bounds), controller=ctrl)
    guide, lookahead = guide_from_args(args)
    common: dict[str, Any] = dict(
        fitness=FitnessConfig(w1=args.w1, w2=args.w2),
        aggregate=args.aggregate,
        penalty=DEFAULT_PENALTY if args.penalty is None else args.penalty,
        collisions=collisions_from_args(args),
        guide=guide,
        lookahead=lookahead,
    )
    scenarios = _objective_scenarios(args, robot)
    every = getattr(args, "every", None)
    if every is not None:
        if every < 1:
            raise ValueError(f"--every must be a whole number >= 1, got {every}")
        scenarios = scenarios[::every]
    if model == "diff-drive":
        return DriveObjective(
            scenarios, robot, params, controller=ctrl, time_limit=getattr(args, "time_limit", None), **common
        )
    return Objective(scenarios, robot, params, **common)


def tuner_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of :func:`agents.get_tuner` from the tuner arguments (validated)."""
    check_choice("--method", args.method, METHODS)
    if args.budget is not None and args.budget < 1:
        raise ValueError(f"--budget must be a whole number >= 1 (evaluations), got {args.budget}")
    opts: dict[str, Any] = {"seed": args.seed, "progress": progress_from_args(args)}
    if args.resolution is not None:
        if args.method != "grid":
            raise ValueError(f"--resolution is for --method grid, got --method {args.method}")
        opts["resolution"] = args.resolution
    storage = getattr(args, "storage", None)
    study = getattr(args, "study_name", None)
    if storage or study:
        if args.method not in ("tpe", "gp"):
            raise ValueError(
                f"--storage and --study-name are for --method tpe or gp (Optuna), got --method {args.method}"
            )
        opts["storage"] = storage
        opts["study_name"] = study
    if args.method == "grid":
        opts.pop("seed")
    return opts


def finite_or_none(d: dict[str, Any]) -> dict[str, Any]:
    """``d`` with non-finite floats replaced by ``None`` (JSON has no inf or NaN)."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


# -- the command -----------------------------------------------------------------------------------
#: the line of ``vo-gym -h`` and the head of ``vo-gym tune -h``
HELP = "tune lam for a robot (the paper's Algorithm 2 by default, or GA, TPE, GP, CMA-ES, NSGA-II)"
DESCRIPTION = """Find the lam (and optionally eta, rho0) that minimises the paper's fitness F for a robot on a
scenario or a set of scenarios."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "tune", run, help=HELP, description=DESCRIPTION)
    for name, what in (("diameter", "robot diameter"), ("margin", "safety margin"), ("step", "step size")):
        p.add_argument(
            f"--{name}",
            type=float,
            default=None,
            help=f"{what}, metres (the holonomic robot needs all three, unless --amortised)",
        )
    add_drive_arguments(p)
    p.add_argument(
        "--amortised",
        metavar="RUN",
        help="a trained run on vo_gym/SceneLambda-v0 (its directory or policy file): print the lambda it "
        "picks for the --scenario from the robot's first laser scan, beside the grid's optimum (the run's "
        "robot and sensor; --resolution sets the grid)",
    )
    add_objective_arguments(p)
    p.add_argument(
        "--every",
        type=int,
        default=None,
        metavar="K",
        help="tune on every K-th scenario of the set only (e.g. 50 of barn-train's 250 worlds with 5)",
    )
    add_tuner_arguments(p)
    add_json_argument(p)
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="write a figure: the paper's Figure A6 (grid over lam), the Pareto front (nsga2), or the tuning "
        "history (other methods)",
    )
    p.add_argument(
        "--history", metavar="FILE.csv|FILE.json", help="write every evaluation (params, F, terms, time)"
    )
    add_overwrite_argument(p, "the --plot and --history files")


#: the line under ``collided yes`` where the scenarios have walls: ``safe`` (3.5) is the clearance to the
#: obstacles, so a path that only touched a wall collided with ``min safe`` >= 0
WALL_NOTE = "           (a wall contact is a collision too; min safe measures the obstacles only)"


def _fmt(result: dict, walls: bool = False) -> str:
    tuned = result.get("tuned", ())
    lines = [f"lambda*    {result['lambda']:.4g}"] if result.get("lambda") is not None else []
    if result.get("robot") == "diff-drive":
        lines.append(f"robot      diff-drive, {result['controller']}")
    for k in ("eta", "rho0", "lookahead", "gain", "pdist", "gdist", "occdist", "speed", "local_goal"):
        if k in result:
            lines.append(f"{k + ('*' if k in tuned else ''):<10} {result[k]:.4g}")
    if result.get("mode", "direct") != "direct":  # the paper's mode, straight to the goal, goes unsaid
        lines.append(f"mode       {result['mode']}")
    paper_f = result.get("paper_fitness")
    lines += [
        f"F*         {result['fitness']:.6g}",
        f"paper F    {paper_f:.6g}"
        if paper_f is not None and math.isfinite(paper_f)
        else "paper F    inf (not reached)",
        f"alphapath  {result['alphapath']:.6g}",
        f"d          {result['d']:.6g}",
        f"min safe   {result['min_safe']:+.4f} m"
        if result.get("min_safe") is not None
        else "min safe   none (no obstacle)",
        f"reached    {'yes' if result['reached'] else 'no'}",
        f"collided   {'yes' if result['collided'] else 'no'}"
        + (" (collision-blind)" if result.get("collisions") == "allow" else ""),
    ]
    if result["collided"] and walls:
        lines.append(WALL_NOTE)
    if "collision_rate" in result:
        lines.append(f"collisions {result['collision_rate']:.0%} of the scenarios")
    if result.get("n_scenarios", 1) > 1:
        lines.append(
            f"success    {result['success_rate']:.0%} of {result['n_scenarios']} scenarios "
            f"({result['aggregate']})"
        )
    lines.append(
        f"method     {result['method']} ({result['evaluations']} evaluations, {result['seconds']:.2f} s)"
    )
    if "front" in result:
        f = result["front"]
        lines.append(
            f"front      {result['front_size']} points, from lam {f['lam'][0]:.3g} (alphapath "
            f"{f['alphapath'][0]:.3g}, d {f['d'][0]:.3g}) to lam {f['lam'][1]:.3g} (alphapath "
            f"{f['alphapath'][1]:.3g}, d {f['d'][1]:.3g})"
        )
    if "study_name" in result:
        lines.append(f"study      {result['study_name']} ({result['storage']})")
    return "\n".join(lines)


def check_outputs(args: argparse.Namespace) -> None:
    """The ``--plot`` and ``--history`` files, before anything is tuned: two different names, a history
    in CSV or JSON, and no existing file unless ``--overwrite``."""
    if args.history and Path(args.history).suffix.lower() not in (".csv", ".json"):
        raise ValueError(f"--history must end in .csv or .json, got {args.history!r}")
    outputs = [Path(f) for f in (args.plot, args.history) if f]
    if len(outputs) == 2 and outputs[0].resolve() == outputs[1].resolve():
        raise ValueError(f"--plot and --history name the same file {args.plot!r}: give two names")
    check_new_files(outputs, overwrite=args.overwrite)


def run(args: argparse.Namespace) -> int:
    if args.amortised is not None:
        return run_amortised(args)
    opts = tuner_options(args)
    model, ctrl = drive_from_args(args)
    if model == "diff-drive":
        args.diameter = DRIVE_DIAMETER if args.diameter is None else args.diameter
        args.margin = DRIVE_MARGIN if args.margin is None else args.margin
        args.step = DiffDriveConfig().max_speed * DiffDriveConfig().period
        robot = robot_from_args(args)
        args.step = None
    else:
        robot = robot_from_args(args)
    objective = objective_from_args(args, robot)
    robot = objective.robot
    check_outputs(args)
    tuner = get_tuner(args.method, **opts)
    res = tuner.tune(objective, args.budget)
    best = res.best
    if best.success == 0.0:
        if best.collision > 0 and objective.collisions == "fail":
            raise ValueError(
                f"every candidate that reaches the goal collides with an obstacle ({res.n_evaluations} "
                f"evaluations with {robot}): --collision-blind keeps the paper's collision-blind choice"
            )
        raise ValueError(
            f"no candidate reached the goal on any scenario ({res.n_evaluations} evaluations with {robot}): "
            "every fitness is +inf"
        )
    if best.success < 1.0:
        print(
            f"warning: the best candidate succeeds on {best.success:.0%} of the scenarios; its F counts "
            f"{objective.penalty:g} or more for each of the others",
            file=sys.stderr,
        )
    result = res.summary()
    result.update(
        scenario=objective.scenario_label,
        diameter=robot.diameter,
        margin=robot.margin,
        step=robot.step,
        n_scenarios=len(objective.scenarios),
        aggregate=objective.aggregate,
    )
    if model == "diff-drive":
        result.update(robot="diff-drive", controller=ctrl, period=objective.drive.period,
                      time_limit=objective.time_limit, drive=objective.drive.to_dict())  # fmt: skip
        if ctrl == "dwa":
            result.pop("lookahead", None)  # the APF's; DWA's local goal is its local_goal_distance
            result["dwa"] = objective.dwa_configs(objective.as_array(res.best_params).reshape(1, -1))[
                0
            ].to_dict()
    if len(objective.scenarios) > 1:
        result["scenarios"] = [sc.name for sc in objective.scenarios]
    if res.extra.get("storage"):
        for k in ("study_name", "storage", "resumed_from"):
            result[k] = res.extra[k]
    if "front" in res.extra:
        result["front_size"] = len(res.extra["front"])
        result["front"] = front_ends(res)
    if args.history:
        result["history"] = str(args.history)
    if args.plot:
        result["plot"] = str(args.plot)
    # the result is printed before anything is written, so that a failing write loses nothing
    if args.json:
        print(json.dumps(finite_or_none(result)), flush=True)
    else:
        print(_fmt(result, walls=any(sc.bounds is not None for sc in objective.scenarios)), flush=True)
    if args.history:
        res.write_history(args.history)
    if args.plot:
        _plot(res, args.plot)
        if not args.json:
            print(f"figure     {args.plot}")
    return 0


def front_ends(res) -> dict[str, list[float]]:
    """The two ends of the Pareto front of an ``nsga2`` result (its lowest and highest lam): their lam,
    alphapath and d, each as ``[low-lam end, high-lam end]``."""
    pts = [res.history[i] for i in res.extra["front"]]
    lo, hi = min(pts, key=lambda t: t.params["lam"]), max(pts, key=lambda t: t.params["lam"])
    return {
        "lam": [float(lo.params["lam"]), float(hi.params["lam"])],
        "alphapath": [float(lo.alphapath), float(hi.alphapath)],
        "d": [float(lo.d), float(hi.d)],
    }


def _plot(res, path: str) -> None:
    obj = res.objective
    if res.method == "nsga2":
        plot_pareto(res, path)
    elif res.method == "grid" and obj.dim == 1 and len(obj.scenarios) == 1 and not obj.diff_drive:
        # the scores of the whole grid, the path of the best lam only, with the objective's settings
        settings = {
            k: getattr(obj, k) for k in ("field", "fitness", "planner", "guide", "lookahead", "search")
        }
        ro = rollout(obj.scenarios[0], obj.robot, res.column("lam"), record_paths=False, **settings)
        plot_tuning(_BestPath(ro, res.best_index, reroll(ro, res.best_index).path(0)), res.best_index, path)
    else:
        plot_history(res, path)


class _BestPath:
    """A rollout without paths that answers ``path(best)`` (all a Figure A6 draws) from a re-roll."""

    def __init__(self, rollout, best: int, points) -> None:
        self._rollout, self._best, self._points = rollout, best, points

    def __getattr__(self, name: str):
        return getattr(self._rollout, name)

    def path(self, i: int):
        return self._points if i == self._best else self._rollout.path(i)


# -- --amortised RUN: the lambda a trained SceneLambda-v0 run picks for a scene ---------------------------

#: options of the tuners and objectives that ``--amortised`` does not take, with their defaults
_NOT_AMORTISED = (
    ("random", 0), ("pairs", None), ("start", None), ("goal", None), ("params", None), ("bounds", None),
    ("method", "grid"), ("budget", None), ("guide", "direct"), ("lookahead", None), ("aggregate", "mean"),
    ("penalty", None), ("collision_blind", False), ("w1", 1.0), ("w2", 1.0), ("plot", None),
    ("history", None), ("storage", None), ("study_name", None), ("robot", "holonomic"),
    ("controller", "apf"), ("time_limit", None),
)  # fmt: skip


def _outcome_text(f: float | None, reached: bool, collided: bool) -> str:
    ft = "inf (not reached)" if f is None else f"{f:.6g}"
    return f"{ft} (reached {'yes' if reached else 'no'}, collided {'yes' if collided else 'no'})"


def run_amortised(args: argparse.Namespace) -> int:
    """``vo-gym tune --amortised RUN --scenario S``: the run's λ for S (one forward pass on the robot's
    first laser scan there) beside the optimum of the grid over λ on S (the same paths: the env's)."""
    bad = [k for k, default in _NOT_AMORTISED if getattr(args, k, default) != default]
    if bad:
        names = ", ".join("--" + k.replace("_", "-") for k in bad)
        raise ValueError(f"--amortised takes --scenario and --resolution only, not {names}")
    scenarios = args.scenario or []
    if len(scenarios) != 1:
        raise ValueError(f"--amortised needs exactly one --scenario (a scene), got {len(scenarios)}")
    spec = scenarios[0]
    from vo_gym.core.scenarios import SCENARIO_SETS

    if spec in (*SCENARIO_SETS, "random", "moving"):
        raise ValueError(
            f"--scenario must name one scene for --amortised (e.g. barn:17 or a file), got {spec!r}"
        )
    resolution = 0.01 if args.resolution is None else args.resolution
    from vo_gym.agents.rl.per_scene import SceneTuner, grid_outcomes, oracle

    tuner = SceneTuner.from_run(args.amortised)
    robot = tuner.robot
    for k in ("diameter", "margin", "step"):
        given = getattr(args, k)
        if given is not None and not math.isclose(given, getattr(robot, k), rel_tol=1e-12):
            raise ValueError(
                f"--{k} {given:g} is not the run's robot ({k} {getattr(robot, k):g} m): a run picks lambda "
                "for the robot it was trained for; leave out --diameter, --margin and --step"
            )
    batch = tuner.scenes([spec])
    lam = float(tuner.predict_batch(batch)[0])
    pick = batch.evaluate([lam])
    grid, out = grid_outcomes(batch, resolution)
    k = int(oracle(out)[0])

    def fit(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    result = {
        "scenario": batch.scenarios[0].name,
        "run": str(args.amortised),
        "algo": tuner.config.get("algo"),
        "timesteps": int(getattr(tuner.model, "num_timesteps", 0)),
        "diameter": robot.diameter,
        "margin": robot.margin,
        "step": robot.step,
        "lambda": round(lam, 6),
        "fitness": fit(pick.fitness[0]),
        "score": float(pick.score[0]),
        "reached": bool(pick.reached[0]),
        "collided": bool(pick.collided[0]),
        "success": bool(pick.success[0]),
        "grid_lambda": float(grid[k]),
        "grid_fitness": fit(out.fitness[0, k]),
        "grid_score": float(out.score[0, k]),
        "grid_reached": bool(out.reached[0, k]),
        "grid_collided": bool(out.collided[0, k]),
        "grid_points": int(grid.size),
        "regret": float(pick.score[0] - out.score[0, k]),
    }
    if args.json:
        print(json.dumps(result), flush=True)
        return 0
    lines = [
        f"scenario   {result['scenario']}",
        f"run        {result['run']} ({result['algo']}, {result['timesteps']} steps)",
        f"robot      diameter {robot.diameter:g} m, margin {robot.margin:g} m, step {robot.step:g} m",
        f"lambda     {lam:.4g} (the run's pick, from the first laser scan)",
        f"F          {_outcome_text(result['fitness'], result['reached'], result['collided'])}",
        f"lambda*    {result['grid_lambda']:.4g} (the grid's optimum, {grid.size} points)",
        "F*         "
        + _outcome_text(result["grid_fitness"], result["grid_reached"], result["grid_collided"]),
        f"regret     {result['regret']:.6g} (failure score of the pick minus the optimum's)",
    ]
    print("\n".join(lines), flush=True)
    return 0
