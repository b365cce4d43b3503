"""Figures with matplotlib (the ``plot`` extra), imported lazily so the core does not need it."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vo_gym.core.io import write_atomic

if TYPE_CHECKING:  # pragma: no cover
    from vo_gym.core.planner import RolloutResult

__all__ = [
    "require_matplotlib",
    "save_figure",
    "draw_scenario",
    "scenario_legend",
    "log_axis",
    "plot_tuning",
]


def require_matplotlib():
    """Import matplotlib with a headless backend, or raise a clear error naming the extra."""
    try:
        import matplotlib

        if not os.environ.get("DISPLAY") and "MPLBACKEND" not in os.environ:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ValueError("plotting needs matplotlib: pip install 'vo-gym[plot]'") from exc
    return plt


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` atomically (a temporary file in the same folder, then a rename)."""
    p = Path(path)
    if p.suffix.lower() not in (".png", ".pdf", ".svg", ".jpg", ".jpeg"):
        raise ValueError(f"plot path must end in .png, .pdf, .svg or .jpg, got {str(p)!r}")
    if p.exists() and p.is_dir():
        raise ValueError(f"plot path {str(p)!r} is a directory, expected a file name")
    write_atomic(
        p,
        lambda fh: fig.savefig(
            fh, format=p.suffix.lower().lstrip(".").replace("jpg", "jpeg"), dpi=dpi, bbox_inches="tight"
        ),
    )
    return p


def draw_scenario(ax, scenario, robot=None, *, safety: bool = True) -> None:
    """Draw start, goal and obstacles (points as squares, circles as discs) and, given a robot,
    each obstacle's safety circle of radius ``r_i + R_r + margin``."""
    import matplotlib.patches as mpatches

    for c, r in zip(scenario.centers, scenario.radii):
        if r > 0:
            ax.add_patch(mpatches.Circle(c, r, color="0.35", zorder=2))
        else:
            ax.plot(*c, "s", color="k", ms=7, zorder=3)
        if robot is not None and safety:
            ax.add_patch(
                mpatches.Circle(c, r + robot.radius + robot.margin, fill=False, ec="red", lw=1.2, zorder=2)
            )
            ax.add_patch(mpatches.Circle(c, r + robot.radius, fill=False, ec="red", ls=":", lw=0.8, zorder=2))
    ax.plot(*scenario.start, "o", color="tab:blue", ms=8, zorder=4, label="start")
    ax.plot(*scenario.goal, "^", color="tab:green", ms=9, zorder=4, label="goal")
    ax.set_aspect("equal", adjustable="datalim")


def scenario_legend(scenario, robot=None, *, safety: bool = True) -> list:
    """Legend handles for what :func:`draw_scenario` drew: start, goal, the obstacles (discs; points as
    squares) and, given a robot, the safety circle (``r_i + R_r + margin``) and the contact circle
    (``r_i + R_r``: the robot's centre inside it is a collision)."""
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], marker="o", ls="", color="tab:blue", ms=8, label="start"),
        Line2D([], [], marker="^", ls="", color="tab:green", ms=9, label="goal"),
    ]
    radii = np.asarray(scenario.radii)
    if (radii > 0).any():
        handles.append(Line2D([], [], marker="o", ls="", color="0.35", ms=9, label="obstacle"))
    if (radii == 0).any():
        handles.append(Line2D([], [], marker="s", ls="", color="k", ms=7, label="point obstacle"))
    if robot is not None and safety and len(radii):
        handles.append(Line2D([], [], color="red", lw=1.2, label="margin: safe = 0 (r + R + margin)"))
        handles.append(Line2D([], [], color="red", ls=":", lw=0.8, label="contact: r + R (collision)"))
    return handles


def log_axis(ax, which: str = "x") -> None:
    """A log scale whose tick labels cannot run into each other: labels at the powers of ten only, or, on
    an axis spanning less than two of them, at 1, 2 and 5 times them (matplotlib's default labels every
    minor tick of a short log axis, and they overlap)."""
    from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullFormatter

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    lo, hi = ax.get_xlim() if which == "x" else ax.get_ylim()
    short = lo > 0 and hi / lo < 100
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0) if short else (1.0,)))
    axis.set_major_formatter(LogFormatterSciNotation(labelOnlyBase=False))
    axis.set_minor_locator(LogLocator(base=10, subs=np.arange(2, 10) * 1.0))
    axis.set_minor_formatter(NullFormatter())


def plot_tuning(result: RolloutResult, best: int, path: str | Path, *, title: str = "") -> Path:
    """A figure like the paper's Figure A6: ``d`` and ``alphapath`` against lam, ``F`` against lam,
    and the best path with the obstacle and its safety circle."""
    plt = require_matplotlib()
    lam = result.lam
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    ax.plot(lam, result.d, label="d (3.6)")
    ax.plot(lam, result.alphapath, label="alphapath (3.7)")
    ax.set_xlabel("lambda")
    ax.set_ylabel("objective")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("objectives")
    ax = axes[1]
    finite = np.isfinite(result.fitness)
    ax.plot(lam[finite], result.fitness[finite], color="k")
    ax.axvline(lam[best], color="tab:red", ls="--", lw=1)
    ax.plot(lam[best], result.fitness[best], "o", color="tab:red", label=f"lambda* = {lam[best]:g}")
    ax.set_yscale("log")
    ax.set_xlabel("lambda")
    ax.set_ylabel("F (3.8)")
    ax.legend()
    ax.set_title("fitness")
    ax = axes[2]
    draw_scenario(ax, result.scenario, result.robot)
    pts = result.path(best)
    (line,) = ax.plot(
        pts[:, 0], pts[:, 1], ".-", color="tab:blue", ms=3, lw=1, label=f"path, lambda = {lam[best]:g}"
    )
    ax.legend(handles=[line, *scenario_legend(result.scenario, result.robot)], loc="best", fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("best path")
    r = result.robot
    fig.suptitle(
        title or f"{result.scenario.name}: diameter {r.diameter} m, margin {r.margin} m, step {r.step} m"
    )
    out = save_figure(fig, path)
    plt.close(fig)
    return out
