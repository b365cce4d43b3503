"""The tuner benchmark: which tuner to trust, and how fast it gets there.

Every tuner runs, with its default budget and ``seeds`` seeds, on every *problem*: one of the paper's three
robot configurations (:data:`vo_gym.core.paper.PAPER_ROBOTS`) on one scenario, the paper's test case
``paper-a3`` or one of ``k_random`` random scenarios from the env's generator (the first ones, from
``scenario_seed``, on which some lam of [0, 1] reaches the goal for all three robots and F is not flat in lam,
see :func:`make_problems`). Each problem's reference is the dense grid: lam on [0, 1] at
``reference_resolution`` (default 0.0005, 2001 points). A run "gets there" when its best F is within 1 % of
the grid's (``F <= 1.01 F_grid``; a continuous tuner may also end below it).

Outputs in ``out_dir``: ``results.csv`` (one row per run), ``convergence.csv`` (best F so far after
each evaluation of each run), ``table.md`` (per tuner, then per problem and tuner: lam*, F*,
evaluations until within 1 %, wall time, how often it got there) and ``convergence.png`` (best F
against evaluations, median and min-max band over the seeds, one panel per problem).
"""

from __future__ import annotations

import csv
import io
import math
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.pool import check_workers, run_tasks
from vo_gym.agents.tuning.base import check_budget, get_tuner, tuner_class, tuner_names
from vo_gym.agents.tuning.objective import Objective, check_path_steps, make_robot
from vo_gym.agents.tuning.plots import plot_convergence
from vo_gym.core.algorithm2 import acceptable, lambda_grid
from vo_gym.core.config import PlannerConfig, RobotConfig, StepSizeWarning, check_real
from vo_gym.core.generators import max_start_goal_distance, random_scenario
from vo_gym.core.io import check_new_files, check_out, write_text_atomic
from vo_gym.core.paper import PAPER_ROBOTS, TEST_SCENARIO, PaperRobot
from vo_gym.core.planner import rollout
from vo_gym.core.scenarios import Scenario, get_scenario

__all__ = ["Problem", "make_problems", "run_benchmark"]


TARGET = 0.01  # "within 1 %"
#: The most random scenarios :func:`make_problems` draws (by default) to find its solvable ones.
MAX_DRAWS = 1000


@dataclass(frozen=True)
class Problem:
    """One robot on one scenario, with its dense-grid optimum."""

    name: str
    robot: RobotConfig
    scenario: Scenario
    ref_lambda: float
    ref_fitness: float

    @property
    def target(self) -> float:
        return self.ref_fitness * (1.0 + TARGET)


def _reference(robot: RobotConfig, sc: Scenario, resolution: float) -> tuple[float, float, float]:
    """The dense grid's best lam and F among the paths that reach the goal without a collision, and
    the fraction of the grid within 1 % of that F."""
    grid = lambda_grid(resolution)
    res = rollout(sc, robot, grid, record_paths=False)
    f = np.where(acceptable(res), res.fitness, np.inf)
    if not np.isfinite(f).any():
        return math.nan, math.inf, 1.0
    i = int(np.argmin(f))
    return float(grid[i]), float(f[i]), float(np.mean(f <= f[i] * (1.0 + TARGET)))


def _robot(r: RobotConfig | PaperRobot) -> RobotConfig:
    if isinstance(r, PaperRobot):
        return make_robot(r.diameter, r.step, r.margin, warn=False)
    if isinstance(r, RobotConfig):
        return r
    raise ValueError(f"robots must be RobotConfig or PaperRobot objects, got {r!r}")


