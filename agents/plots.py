"""Figures of the tuners (matplotlib, the ``plot`` extra): a tuning history and convergence curves.

The Pareto figure lives with NSGA-II in :mod:`vo_gym.agents.pareto`, the lam table's heatmap with the table
in :mod:`vo_gym.agents.table`; the paper's Figure A6 (the grid) in :func:`vo_gym.sim.plotting.plot_tuning`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from vo_gym.agents.base import TuneResult

from vo_gym.sim.plotting import require_matplotlib, save_figure

__all__ = ["plot_history", "plot_convergence"]


def plot_history(result: TuneResult, path: str | Path, *, title: str = "") -> Path:
    """Every evaluation's lam against its score (coloured by order, the best marked), and the best
    score so far against the number of evaluations."""
    plt = require_matplotlib()
    h = result.history
    lam = np.array([t.params["lam"] for t in h])
    score = result.scores()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    ax = axes[0]
    sc = ax.scatter(lam, score, c=np.arange(len(h)), cmap="viridis", s=12)
    fig.colorbar(sc, ax=ax, label="evaluation")
    b = result.best
    ax.plot(
        b.params["lam"],
        b.score,
        "*",
        color="red",
        ms=14,
        label=f"best: lam={b.params['lam']:.4f}, F={b.score:.5g}",
    )
    ax.set_yscale("log")
    ax.set_xlabel("lam")
    ax.set_ylabel("F (score)")
    ax.legend(fontsize=8)
    others = [k for k in b.params if k != "lam"]
    extra = ", ".join(f"{k}={b.params[k]:.4g}" for k in others)
    ax.set_title(
        title or f"{result.method} on {result.objective.scenario_label}" + (f" ({extra})" if extra else "")
    )
    ax = axes[1]
    ax.plot(np.arange(1, len(h) + 1), result.best_so_far(), "-", color="tab:blue")
    ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best F so far")
    fig.tight_layout()
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def plot_convergence(
    curves: Mapping[str, Mapping[str, Sequence[np.ndarray]]],
    references: Mapping[str, float],
    path: str | Path,
    *,
    title: str = "",
    floor: float = 1e-4,
) -> Path:
    """Convergence of several tuners on several problems.

    Args:
        curves: ``{problem: {tuner: [best-so-far F per evaluation, one array per seed]}}``.
        references: ``{problem: F of the dense grid}``.
        path: the figure file.
        floor: the relative gap ``F / F_ref - 1`` is drawn on a log scale, clipped below at ``floor``
            (a tuner may end below the grid's F: its continuous lam can beat the grid's points).

    One panel per problem: the median over seeds of the gap, with the band from the smallest to the
    largest seed's (the grid, deterministic, as a black dashed line); the dotted line is the 1 % target.
    """
    plt = require_matplotlib()
    problems = list(curves)
    n = len(problems)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), squeeze=False)
    palette = [
        "tab:blue",
        "tab:orange",
        "tab:green",
        "tab:red",
        "tab:purple",
        "tab:cyan",
        "tab:pink",
        "tab:olive",
    ]
    seen: list[str] = []
    for p in problems:
        seen += [t for t in curves[p] if t not in seen]
    tuners = seen
    others = [t for t in tuners if t != "grid"]
    for k, prob in enumerate(problems):
        ax = axes[k // cols][k % cols]
        ref = references[prob]
        for tuner in tuners:
            runs = curves[prob].get(tuner)
            if not runs:
                continue
            L = max(len(r) for r in runs)
            M = np.full((len(runs), L), np.nan)
            for i, r in enumerate(runs):
                r = np.asarray(r, dtype=np.float64)
                M[i, : len(r)] = r
                M[i, len(r) :] = r[-1] if len(r) else np.nan  # a finished run stays at its best
            gap = np.maximum(M / ref - 1.0, floor) if ref > 0 else np.maximum(M - ref, floor)
            x = np.arange(1, L + 1)
            if tuner == "grid":  # deterministic: one black dashed line
                ax.plot(x, np.nanmedian(gap, axis=0), "--", color="k", lw=1, label=tuner)
                continue
            c = palette[others.index(tuner) % len(palette)]
            ax.plot(x, np.nanmedian(gap, axis=0), color=c, label=tuner)
            ax.fill_between(x, np.nanmin(gap, axis=0), np.nanmax(gap, axis=0), color=c, alpha=0.12)
        ax.axhline(0.01, color="k", ls=":", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(prob, fontsize=9)
        ax.set_xlabel("evaluations")
        ax.set_ylabel("best F / F_grid - 1")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    axes[0][0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)
