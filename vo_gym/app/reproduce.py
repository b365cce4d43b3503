"""Reproduction of the paper: Figures A1 to A7 and its reported optima, side by side with ours.

Everything drawn or tabulated here is computed from the library (:mod:`vo_gym.core.forces`,
:mod:`vo_gym.core.planner`, :mod:`vo_gym.core.fitness`, :func:`vo_gym.core.algorithm2.algorithm2`); nothing is typed in
from the paper except the numbers it reports, which are labelled as the paper's.

- :func:`gnron_line`: the data of Figure A1 (forces and potentials along the GNRON line).
- :func:`reproduce_table`: the paper's three robots, the paper's lam and ours (Table).
- :func:`alternative_optima`: lam* under other readings of the paper, **for the reproduction's
  evidence only** (docs/model.md's reading is the project's; these exist to show why).
- ``figure_a1`` ... ``figure_a7``: the figures, drawn with matplotlib's object API (no pyplot, so
  nothing depends on a display or on global state).
- :func:`reproduce`: everything above, written atomically into one directory.

Units: metres, radians (degrees only in figure labels).
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vo_gym.core.config import (
    FieldConfig,
    FitnessConfig,
    PlannerConfig,
    RobotConfig,
    check_lambdas,
    check_real,
)
from vo_gym.core.fitness import path_fitness, safe_values, turn_angles, window_mask
from vo_gym.core.forces import (
    attraction,
    attractive_potential,
    lambda_weights,
    obstacle_geometry,
    repulsion,
    repulsive_potential,
    total_force,
    virtual_obstacle_distance,
    virtual_obstacle_magnitude,
)
from vo_gym.core.io import write_atomic
from vo_gym.core.paper import (
    A1_LAMBDAS,
    A2_LAMBDAS,
    A2_ROBOT,
    A4_LAMBDA,
    A4_ROBOT,
    A5_LAMBDA,
    A5_ROBOT,
    PAPER_ROBOTS,
    PaperRobot,
)
from vo_gym.core.planner import RolloutResult, rollout
from vo_gym.core.scenarios import Scenario, get_scenario

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "PaperRobot",
    "PAPER_ROBOTS",
    "DEFAULT_RESOLUTION",
    "DEFAULT_DPI",
    "FIGURE_SIZES",
    "A1_LAMBDAS",
    "A2_LAMBDAS",
    "A2_ROBOT",
    "A4_ROBOT",
    "A4_LAMBDA",
    "A5_ROBOT",
    "A5_LAMBDA",
    "GnronLine",
    "gnron_line",
    "spurious_minima",
    "MarginEntry",
    "margin_entry",
    "TableRow",
    "reproduce_table",
    "table_markdown",
    "table_csv",
    "READINGS",
    "ReadingRow",
    "plan_constant_step",
    "reading_rollout",
    "alternative_optima",
    "readings_markdown",
    "readings_csv",
    "write_atomic",
    "FIGURES",
    "Reproduction",
    "reproduce",
]

#: Algorithm 2's grid resolution used for the table (the paper's was 0.1; ours is finer).
DEFAULT_RESOLUTION = 0.005
#: Resolution of the alternative readings' grids (a per-path fitness, so a little coarser).
READINGS_RESOLUTION = 0.01
#: Dots per inch of the written figures.
DEFAULT_DPI = 110


#: Figure sizes in inches (width, height); at ``dpi`` a figure is ``(h * dpi, w * dpi)`` pixels.
FIGURE_SIZES: dict[str, tuple[float, float]] = {
    "a1": (13.0, 4.2),
    "a2": (11.0, 4.4),
    "a3": (8.0, 4.4),
    "a4": (11.0, 5.0),
    "a5": (11.0, 5.0),
    "a6": (10.0, 11.0),
    "a7": (11.0, 4.6),
}


def _robot(params: dict) -> RobotConfig:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # our chosen parameters must respect step <= radius
        return RobotConfig(**params)


# ---------------------------------------------------------------------------------------------
# Figure A1: the GNRON line
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GnronLine:
    """Forces and potentials along the GNRON line (scenario ``paper-a1``), as in Figure A1.

    The line is ``y = goal_y``; positions ``x`` are nodes, forces are evaluated at the midpoints
    ``xm`` between nodes (the goal is a node, so no force is ever evaluated at the goal, where
    the direction to it is undefined).

    With the virtual obstacle, the force is not the gradient of any potential in 2-D (the virtual
    obstacle moves with the robot), so on the line the "potential" is *defined* as minus the
    integral of the force along the line, ``U(x) = U(x_0) - int_{x_0}^{x} F_x dx`` (two-point
    Gauss-Legendre per cell).
    Without it, the same integral is the classic attractive plus repulsive potential up to a
    constant; the classic curve is anchored so that both agree at ``x_0`` and
    ``potential_analytic`` holds the closed form for comparison. The curves with the virtual
    obstacle are anchored at 0 at the goal.

    Attributes:
        x: nodes, metres, shape ``(n,)``; xm: midpoints, ``(n - 1,)``.
        goal_x, obstacle_x: positions on the line, metres.
        force_classic: ``F_x`` without virtual obstacle at ``xm``.
        potential_classic: the force integral without virtual obstacle at ``x``.
        potential_analytic: ``0.5 zeta (x_g - x)^2 + 0.5 eta (1/rho - 1/rho0)^2`` at ``x``.
        lams: the lam values with a virtual obstacle.
        force_vo: ``F_x`` with it, shape ``(len(lams), n - 1)``.
        potential_vo: the force integral with it, ``(len(lams), n)``.
        local_min_x: the spurious local minima of the classic curve (``x`` values).
        vo_local_min_x: the spurious minima with the virtual obstacle, one array per lam.
    """

    x: np.ndarray
    xm: np.ndarray
    goal_x: float
    obstacle_x: float
    force_classic: np.ndarray
    potential_classic: np.ndarray
    potential_analytic: np.ndarray
    lams: np.ndarray
    force_vo: np.ndarray
    potential_vo: np.ndarray
    local_min_x: np.ndarray
    vo_local_min_x: tuple[np.ndarray, ...]


def _integrate(x: np.ndarray, force: Callable[[np.ndarray], np.ndarray], u0: float) -> np.ndarray:
    """``U(x_k) = u0 - int_{x_0}^{x_k} F dx``: minus the force integral along the line.

    Two-point Gauss-Legendre in each cell between nodes (error of order ``h^4``); the force is never
    evaluated at a node, hence never at the goal.
    """
    h = np.diff(x)
    mid = 0.5 * (x[:-1] + x[1:])
    off = h / (2.0 * math.sqrt(3.0))
    cell = 0.5 * h * (force(mid - off) + force(mid + off))
    u = np.empty_like(x)
    u[0] = u0
    u[1:] = u0 - np.cumsum(cell)
    return u


def spurious_minima(
    x: np.ndarray, potential: np.ndarray, goal_x: float, tol: float | None = None
) -> np.ndarray:
    """Positions of the strict-left local minima of ``potential`` other than the goal.

    A node ``k`` is a local minimum when ``U[k-1] > U[k] <= U[k+1]`` (interior nodes only); those
    within ``tol`` of the goal (default: two node spacings) are the goal's own minimum, not spurious.
    """
    x = np.asarray(x, dtype=np.float64)
    u = np.asarray(potential, dtype=np.float64)
    if x.shape != u.shape or x.ndim != 1 or x.size < 3:
        raise ValueError(f"x and potential must be 1-D of the same length >= 3, got {x.shape} and {u.shape}")
    if tol is None:
        tol = 2.0 * float(np.max(np.diff(x)))
    k = np.nonzero((u[1:-1] < u[:-2]) & (u[1:-1] <= u[2:]))[0] + 1
    return x[k][np.abs(x[k] - goal_x) > tol]


def gnron_line(
    lams: Iterable[float] = A1_LAMBDAS,
    *,
    x_min: float = 0.0,
    x_max: float = 3.45,
    spacing: float = 0.001,
    scenario: Scenario | str = "paper-a1",
    field: FieldConfig | None = None,
) -> GnronLine:
    """The data of Figure A1 on the GNRON line of ``scenario`` (one obstacle on the line past the goal).

    Args:
        lams: robot size factors with the virtual obstacle, each > 0.
        x_min, x_max: the stretch of the line, metres (``x_max`` must stop short of the obstacle).
        spacing: node spacing, metres (> 0).
        scenario: a scenario whose start, goal and obstacles lie on one horizontal line.
        field: gains (default: the scenario's).
    """
    sc = get_scenario(scenario)
    fc = field or sc.field_config
    lam_arr = check_lambdas(list(lams), "lams")
    if np.any(lam_arr <= 0):
        raise ValueError(f"lams must all be > 0 for the virtual obstacle's force, got {lam_arr.tolist()}")
    h = check_real("spacing", spacing, positive=True)
    lo = check_real("x_min", x_min)
    hi = check_real("x_max", x_max)
    gx, gy = float(sc.goal[0]), float(sc.goal[1])
    if sc.n_obstacles == 0 or not np.allclose(sc.centers[:, 1], gy) or not math.isclose(sc.start[1], gy):
        raise ValueError(
            f"scenario {sc.name!r} must have its start, goal and obstacles on one horizontal line"
        )
    ox = float(sc.centers[np.argmin(np.abs(sc.centers[:, 0] - gx)), 0])
    if not lo < gx < hi:
        raise ValueError(f"x_min < goal x < x_max expected, got x_min={lo}, goal x={gx}, x_max={hi}")
    blocked = [c for c, r in zip(sc.centers[:, 0], sc.radii) if lo - r <= c <= hi + r]
    if blocked:
        raise ValueError(
            f"the stretch [x_min, x_max] = [{lo}, {hi}] must not reach an obstacle, got one at x={blocked[0]}"
        )
    # nodes on a lattice through the goal, so that the goal is a node and never a midpoint
    k_lo = math.ceil((lo - gx) / h - 1e-9)
    k_hi = math.floor((hi - gx) / h + 1e-9)
    x = gx + h * np.arange(k_lo, k_hi + 1)
    xm = 0.5 * (x[:-1] + x[1:])

    def fx(xs: np.ndarray, lam: float | None) -> np.ndarray:
        qs = np.stack((xs, np.full_like(xs, gy)), axis=-1)
        return total_force(qs, sc.goal, sc.centers, sc.radii, lam, fc)[:, 0]

    q = np.stack((x, np.full_like(x, gy)), axis=-1)
    f_classic = fx(xm, None)
    rho, _ = obstacle_geometry(q, sc.centers, sc.radii)
    u_an = attractive_potential(q, sc.goal, fc.zeta) + repulsive_potential(rho, fc.eta, fc.rho0)
    u_classic = _integrate(x, lambda xs: fx(xs, None), float(u_an[0]))
    goal_k = -k_lo
    f_vo = np.empty((lam_arr.size, xm.size))
    u_vo = np.empty((lam_arr.size, x.size))
    for i, lam in enumerate(lam_arr):
        f_vo[i] = fx(xm, float(lam))
        u = _integrate(x, lambda xs, lam=float(lam): fx(xs, lam), 0.0)
        u_vo[i] = u - u[goal_k]
    for name, arr in (
        ("force_classic", f_classic),
        ("force_vo", f_vo),
        ("potential_vo", u_vo),
        ("potential_classic", u_classic),
        ("potential_analytic", u_an),
    ):
        if not np.all(np.isfinite(arr)):
            raise ValueError(
                f"Figure A1: {name} is not finite on [{lo}, {hi}]; move x_max away from the obstacle"
            )
    return GnronLine(
        x=x,
        xm=xm,
        goal_x=gx,
        obstacle_x=ox,
        force_classic=f_classic,
        potential_classic=u_classic,
        potential_analytic=u_an,
        lams=lam_arr,
        force_vo=f_vo,
        potential_vo=u_vo,
        local_min_x=spurious_minima(x, u_classic, gx),
        vo_local_min_x=tuple(spurious_minima(x, u, gx) for u in u_vo),
    )


# ---------------------------------------------------------------------------------------------
# The table: the paper's optima and ours
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MarginEntry:
    """How far a path enters the safety margin (metres, >= 0; 0 means it stays outside).

    ``safe = min_i rho_i - R_r - margin`` (3.5) is measured at the path's points; the entry over a
    set of points is ``max(0, -min safe)``. Several sets, because the test case's goal itself can
    lie inside the margin (then every path that reaches it enters the margin there):

    Attributes:
        whole_path: over every point, start and goal included.
        at_goal: at the goal point alone (unavoidable for any path that reaches it).
        before_goal: over the points before the goal (the goal point left out).
        approach: over the points farther than one step from the goal (the goal and the last
            constant-step point, from which the robot moves onto the goal, left out).
        min_clearance: the smallest ``min_i rho_i - R_r`` over every point (metres).
    """

    whole_path: float
    at_goal: float
    before_goal: float
    approach: float
    min_clearance: float


def margin_entry(path: np.ndarray, scenario: Scenario, robot: RobotConfig) -> MarginEntry:
    """The :class:`MarginEntry` of ``path`` (points ``(n, 2)``, ending at the goal) on ``scenario``."""
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2:
        raise ValueError(f"path must be an (n, 2) array with n >= 2, got shape {path.shape}")
    if scenario.n_obstacles == 0:  # nothing to enter
        return MarginEntry(0.0, 0.0, 0.0, 0.0, math.inf)
    safe = safe_values(path, scenario.centers, scenario.radii, robot)
    far = np.hypot(*(path - scenario.goal).T) > robot.step

    def entry(s: np.ndarray) -> float:
        return float(max(0.0, -s.min())) if s.size else 0.0

    return MarginEntry(
        whole_path=entry(safe),
        at_goal=entry(safe_values(scenario.goal[None], scenario.centers, scenario.radii, robot)),
        before_goal=entry(safe[:-1]),
        approach=entry(safe[far]),
        min_clearance=float(safe.min() + robot.margin),
    )


@dataclass(frozen=True)
class TableRow:
    """One robot of the table: the paper's lam, ours, and our path's clearances.

    Attributes:
        robot: the configuration (with the paper's numbers).
        lam: our lam* (Algorithm 2 at ``resolution``).
        fitness: our F at lam*; fitness_at_paper: our F at the paper's lam (``None`` if withheld).
        entry: the margin entries of our best path; entry_at_paper: of our path at the paper's lam.
        collided: our best path overlaps the obstacle.
        resolution: the grid resolution.
    """

    robot: PaperRobot
    lam: float
    fitness: float
    fitness_at_paper: float | None
    entry: MarginEntry
    entry_at_paper: MarginEntry | None
    collided: bool
    resolution: float

    @property
    def difference(self) -> float | None:
        """``|our lam* - paper lam|``, ``None`` where the paper's value is withheld."""
        return None if self.robot.paper_lam is None else abs(self.lam - self.robot.paper_lam)


def reproduce_table(
    resolution: float = DEFAULT_RESOLUTION,
    robots: Sequence[PaperRobot] = PAPER_ROBOTS,
    scenario: Scenario | str = "paper-a3",
) -> list[TableRow]:
    """Run Algorithm 2 for each of the paper's robots on the test case and measure the best paths."""
    from vo_gym.core.algorithm2 import algorithm2

    sc = get_scenario(scenario)
    rows = []
    for pr in robots:
        robot = pr.robot
        g = algorithm2(robot, sc, resolution=resolution)
        entry = margin_entry(g.best_path, sc, robot)
        f_paper = e_paper = None
        if pr.paper_lam is not None:
            rp = rollout(sc, robot, pr.paper_lam)
            f_paper = float(rp.fitness[0])
            e_paper = margin_entry(rp.path(0), sc, robot) if bool(rp.reached[0]) else None
        rows.append(
            TableRow(
                robot=pr,
                lam=g.lam,
                fitness=g.fitness,
                fitness_at_paper=f_paper,
                entry=entry,
                entry_at_paper=e_paper,
                collided=bool(g.rollout.collided[g.index]),
                resolution=resolution,
            )
        )
    return rows


_CSV_COLUMNS = (
    "robot",
    "diameter_m",
    "margin_m",
    "step_m",
    "paper_lambda",
    "our_lambda",
    "abs_difference",
    "our_F",
    "our_F_at_paper_lambda",
    "min_clearance_m",
    "entry_whole_path_m",
    "entry_at_goal_m",
    "entry_before_goal_m",
    "entry_approach_m",
    "paper_entry_m",
    "entry_approach_at_paper_lambda_m",
    "collided",
    "resolution",
)


def _num(v: float | None, fmt: str = ".10g") -> str:
    """A number for the CSV; ``None`` becomes an empty field (the paper's value is withheld)."""
    if v is None:
        return ""
    if not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    return format(v, fmt)


def table_csv(rows: Sequence[TableRow]) -> str:
    """The table as CSV text (full precision; empty fields where the paper gives no number)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_CSV_COLUMNS)
    for r in rows:
        pr, e = r.robot, r.entry
        w.writerow(
            [
                pr.label,
                _num(pr.diameter),
                _num(pr.margin),
                _num(pr.step),
                _num(pr.paper_lam),
                _num(r.lam),
                _num(r.difference),
                _num(r.fitness),
                _num(r.fitness_at_paper),
                _num(e.min_clearance),
                _num(e.whole_path),
                _num(e.at_goal),
                _num(e.before_goal),
                _num(e.approach),
                _num(pr.paper_entry),
                _num(None if r.entry_at_paper is None else r.entry_at_paper.approach),
                str(r.collided).lower(),
                _num(r.resolution),
            ]
        )
    return buf.getvalue()


def _md(v: float | None, digits: int = 3) -> str:
    if v is None:
        return "—"
    if not math.isfinite(v):
        return "∞" if v > 0 else "−∞"
    return f"{v:.{digits}f}"


def table_markdown(rows: Sequence[TableRow]) -> str:
    """The table as Markdown, with a legend for its columns."""
    res = rows[0].resolution if rows else DEFAULT_RESOLUTION
    lines = [
        "| robot | diameter (m) | margin (m) | step (m) | paper λ | our λ* | \\|difference\\| | our F(λ*) "
        "| our F(paper λ) | min clearance (m) | entry: whole path (m) | entry: at the goal (m) "
        "| entry: before the goal (m) | entry: approach (m) | paper's entry (m) |",
        "| --- " * 15 + "|",
    ]
    for r in rows:
        pr, e = r.robot, r.entry
        paper_lam = "withheld" if pr.paper_lam is None else f"{pr.paper_lam:.2f}"
        lines.append(
            f"| {pr.label} | {pr.diameter:g} | {pr.margin:g} | {pr.step:g} | {paper_lam} | {r.lam:.3f} "
            f"| {_md(r.difference)} | {_md(r.fitness, 4)} | {_md(r.fitness_at_paper, 4)} "
            f"| {_md(e.min_clearance)} | {_md(e.whole_path)} | {_md(e.at_goal)} | {_md(e.before_goal)} "
            f"| {_md(e.approach)} | {_md(pr.paper_entry)} |"
        )
    lines += [
        "",
        f"Test case `paper-a3`; our λ* is Algorithm 2 on a grid of resolution {res:g} over [0, 1]. "
        "Clearance is `min_i rho_i - R_r` over the path's points, goal included. The entry into the "
        "margin is `max(0, -min safe)` over: the whole path; the goal point alone (the goal of the test "
        "case lies 0.51 m from the obstacle, so a robot with `R_r + margin > 0.51 m` is inside the "
        "margin at the goal whatever λ); the points before the goal; the approach (the points farther "
        "than one step from the goal). — : not given by the paper.",
    ]
    at_paper = [r for r in rows if r.entry_at_paper is not None]
    if at_paper:
        lines += [
            "",
            "Our path at the paper's λ:",
            "",
            "| robot | paper λ | our F | min clearance (m) | entry: whole path (m) | entry: before the goal (m) "
            "| entry: approach (m) |",
            "| --- " * 7 + "|",
        ]
        for r in at_paper:
            e = r.entry_at_paper
            lines.append(
                f"| {r.robot.label} | {r.robot.paper_lam:.2f} | {_md(r.fitness_at_paper, 4)} "
                f"| {_md(e.min_clearance)} | {_md(e.whole_path)} | {_md(e.before_goal)} | {_md(e.approach)} |"
            )
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Alternative readings of the paper (FOR THE REPRODUCTION'S EVIDENCE ONLY)
# ---------------------------------------------------------------------------------------------

#: The readings compared in docs/reproduction.md. Only ``model`` is the project's model; the others
#: are other ways to read the paper, computed here for the reproduction's evidence only.
READINGS: dict[str, str] = {
    "model": "docs/model.md: the virtual obstacle behind the robot on the goal line (pushes towards the "
    "goal), strength 1/λ³, window A..B = safe <= step plus the closest approach",
    "vo-towards-obstacle": "the virtual obstacle behind the robot on the line from the nearest obstacle "
    "(pushes the robot towards the nearest obstacle), strength 1/λ³",
    "inverse-lambda": "as docs/model.md but the strength 1/λ (the 1/λ² of eq. 3.3 read as part of f_vo)",
    "inverse-lambda-squared": "as docs/model.md but the strength 1/λ²",
    "whole-path-window": "as docs/model.md but d summed over the whole path (no window A..B)",
}


def plan_constant_step(
    scenario: Scenario | str,
    robot: RobotConfig,
    lams: np.ndarray | Sequence[float],
    *,
    push: str = "goal",
    field: FieldConfig | None = None,
    planner: PlannerConfig | None = None,
) -> tuple[list[np.ndarray], np.ndarray]:
    """A plain constant-step planner built from :mod:`vo_gym.core.forces`, batched over lam.

    For the reproduction's evidence only: it lets the virtual obstacle push the robot in another
    direction than docs/model.md's. ``push="goal"`` is docs/model.md's reading (and gives the paths of
    :func:`vo_gym.core.planner.rollout`, which a test checks); ``push="obstacle"`` puts the virtual
    obstacle behind the robot on the line from the nearest obstacle, so that it pushes the robot
    towards that obstacle. Same stopping rules as the planner: reached when within one step of
    the goal (the goal is then appended), not reached when the budget runs out or the force is 0.

    Returns:
        The paths (one ``(n_i, 2)`` array per lam) and a boolean array ``reached``.
    """
    if push not in ("goal", "obstacle"):
        raise ValueError(f"push must be 'goal' or 'obstacle', got {push!r}")
    sc = get_scenario(scenario)
    fc = field or sc.field_config
    pc = planner or PlannerConfig()
    lam = check_lambdas(lams, "lams")
    c_field, c_vo = lambda_weights(lam)
    B = lam.size
    budget = pc.budget(sc.distance, robot.step)
    q = np.tile(sc.start, (B, 1))
    points = [[q[i].copy()] for i in range(B)]
    reached = np.zeros(B, dtype=bool)
    active = np.arange(B)
    for t in range(budget + 1):
        if not active.size:
            break
        qa = q[active]
        dg = sc.goal - qa
        rho_g = np.hypot(dg[:, 0], dg[:, 1])
        near = rho_g <= robot.step
        for i in active[near]:
            reached[i] = True
            if rho_g[np.searchsorted(active, i)] > 0:
                points[i].append(sc.goal.copy())
        if t == budget:
            break
        keep = ~near
        active, qa, dg, rho_g = active[keep], qa[keep], dg[keep], rho_g[keep]
        if not active.size:
            break
        rho, grad = obstacle_geometry(qa, sc.centers, sc.radii)
        g = attraction(qa, sc.goal, fc.zeta) + repulsion(rho, grad, fc.eta, fc.rho0, pc.rho_floor)
        if sc.n_obstacles:
            nearest = np.argmin(rho, axis=1)
            rho_min = rho[np.arange(active.size), nearest]
            rho_vo = np.maximum(virtual_obstacle_distance(rho_g, rho_min), pc.rho_floor)
            k = virtual_obstacle_magnitude(rho_vo, fc.eta, fc.rho0)
            u = dg / rho_g[:, None] if push == "goal" else -grad[np.arange(active.size), nearest]
        else:
            k, u = np.zeros(active.size), np.zeros_like(qa)
        f = c_field[active, None] * g + (c_vo[active] * k)[:, None] * u
        norm = np.hypot(f[:, 0], f[:, 1])
        lim = (norm == 0) & (c_field[active] == 0)  # lam = 0 with the virtual obstacle out of range
        f[lim] = g[lim]
        norm = np.hypot(f[:, 0], f[:, 1])
        moving = norm > 0
        active, qa, f, norm = active[moving], qa[moving], f[moving], norm[moving]
        q[active] = qa + robot.step * f / norm[:, None]
        for i in active:
            points[i].append(q[i].copy())
    return [np.array(p) for p in points], reached


@dataclass(frozen=True)
class ReadingRow:
    """lam* of one reading for one robot (for the reproduction's evidence only).

    Attributes:
        reading: a key of :data:`READINGS`; robot: the configuration.
        lam: the best lam on the grid (``None`` if no lam reaches the goal).
        fitness: F at lam* (``inf`` if none reaches the goal).
        min_clearance: of the best path, metres (``None`` if none reaches the goal).
        reached_fraction: the share of the grid whose path reaches the goal.
        resolution: the grid resolution.
    """

    reading: str
    robot: PaperRobot
    lam: float | None
    fitness: float
    min_clearance: float | None
    reached_fraction: float
    resolution: float


def reading_rollout(
    reading: str, robot: RobotConfig, lams: np.ndarray, scenario: Scenario | str = "paper-a3"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fitness, reached and minimum clearance of each lam under ``reading`` (a key of :data:`READINGS`).

    For the reproduction's evidence only. The exponent readings reuse the planner exactly: a
    strength ``1/lam^p`` equals docs/model.md's ``1/lam'^3`` with ``lam' = lam^(p/3)``. The whole-path
    window uses a band larger than any ``safe`` value. The virtual obstacle towards the obstacle
    uses :func:`plan_constant_step` and :func:`vo_gym.core.fitness.path_fitness`.
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {sorted(READINGS)}, got {reading!r}")
    sc = get_scenario(scenario)
    lams = check_lambdas(lams, "lams")
    if reading == "vo-towards-obstacle":
        paths, reached = plan_constant_step(sc, robot, lams, push="obstacle")
        fit = np.empty(lams.size)
        clear = np.empty(lams.size)
        for i, (p, r) in enumerate(zip(paths, reached)):
            terms = path_fitness(p, sc.centers, sc.radii, robot, FitnessConfig(), reached=bool(r))
            fit[i] = float(terms.fitness)
            clear[i] = float(terms.min_safe) + robot.margin
        return fit, reached, clear
    lam_eff, cfg = lams, FitnessConfig()
    if reading == "inverse-lambda":
        lam_eff = lams ** (1.0 / 3.0)
    elif reading == "inverse-lambda-squared":
        lam_eff = lams ** (2.0 / 3.0)
    elif reading == "whole-path-window":
        cfg = FitnessConfig(band=1e6)
    res = rollout(sc, robot, lam_eff, fitness=cfg, record_paths=False)
    return res.fitness, res.reached, res.min_clearance


def alternative_optima(
    resolution: float = READINGS_RESOLUTION,
    robots: Sequence[PaperRobot] = PAPER_ROBOTS,
    readings: Iterable[str] = tuple(READINGS),
    scenario: Scenario | str = "paper-a3",
) -> list[ReadingRow]:
    """lam* of each reading for each robot on the grid of ``resolution`` (evidence only)."""
    from vo_gym.core.algorithm2 import lambda_grid

    grid = lambda_grid(resolution)
    rows = []
    for reading in readings:
        for pr in robots:
            fit, reached, clear = reading_rollout(reading, pr.robot, grid, scenario)
            ok = np.isfinite(fit)
            if ok.any():
                i = int(np.argmin(np.where(ok, fit, np.inf)))
                rows.append(
                    ReadingRow(
                        reading,
                        pr,
                        float(grid[i]),
                        float(fit[i]),
                        float(clear[i]),
                        float(reached.mean()),
                        resolution,
                    )
                )
            else:
                rows.append(ReadingRow(reading, pr, None, math.inf, None, float(reached.mean()), resolution))
    return rows


def readings_markdown(rows: Sequence[ReadingRow]) -> str:
    """lam* per reading (rows) and robot (columns), as Markdown. For the reproduction's evidence only."""
    robots: list[PaperRobot] = []
    for r in rows:
        if r.robot not in robots:
            robots.append(r.robot)
    head = (
        "| reading (evidence only) | "
        + " | ".join(
            f"{p.label}: λ* (paper {'withheld' if p.paper_lam is None else f'{p.paper_lam:.2f}'})"
            for p in robots
        )
        + " |"
    )
    lines = [head, "| --- " * (len(robots) + 1) + "|"]
    by = {(r.reading, r.robot): r for r in rows}
    for reading in dict.fromkeys(r.reading for r in rows):
        cells = []
        for p in robots:
            r = by.get((reading, p))
            if r is None:
                cells.append("")
            elif r.lam is None:
                cells.append("never reaches the goal (0 of the grid)")
            else:
                cells.append(
                    f"{r.lam:.2f} (F {r.fitness:.3g}, clearance {r.min_clearance:.3f} m, "
                    f"reached {100 * r.reached_fraction:.0f}% of λ)"
                )
        lines.append(f"| `{reading}` | " + " | ".join(cells) + " |")
    res = rows[0].resolution if rows else READINGS_RESOLUTION
    lines += ["", f"Grid resolution {res:g} over [0, 1] on `paper-a3`. Readings:", ""]
    lines += [f"- `{k}`: {READINGS[k]}." for k in dict.fromkeys(r.reading for r in rows)]
    return "\n".join(lines) + "\n"


def readings_csv(rows: Sequence[ReadingRow]) -> str:
    """lam* per reading and robot as CSV (empty fields where no lam reaches the goal)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "reading",
            "robot",
            "paper_lambda",
            "lambda",
            "fitness",
            "min_clearance_m",
            "reached_fraction",
            "resolution",
        ]
    )
    for r in rows:
        w.writerow(
            [
                r.reading,
                r.robot.label,
                _num(r.robot.paper_lam),
                _num(r.lam),
                _num(r.fitness),
                _num(r.min_clearance),
                _num(r.reached_fraction),
                _num(r.resolution),
            ]
        )
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------
# Writing files atomically
# ---------------------------------------------------------------------------------------------


# write_atomic lives in vo_gym.core.io (imported above); re-exported here for the reproduction's callers.


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------

_OBSTACLE = dict(marker="s", color="k", ms=8, ls="none")
_GOAL = dict(marker="^", color="tab:green", ms=10, ls="none", mec="k")
_START = dict(marker="o", color="tab:blue", ms=8, ls="none", mec="k")


def _new_figure(key: str, dpi: int) -> Figure:
    try:
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("the figures need matplotlib: pip install 'vo-gym[plot]'") from exc
    return Figure(figsize=FIGURE_SIZES[key], dpi=dpi, layout="constrained")


def _draw_case(ax: Axes, sc: Scenario, robot: RobotConfig | None = None, *, labels: bool = True) -> None:
    """Start, goal, obstacles and (with ``robot``) the safety circle ``R_r + margin`` and the collision circle ``R_r``."""
    from matplotlib.patches import Circle

    ax.plot(*sc.start, **_START, label="start" if labels else None, zorder=5)
    ax.plot(*sc.goal, **_GOAL, label="goal" if labels else None, zorder=5)
    for i, (c, r) in enumerate(zip(sc.centers, sc.radii)):
        ax.plot(*c, **_OBSTACLE, label="obstacle" if labels and i == 0 else None, zorder=5)
        if r > 0:
            ax.add_patch(Circle(c, r, color="k", alpha=0.6))
        if robot is not None:
            ax.add_patch(
                Circle(
                    c,
                    r + robot.radius + robot.margin,
                    fill=False,
                    ec="tab:red",
                    lw=1.5,
                    label="safety circle (R + margin)" if labels and i == 0 else None,
                )
            )
            ax.add_patch(
                Circle(
                    c,
                    r + robot.radius,
                    fill=False,
                    ec="0.4",
                    ls="--",
                    lw=1,
                    label="collision circle (R)" if labels and i == 0 else None,
                )
            )
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)


def _robot_disc(ax: Axes, p: np.ndarray, robot: RobotConfig, **kw) -> None:
    from matplotlib.patches import Circle

    ax.add_patch(Circle(p, robot.radius, fill=False, **({"ec": "tab:blue", "lw": 0.8, "alpha": 0.5} | kw)))


def _save(fig: Figure, path: Path) -> Path:
    return write_atomic(path, lambda fh: fig.savefig(fh, format="png"))


def figure_a1(data: GnronLine, path: Path, dpi: int = DEFAULT_DPI) -> Path:
    """Figure A1: the potential along the GNRON line (a) without, (b) with the virtual obstacle; (c) the force."""
    fig = _new_figure("a1", dpi)
    ax_a, ax_b, ax_c = fig.subplots(1, 3)
    x, gx, ox = data.x, data.goal_x, data.obstacle_x
    ax_a.plot(x, data.potential_classic, color="tab:blue", lw=2, label="−∫F dx (force integral)")
    ax_a.plot(
        x, data.potential_analytic, color="tab:orange", ls="--", lw=1.2, label="U_att + U_rep (analytic)"
    )
    for xm in data.local_min_x:
        u = float(np.interp(xm, x, data.potential_classic))
        ax_a.plot(xm, u, "o", mfc="none", mec="tab:red", ms=12, mew=2, label=f"local minimum x = {xm:.3f} m")
    ax_a.set_ylim(0.0, 5.0)
    ax_a.set_title("(a) without virtual obstacle")
    colors = ("tab:purple", "tab:blue", "tab:cyan", "tab:olive", "tab:brown")
    for i, lam in enumerate(data.lams):
        n_min = len(data.vo_local_min_x[i])
        ax_b.plot(
            x,
            data.potential_vo[i],
            color=colors[i % len(colors)],
            lw=1.6,
            label=f"λ = {lam:g}: "
            + ("no local minimum but the goal" if n_min == 0 else f"{n_min} spurious local minima"),
        )
    ax_b.set_yscale("symlog", linthresh=0.1)
    ax_b.set_title("(b) with virtual obstacle (−∫F dx, 0 at the goal)")
    # the virtual obstacle of a robot standing at the classic local minimum
    xr = float(data.local_min_x[0]) if data.local_min_x.size else 2.5
    rho_vo = float(virtual_obstacle_distance(abs(gx - xr), abs(ox - xr)))
    xvo = xr - rho_vo * np.sign(gx - xr)
    tr = ax_b.get_xaxis_transform()
    ax_b.plot(xr, 0.06, **(_START | {"ms": 7}), transform=tr, label=f"robot at x = {xr:g}")
    ax_b.plot(
        xvo,
        0.06,
        marker="s",
        mfc="none",
        mec="k",
        ms=8,
        ls="none",
        transform=tr,
        label=f"its virtual obstacle (x = {xvo:g})",
    )
    ax_c.plot(data.xm, data.force_classic, color="k", lw=1.6, label="without virtual obstacle")
    for i, lam in enumerate(data.lams):
        ax_c.plot(data.xm, data.force_vo[i], color=colors[i % len(colors)], lw=1.2, label=f"λ = {lam:g}")
    ax_c.axhline(0.0, color="0.5", lw=0.8)
    ax_c.set_yscale("symlog", linthresh=0.1)
    ax_c.set_title("(c) force along the line, F_x")
    ax_c.set_ylabel("F_x")
    for ax in (ax_a, ax_b, ax_c):
        t = ax.get_xaxis_transform()
        ax.plot(gx, 0.02, **_GOAL, transform=t, label="goal" if ax is ax_a else None)
        ax.plot(ox, 0.02, **_OBSTACLE, transform=t, label="obstacle" if ax is ax_a else None, clip_on=False)
        ax.set_xlabel("x (m) on the line y = 0")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper left")
    ax_a.set_ylabel("potential")
    ax_b.set_ylabel("potential (symlog)")
    fig.suptitle(
        "Figure A1: one-dimensional potential field with the GNRON situation (goal (3, 0), obstacle (3.5, 0))"
    )
    return _save(fig, path)


def figure_a2(path: Path, dpi: int = DEFAULT_DPI, lams: Sequence[float] = A2_LAMBDAS) -> Path:
    """Figure A2: paths on ``paper-a2`` for several lam, and the path length against lam."""
    from vo_gym.core.algorithm2 import lambda_grid

    sc = get_scenario("paper-a2")
    robot = _robot(A2_ROBOT)
    res = rollout(sc, robot, np.asarray(lams, dtype=np.float64))
    fig = _new_figure("a2", dpi)
    ax, ax_len = fig.subplots(1, 2, width_ratios=(1.6, 1))
    cmap = __import__("matplotlib").colormaps["viridis"]
    for i, lam in enumerate(res.lam):
        p = res.path(i)
        status = f"{res.length[i]:.3f} m" if res.reached[i] else "not reached"
        ax.plot(
            p[:, 0], p[:, 1], color=cmap(i / max(1, len(res) - 1)), lw=1.6, label=f"λ = {lam:g}: {status}"
        )
    _draw_case(ax, sc)
    ax.legend(fontsize=7.5, loc="lower left", ncol=2)
    ax.set_title(f"(a) paths (point robot, step {robot.step:g} m)")
    grid = lambda_grid(0.01)[1:]
    g = rollout(sc, robot, grid, record_paths=False)
    ok = g.reached
    ax_len.plot(grid[ok], g.length[ok], color="tab:blue", lw=1.6, label="path length")
    ax_len.axhline(sc.distance, color="0.5", ls=":", label=f"straight line {sc.distance:g} m")
    if (~ok).any():
        ax_len.plot(grid[~ok], np.full((~ok).sum(), sc.distance), "x", color="tab:red", label="not reached")
    classic = rollout(sc, robot, None, record_paths=False)
    ax_len.set_title(
        "(b) path length against λ"
        + ("" if classic.reached[0] else "\n(classic APF, no VO: goal not reached)")
    )
    ax_len.set_xlabel("λ")
    ax_len.set_ylabel("path length (m)")
    ax_len.grid(alpha=0.3)
    ax_len.legend(fontsize=8)
    c = sc.centers[0]
    fig.suptitle(
        "Figure A2: the influence of the robot size factor on the path's length "
        f"(obstacle offset to ({c[0]:g}, {c[1]:g}); the paper's is on the line)"
    )
    return _save(fig, path)


def figure_a3(rows: Sequence[TableRow], path: Path, dpi: int = DEFAULT_DPI) -> Path:
    """Figure A3: the test case, with the classic APF path and our best path for robot 1."""
    sc = get_scenario("paper-a3")
    fig = _new_figure("a3", dpi)
    ax = fig.subplots()
    r0 = rows[0]
    robot = r0.robot.robot
    classic = rollout(sc, robot, None)
    p = classic.path(0)
    ax.plot(
        p[:, 0],
        p[:, 1],
        color="0.5",
        lw=1,
        ls="--",
        label=f"classic APF (no VO): {'reached' if classic.reached[0] else 'goal not reached'}, "
        f"{int(classic.steps[0])} steps",
    )
    best = rollout(sc, robot, r0.lam)
    b = best.path(0)
    ax.plot(
        b[:, 0],
        b[:, 1],
        ".-",
        color="tab:blue",
        lw=1.4,
        ms=4,
        label=f"with VO, λ = {r0.lam:g} ({r0.robot.label})",
    )
    _draw_case(ax, sc, robot)
    ax.set_xlim(-2.3, 1.3)
    ax.set_ylim(-0.9, 0.9)
    ax.legend(fontsize=7.5, loc="upper left")
    ax.set_title("Figure A3: the test case: start (−2, 0), obstacle (0, 0.1), goal (0.5, 0)")
    return _save(fig, path)


def figure_a4(path: Path, dpi: int = DEFAULT_DPI) -> Path:
    """Figure A4: diameter 0.4, step 0.1, lam 0.64: the path near the goal, the window A..B, the safety circle."""
    sc = get_scenario("paper-a3")
    robot = _robot(A4_ROBOT)
    res = rollout(sc, robot, A4_LAMBDA)
    p = res.path(0)
    safe = safe_values(p, sc.centers, sc.radii, robot)
    band = FitnessConfig().band_for(robot)
    mask = window_mask(safe, band)
    idx = np.nonzero(mask)[0]
    fig = _new_figure("a4", dpi)
    ax_full, ax = fig.subplots(1, 2, width_ratios=(1, 1.3))
    for a in (ax_full, ax):
        a.plot(p[:, 0], p[:, 1], ".-", color="tab:blue", lw=1.2, ms=5, label="path")
        a.plot(p[mask, 0], p[mask, 1], "o", color="tab:red", ms=5, label=f"window A..B (safe <= {band:g} m)")
        _draw_case(a, sc, robot, labels=a is ax)
    ax_full.set_xlim(-2.3, 1.2)
    ax_full.set_ylim(-1.0, 1.0)
    ax_full.set_title("whole path")
    a_i, b_i = int(idx[0]), int(idx[-1])
    for name, k in (("A", a_i), ("B", b_i)):
        ax.annotate(
            name,
            p[k],
            xytext=(-14, -14) if name == "A" else (8, -12),
            textcoords="offset points",
            fontsize=13,
            fontweight="bold",
            color="tab:red",
        )
        _robot_disc(ax, p[k], robot, ec="tab:red", alpha=0.6)
    lo = p[a_i:].min(axis=0) - 0.25
    hi = p[a_i:].max(axis=0) + 0.25
    ax.set_xlim(lo[0], max(hi[0], sc.goal[0] + 0.3))
    ax.set_ylim(lo[1], max(hi[1], sc.centers[0, 1] + 0.3))
    ax.legend(fontsize=7.5, loc="upper left")
    ax.set_title(f"enlarged near the goal: min safe {safe.min():+.3f} m, d = {float(res.d[0]):.3f}")
    fig.suptitle(
        f"Figure A4: λ = {A4_LAMBDA:g}, diameter {robot.diameter:g} m, step {robot.step:g} m, "
        f"margin {robot.margin:g} m (our choice; not stated in the paper)"
    )
    return _save(fig, path)


def figure_a5(path: Path, dpi: int = DEFAULT_DPI) -> Path:
    """Figure A5: lam 0.8, step 0.25: the turns between consecutive segments, near the obstacle."""
    from matplotlib.patches import Arc

    sc = get_scenario("paper-a3")
    robot = _robot(A5_ROBOT)
    res = rollout(sc, robot, A5_LAMBDA)
    p = res.path(0)
    ang = turn_angles(p)  # turn at vertex k + 1, radians in (-pi, pi]
    fig = _new_figure("a5", dpi)
    ax, ax_t = fig.subplots(1, 2, width_ratios=(1.4, 1))
    ax.plot(p[:, 0], p[:, 1], ".-", color="tab:blue", lw=1.4, ms=6, label="path")
    _draw_case(ax, sc, robot)
    seg = np.diff(p, axis=0)
    heading = np.degrees(np.arctan2(seg[:, 1], seg[:, 0]))
    kmax = int(np.argmax(np.abs(ang)))
    r_arc = 0.6 * robot.step
    for k, a in enumerate(ang):
        v = p[k + 1]
        if abs(a) < np.radians(1.0):
            continue
        # dotted continuation of the incoming segment, and the arc from it to the outgoing one
        ax.plot(
            [v[0], v[0] + r_arc * 1.3 * np.cos(np.radians(heading[k]))],
            [v[1], v[1] + r_arc * 1.3 * np.sin(np.radians(heading[k]))],
            ":",
            color="0.4",
            lw=0.9,
        )
        t1, t2 = sorted((heading[k], heading[k] + np.degrees(a)))
        ax.add_patch(Arc(v, 2 * r_arc, 2 * r_arc, theta1=t1, theta2=t2, color="tab:orange", lw=1.5))
        ax.annotate(
            f"{np.degrees(a):+.0f}°",
            v,
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=7,
            color="tab:orange",
        )
    for name, s in (("A", kmax), ("B", kmax + 1)):
        mid = 0.5 * (p[s] + p[s + 1])
        ax.annotate(name, mid, xytext=(-12, 4), textcoords="offset points", fontsize=12, fontweight="bold")
    near = p[np.hypot(*(p - sc.centers[0]).T) < 1.3]
    lo, hi = near.min(axis=0) - 0.3, near.max(axis=0) + 0.3
    ax.set_xlim(lo[0], max(hi[0], sc.goal[0] + 0.3))
    ax.set_ylim(lo[1], hi[1])
    ax.legend(fontsize=7.5, loc="upper left")
    ax.set_title(
        f"magnified near the obstacle; astep between segments A and B = {np.degrees(ang[kmax]):+.1f}°"
    )
    ks = np.arange(1, len(ang) + 1)
    ax_t.bar(ks, np.degrees(ang), color="tab:orange")
    ax_t.set_xlabel("vertex k (turn from segment k−1→k to k→k+1)")
    ax_t.set_ylabel("astep (degrees)")
    ax_t.set_title(f"turns; alphapath = Σ (astep/π)² = {float(res.alphapath[0]):.3f}")
    ax_t.grid(alpha=0.3)
    fig.suptitle(
        f"Figure A5: λ = {A5_LAMBDA:g}, step {robot.step:g} m, diameter {robot.diameter:g} m "
        "(diameter and margin our choice)"
    )
    return _save(fig, path)


def _plot_objectives(
    ax_obj: Axes, ax_f: Axes, res: RolloutResult, best: int, paper_lam: float | None
) -> None:
    ok = res.reached
    lam = res.lam
    ax_obj.plot(lam[ok], res.d[ok], color="tab:blue", lw=1.5, label="d")
    ax_obj.plot(lam[ok], res.alphapath[ok], color="tab:orange", lw=1.5, label="alphapath")
    ax_f.plot(lam[ok], res.fitness[ok], color="k", lw=1.5, label="F = alphapath + d")
    ax_f.plot(lam[best], res.fitness[best], "o", color="tab:red", label=f"our λ* = {lam[best]:g}")
    for a in (ax_obj, ax_f):
        if paper_lam is not None:
            a.axvline(paper_lam, color="tab:green", ls="--", lw=1.2, label=f"paper's λ = {paper_lam:g}")
        a.axvline(lam[best], color="tab:red", ls=":", lw=1)
        if (~ok).any():
            a.plot(
                lam[~ok], np.zeros((~ok).sum()), "x", color="tab:red", ms=4, label="goal not reached (F = ∞)"
            )
        a.set_yscale("log")
        a.set_xlabel("λ")
        a.grid(alpha=0.3)
        a.legend(fontsize=7.5)
    ax_f.set_ylabel("F (log)")
    ax_obj.set_ylabel("objective (log)")


def _plot_best(ax: Axes, row: TableRow, res: RolloutResult, best: int, sc: Scenario) -> None:
    robot = row.robot.robot
    p = res.path(best)
    ax.plot(p[:, 0], p[:, 1], ".-", color="tab:blue", lw=1.3, ms=5, label=f"λ* = {row.lam:g}")
    safe = safe_values(p, sc.centers, sc.radii, robot)
    k = int(np.argmin(safe[:-1]))
    _robot_disc(ax, p[k], robot)
    ax.plot([], [], color="tab:blue", lw=0.8, alpha=0.5, label="robot at its closest point before the goal")
    _draw_case(ax, sc, robot)
    ax.set_xlim(-2.2, 1.2)
    ax.set_ylim(-1.3, 0.8)
    e = row.entry
    ax.set_title(
        f"test case: clearance {e.min_clearance:.3f} m, entry {e.approach:.3f} m (approach)", fontsize=9
    )
    ax.legend(fontsize=6.5, loc="lower left", ncol=2)


def figure_a6(rows: Sequence[TableRow], path: Path, dpi: int = DEFAULT_DPI) -> Path:
    """Figure A6: for the two published robots, d and alphapath, F against lam, and the best paths (3 x 2)."""
    from vo_gym.core.algorithm2 import lambda_grid

    sc = get_scenario("paper-a3")
    fig = _new_figure("a6", dpi)
    axes = fig.subplots(3, 2)
    tags = "abcdef"
    for col, row in enumerate(rows[:2]):
        grid = lambda_grid(row.resolution)
        res = rollout(sc, row.robot.robot, grid)
        best = res.best()
        _plot_objectives(axes[0, col], axes[1, col], res, best, row.robot.paper_lam)
        _plot_best(axes[2, col], row, res, best, sc)
        pr = row.robot
        axes[0, col].set_title(
            f"({tags[col]}) objectives: diameter {pr.diameter:g} m, margin {pr.margin:g} m, "
            f"step {pr.step:g} m",
            fontsize=9,
        )
        axes[1, col].set_title(f"({tags[2 + col]}) fitness", fontsize=9)
        axes[2, col].set_title(f"({tags[4 + col]}) " + axes[2, col].get_title(), fontsize=9)
    fig.suptitle("Figure A6: objectives (top), fitness (middle) and test-case paths (bottom)")
    return _save(fig, path)


def figure_a7(rows: Sequence[TableRow], path: Path, dpi: int = DEFAULT_DPI) -> Path:
    """Figure A7: diameter 0.7, step 0.35, margin 0.245: F against lam and the best path."""
    from vo_gym.core.algorithm2 import lambda_grid

    sc = get_scenario("paper-a3")
    row = rows[2]
    grid = lambda_grid(row.resolution)
    res = rollout(sc, row.robot.robot, grid)
    best = res.best()
    fig = _new_figure("a7", dpi)
    ax_f, ax_p = fig.subplots(1, 2)
    ok = res.reached
    ax_f.plot(grid[ok], res.fitness[ok], color="k", lw=1.5, label="F")
    ax_f.plot(grid[best], res.fitness[best], "o", color="tab:red", label=f"our λ* = {grid[best]:g}")
    ax_f.set_yscale("log")
    ax_f.set_xlabel("λ")
    ax_f.set_ylabel("F (log)")
    ax_f.grid(alpha=0.3)
    ax_f.legend(fontsize=8)
    ax_f.set_title("fitness against λ (the paper's value is withheld from our copy)", fontsize=9)
    _plot_best(ax_p, row, res, best, sc)
    fig.suptitle(
        "Figure A7: test case with a safety margin of 0.7 · radius (diameter 0.7 m, step 0.35 m, "
        "margin 0.245 m)"
    )
    return _save(fig, path)


#: The figure files written by :func:`reproduce`, in order.
FIGURES: tuple[str, ...] = tuple(f"{k}.png" for k in FIGURE_SIZES)


# ---------------------------------------------------------------------------------------------
# Everything
# ---------------------------------------------------------------------------------------------


@dataclass
class Reproduction:
    """What :func:`reproduce` computed and wrote.

    Attributes:
        out: the output directory; files: every file written.
        table: the rows of the table; readings: the alternative readings' optima (evidence only).
        gnron: the data of Figure A1.
    """

    out: Path
    table: list[TableRow]
    readings: list[ReadingRow]
    gnron: GnronLine | None
    files: list[Path] = field(default_factory=list)


def _prepare_out(out: str | Path) -> Path:
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ValueError(
            f"--out must be a directory (existing or new), got {str(p)!r}, which is an existing file"
        )
    try:
        p.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as exc:
        raise ValueError(f"--out must be a directory, got {str(p)!r}: a part of that path is a file") from exc
    except PermissionError as exc:
        raise ValueError(f"--out {str(p)!r}: cannot create the directory (permission denied)") from exc
    if not os.access(p, os.W_OK):
        raise ValueError(f"--out {str(p)!r}: the directory is not writable")
    return p


def reproduce(
    out: str | Path,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    readings_resolution: float = READINGS_RESOLUTION,
    dpi: int = DEFAULT_DPI,
    figures: bool = True,
    readings: bool = True,
    log: Callable[[str], None] | None = None,
) -> Reproduction:
    """Compute the reproduction and write it into ``out``.

    Writes ``table.md``, ``table.csv``, (with ``readings``) ``readings.md`` and ``readings.csv``, and
    (with ``figures``) ``a1.png`` ... ``a7.png``; each file atomically.

    Args:
        out: the output directory (created if missing; an existing file is refused).
        resolution: Algorithm 2's grid resolution for the table and Figures A6, A7 (> 0, <= 1).
        readings_resolution: the grid resolution of the alternative readings.
        dpi: dots per inch of the figures (between 30 and 600).
        figures, readings: whether to draw the figures and compute the alternative readings.
        log: called with one line per file written.
    """
    res = check_real("resolution", resolution, positive=True)
    if res > 0.5:
        raise ValueError(f"resolution must be in (0, 0.5], got {resolution!r}")
    rres = check_real("readings_resolution", readings_resolution, positive=True)
    if rres > 0.5:
        raise ValueError(f"readings_resolution must be in (0, 0.5], got {readings_resolution!r}")
    d = check_real("dpi", dpi, positive=True, integer=True)
    if not 30 <= d <= 600:
        raise ValueError(f"dpi must be between 30 and 600, got {dpi!r}")
    dpi = int(d)
    outdir = _prepare_out(out)
    say = log or (lambda _line: None)
    table = reproduce_table(res)
    rep = Reproduction(out=outdir, table=table, readings=[], gnron=None)

    def put(name: str, content: str) -> None:
        rep.files.append(write_atomic(outdir / name, content))
        say(f"wrote {outdir / name}")

    put("table.md", table_markdown(table))
    put("table.csv", table_csv(table))
    if readings:
        rep.readings = alternative_optima(rres)
        put("readings.md", readings_markdown(rep.readings))
        put("readings.csv", readings_csv(rep.readings))
    if figures:
        rep.gnron = gnron_line()
        makers: dict[str, Callable[[Path], Path]] = {
            "a1": lambda p: figure_a1(rep.gnron, p, dpi),
            "a2": lambda p: figure_a2(p, dpi),
            "a3": lambda p: figure_a3(table, p, dpi),
            "a4": lambda p: figure_a4(p, dpi),
            "a5": lambda p: figure_a5(p, dpi),
            "a6": lambda p: figure_a6(table, p, dpi),
            "a7": lambda p: figure_a7(table, p, dpi),
        }
        for key, make in makers.items():
            rep.files.append(make(outdir / f"{key}.png"))
            say(f"wrote {outdir / f'{key}.png'}")
    return rep