def make_problems(
    k_random: int = 2,
    *,
    robots: Sequence[RobotConfig | PaperRobot] = PAPER_ROBOTS,
    scenario_seed: int = 0,
    n_obstacles: int = 10,
    reference_resolution: float = 0.0005,
    include_paper: bool = True,
    max_easy_fraction: float = 0.2,
    max_draws: int = MAX_DRAWS,
) -> list[Problem]:
    """The problems of the benchmark (see the module docstring).

    A random scenario is kept when, for every robot, some lam reaches the goal and at most
    ``max_easy_fraction`` of the reference grid is within 1 % of the optimum (on the others, where
    the obstacles hardly matter and F is flat in lam, every tuner "gets there" at its first
    evaluation and the benchmark learns nothing).
    """
    k = int(check_real("k_random", k_random, nonnegative=True, integer=True))
    bots = [_robot(r) for r in robots]
    if not bots:
        raise ValueError("robots must hold at least one RobotConfig")
    scenarios: list[tuple[Scenario, list[tuple[float, float]]]] = []
    if include_paper:
        sc = get_scenario(TEST_SCENARIO)
        scenarios.append((sc, [_reference(b, sc, reference_resolution) for b in bots]))
    rng = np.random.default_rng(scenario_seed)
    draws = 0
    while sum(s.name.startswith("random") for s, _ in scenarios) < k:
        draws += 1
        if draws > max_draws:
            raise ValueError(f"found fewer than {k} solvable random scenarios in {max_draws} draws")
        sc = random_scenario(rng, n_obstacles, name=f"random-{scenario_seed}-{draws - 1}")
        refs = [_reference(b, sc, reference_resolution) for b in bots]
        if all(math.isfinite(f) and easy <= max_easy_fraction for _, f, easy in refs):
            scenarios.append((sc, refs))
    if not scenarios:
        raise ValueError("no problem: give include_paper=True or k_random >= 1")
    out = []
    for j, b in enumerate(bots):
        for sc, refs in scenarios:
            lam, f, _ = refs[j]
            if not math.isfinite(f):
                continue
            out.append(Problem(f"{sc.name} d{b.diameter:g} s{b.step:g} m{b.margin:g}", b, sc, lam, f))
    return out


def _check_work(k_random: float, seeds: int, budgets: dict[str, int], resolution: float) -> None:
    """Refuse, before any scenario is drawn, a benchmark beyond
    :data:`~vo_gym.agents.tuning.objective.MAX_PATH_STEPS`: its reference grids and all its runs, as if
    no path arrived (random scenarios counted at the longest start-goal distance the generator draws,
    the draws it rejects not counted), and more random scenarios than :func:`make_problems` may draw."""
    k = int(k_random)
    if k > MAX_DRAWS:
        raise ValueError(
            f"k_random must be <= {MAX_DRAWS} (the random scenarios make_problems draws at most), got {k}"
        )
    grid = len(lambda_grid(resolution))
    planner = PlannerConfig()
    paper = get_scenario(TEST_SCENARIO).distance
    far = max_start_goal_distance()
    per_path = sum(
        planner.budget(paper, r.step) + k * planner.budget(far, r.step) for r in map(_robot, PAPER_ROBOTS)
    )
    runs = seeds * sum(budgets.values())
    check_path_steps(
        (grid + runs) * per_path,
        "the benchmark",
        f" (the paper's 3 robots x {1 + k} scenarios, each a reference grid of {grid} and {runs} "
        "evaluations of the tuners' runs)",
        "fewer seeds (--seeds) or random scenarios (--random), a coarser --reference-resolution or smaller "
        "budgets",
    )


def _run(task: dict[str, Any]) -> tuple[dict[str, Any], list[float]]:
    """One tuner on one problem with one seed (in a worker process)."""
    p: Problem = task["problem"]
    name = task["tuner"]
    opts: dict[str, Any] = {"progress": False}
    if name != "grid":
        opts["seed"] = task["seed"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StepSizeWarning)
        objective = Objective((p.scenario,), p.robot)
        t0 = time.perf_counter()
        res = get_tuner(name, **opts).tune(objective, task["budget"])
        seconds = time.perf_counter() - t0
    curve = res.best_so_far()
    f = float(res.best.score)
    hit_at = res.evaluations_to(p.target)
    row = {
        "tuner": name,
        "problem": p.name,
        "scenario": p.scenario.name,
        "diameter": p.robot.diameter,
        "step": p.robot.step,
        "margin": p.robot.margin,
        "seed": task["seed"],
        "lambda": res.lam,
        "fitness": f,
        "ref_lambda": p.ref_lambda,
        "ref_fitness": p.ref_fitness,
        "gap": f / p.ref_fitness - 1.0 if p.ref_fitness > 0 else f - p.ref_fitness,
        "lam_error": abs(res.lam - p.ref_lambda),
        "evals_to_1pct": hit_at,
        "hit": hit_at is not None,
        "evaluations": res.n_evaluations,
        "seconds": seconds,
    }
    return row, curve.tolist()


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def _med(xs: Sequence[float]) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def _f(x: float | None, fmt: str) -> str:
    return "—" if x is None else format(x, fmt)


def _markdown(
    rows: list[dict[str, Any]],
    problems: list[Problem],
    tuners: list[str],
    budgets: dict[str, int],
    settings: dict[str, Any],
) -> str:
    out = ["# Tuner benchmark", ""]
    out.append(
        f"{len(problems)} problems (the paper's three robots x {settings['scenarios']}), "
        f"{settings['seeds']} seeds per tuner and problem, each tuner at its default budget. Reference: the "
        f'dense grid, lam on [0, 1] at resolution {settings["reference_resolution"]}. "Within 1 %": best F '
        f"<= 1.01 x F_grid. Command: `{settings['command']}`. Total wall time {settings['wall_time']:.0f} s "
        f"on {settings['workers']} worker process(es)."
    )
    out += ["", "## Per tuner (all problems)", ""]
    out.append(
        "| tuner | budget | runs | within 1 % | evaluations to 1 % (median, runs that got there) | "
        "median F / F_grid - 1 | median abs(lam* - lam_grid) | median wall time per run (s) |"
    )
    out.append("|---|---:|---:|---:|---:|---:|---:|---:|")
    for t in tuners:
        rs = [r for r in rows if r["tuner"] == t]
        hits = [r for r in rs if r["hit"]]
        out.append(
            f"| {t} | {budgets[t]} | {len(rs)} | {len(hits)}/{len(rs)} "
            f"({100 * len(hits) / max(len(rs), 1):.0f} %) | "
            f"{_f(_med([r['evals_to_1pct'] for r in hits]), '.0f')} | "
            f"{_f(_med([r['gap'] for r in rs]), '+.2%')} | {_f(_med([r['lam_error'] for r in rs]), '.4f')} | "
            f"{_f(_med([r['seconds'] for r in rs]), '.2f')} |"
        )
    out += [
        "",
        "## Per problem",
        "",
        "lam* and F*: median over the seeds; evaluations to 1 %: median over the seeds that got there.",
        "",
    ]
    out.append(
        "| problem | lam_grid | F_grid | tuner | lam* | F* | evaluations to 1 % | within 1 % "
        "| wall time (s) |"
    )
    out.append("|---|---:|---:|---|---:|---:|---:|---:|---:|")
    for p in problems:
        for t in tuners:
            rs = [r for r in rows if r["tuner"] == t and r["problem"] == p.name]
            if not rs:
                continue
            hits = [r for r in rs if r["hit"]]
            out.append(
                f"| {p.name} | {p.ref_lambda:.4f} | {p.ref_fitness:.5g} | {t} | "
                f"{_f(_med([r['lambda'] for r in rs]), '.4f')} | "
                f"{_f(_med([r['fitness'] for r in rs]), '.5g')} | "
                f"{_f(_med([r['evals_to_1pct'] for r in hits]), '.0f')} | {len(hits)}/{len(rs)} | "
                f"{_f(_med([r['seconds'] for r in rs]), '.2f')} |"
            )
    return "\n".join(out) + "\n"


def run_benchmark(
    out_dir: str | Path,
    *,
    tuners: Sequence[str] | None = None,
    k_random: int = 2,
    seeds: int = 3,
    budgets: dict[str, int] | None = None,
    scenario_seed: int = 0,
    n_obstacles: int = 10,
    reference_resolution: float = 0.0005,
    workers: int = 1,
    progress: bool = False,
    plot: bool = True,
    command: str = "",
    overwrite: bool = False,
) -> dict[str, Any]:
    """Run the benchmark and write its files (see the module docstring); returns the rows and paths.

    An existing file of these names in ``out_dir`` is refused before anything runs, unless ``overwrite``.
    """
    check_out(out_dir)
    names = list(tuners or tuner_names())
    if not names:
        raise ValueError("tuners must name at least one tuner")
    for n in names:
        tuner_class(n)
    s = int(check_real("seeds", seeds, positive=True, integer=True))
    nw = check_workers(workers)
    budgets = dict(budgets or {})
    for k, v in budgets.items():
        if k not in names:
            raise ValueError(f"a budget was given for {k!r}, which is not among the tuners {names}")
        budgets[k] = check_budget(v, f"budget of {k}")
    full = {n: budgets.get(n, get_tuner(n).default_budget(1)) for n in names}
    _check_work(
        check_real("k_random", k_random, nonnegative=True, integer=True), s, full, reference_resolution
    )
    out = Path(out_dir)
    check_new_files(
        [
            out / f
            for f in ("results.csv", "convergence.csv", "table.md", *(["convergence.png"] if plot else []))
        ],
        overwrite=overwrite,
    )
    t0 = time.perf_counter()
    problems = make_problems(
        k_random,
        scenario_seed=scenario_seed,
        n_obstacles=n_obstacles,
        reference_resolution=reference_resolution,
    )
    tasks = [
        {"tuner": n, "problem": p, "seed": seed, "budget": budgets.get(n)}
        for p in problems
        for n in names
        for seed in range(s)
    ]
    done: dict[int, tuple[dict[str, Any], list[float]]] = {}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(tasks), desc="benchmark", unit="run", file=sys.stderr, leave=False)

    def keep(i: int, result: tuple[dict[str, Any], list[float]]) -> None:
        done[i] = result
        if bar is not None:
            bar.update(1)

    try:
        run_tasks(_run, tasks, nw, keep)
    finally:
        if bar is not None:
            bar.close()
    results = [done[i] for i in range(len(tasks))]  # in the order of the tasks, however they finished
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    rows = [r for r, _ in results]
    write_text_atomic(out / "results.csv", _csv(rows))
    conv_rows = [
        {
            "tuner": r["tuner"],
            "problem": r["problem"],
            "seed": r["seed"],
            "evaluations": i + 1,
            "best_fitness": v,
        }
        for r, curve in results
        for i, v in enumerate(curve)
    ]
    write_text_atomic(out / "convergence.csv", _csv(conv_rows))
    settings = {
        "scenarios": (
            f"(paper-a3 + {k_random} random scenarios, seed {scenario_seed}, {n_obstacles} obstacles)"
        ),
        "seeds": s,
        "reference_resolution": reference_resolution,
        "command": command or "run_benchmark(...)",
        "wall_time": wall,
        "workers": nw,
    }
    write_text_atomic(out / "table.md", _markdown(rows, problems, names, full, settings))
    files = {
        "results": str(out / "results.csv"),
        "convergence_csv": str(out / "convergence.csv"),
        "table": str(out / "table.md"),
    }
    if plot:
        curves: dict[str, dict[str, list[np.ndarray]]] = {p.name: {} for p in problems}
        for r, curve in results:
            curves[r["problem"]].setdefault(r["tuner"], []).append(np.asarray(curve))
        plot_convergence(
            curves,
            {p.name: p.ref_fitness for p in problems},
            out / "convergence.png",
            title="best F against evaluations (median and min-max over seeds)",
        )
        files["convergence"] = str(out / "convergence.png")
    return {"rows": rows, "problems": problems, "files": files, "wall_time": wall}
