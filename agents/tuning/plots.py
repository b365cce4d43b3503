"""Figures of the tuners (matplotlib, the ``plot`` extra, imported on the first figure).

- :func:`plot_history`: a tuning history (every evaluation's lam and score, the best so far);
- :func:`plot_convergence`: the tuner benchmark's curves (:mod:`vo_gym.agents.tuning.benchmark`);
- :func:`plot_pareto`: NSGA-II's front (:mod:`vo_gym.agents.tuning.nsga2`);
- :func:`plot_heatmap`: the lam table (:mod:`vo_gym.agents.tuning.table`).

The paper's Figure A6 (the grid) is :func:`vo_gym.sim.plotting.plot_tuning`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.tuning.base import TuneResult
from vo_gym.agents.tuning.nsga2 import pareto_front
from vo_gym.sim.plotting import log_axis, require_matplotlib, save_figure

__all__ = ["plot_history", "plot_convergence", "plot_pareto", "plot_heatmap"]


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


def plot_pareto(result: TuneResult, path: str | Path, *, title: str = "") -> Path:
    """The front in the (alphapath, d) plane with the weighted optimum and its iso-F line, and the
    front's lam against F, alphapath and d."""
    plt = require_matplotlib()
    h = result.history
    front = np.asarray(result.extra.get("front") or pareto_front(result), dtype=int)
    ok = np.array([t.success == 1.0 for t in h])
    a = np.array([t.alphapath for t in h])
    d = np.array([t.d for t in h])
    lam = np.array([t.params["lam"] for t in h])
    b = result.best
    fc = result.objective.fitness
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    ax = axes[0]
    ax.scatter(a[ok], d[ok], s=8, c="0.75", label="evaluations")
    if front.size:
        sc = ax.scatter(
            a[front], d[front], s=22, c=lam[front], cmap="viridis", zorder=3, label="Pareto front"
        )
        ax.plot(a[front], d[front], "-", color="tab:blue", lw=0.8, zorder=2)
        fig.colorbar(sc, ax=ax, label="lam")
    if b.success == 1.0:
        ax.plot(
            b.alphapath,
            b.d,
            "*",
            color="red",
            ms=15,
            zorder=4,
            label=(
                f"weighted optimum (w1={fc.w1:g}, w2={fc.w2:g}): lam={b.params['lam']:.3f}, F={b.score:.4g}"
            ),
        )
        if fc.w2 > 0:
            xs = (
                np.geomspace(max(a[ok].min(), 1e-6), a[ok].max(), 200)
                if ok.any()
                else np.array([b.alphapath])
            )
            ys = (b.score - fc.w1 * xs) / fc.w2
            keep = ys > 0
            ax.plot(xs[keep], ys[keep], "--", color="red", lw=0.8, label="w1 alphapath + w2 d = F*")
    log_axis(ax, "x")
    log_axis(ax, "y")
    ax.set_xlabel("alphapath (3.7)")
    ax.set_ylabel("d (3.6)")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or f"NSGA-II on {result.objective.scenario_label}")
    ax = axes[1]
    if front.size:
        order = front[np.argsort(lam[front])]
        ax.plot(lam[order], a[order], ".-", label="alphapath")
        ax.plot(lam[order], d[order], ".-", label="d")
        ax.plot(lam[order], fc.w1 * a[order] + fc.w2 * d[order], ".-", label="F")
        ax.axvline(b.params["lam"], color="red", ls="--", lw=0.8)
        log_axis(ax, "y")
    ax.set_xlabel("lam (front points)")
    ax.set_ylabel("value")
    ax.legend(fontsize=8)
    fig.tight_layout()
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def plot_heatmap(rows: Iterable[dict[str, Any]], path: str | Path, *, title: str = "lam*") -> Path:
    """lam* as colour over (margin, diameter), one panel per step; each cell prints lam* and F*.

    Cells whose step exceeds the radius are marked with a hatch; missing combinations stay blank.
    """
    plt = require_matplotlib()
    rows = list(rows)
    ds = sorted({r["diameter"] for r in rows})
    ms = sorted({r["margin"] for r in rows})
    ss = sorted({r["step"] for r in rows})
    cols = min(3, len(ss))
    nrows = int(math.ceil(len(ss) / cols))
    fig, axes = plt.subplots(
        nrows,
        cols,
        figsize=(1.2 + 0.9 * len(ms) * cols + 1.5, 0.7 + 0.7 * len(ds) * nrows + 0.8),
        squeeze=False,
    )
    lam = [r["lambda"] for r in rows]
    vmin, vmax = (min(lam), max(lam)) if lam else (0.0, 1.0)
    if vmax <= vmin:
        vmax = vmin + 1e-9
    im = None
    for k, s in enumerate(ss):
        ax = axes[k // cols][k % cols]
        Z = np.full((len(ds), len(ms)), np.nan)
        for r in rows:
            if r["step"] == s:
                i, j = ds.index(r["diameter"]), ms.index(r["margin"])
                Z[i, j] = r["lambda"]
                txt = (
                    f"{r['lambda']:.3f}\nF {r['fitness']:.3g}"
                    if r["fitness"] is not None
                    else f"{r['lambda']:.3f}"
                )
                bright = (r["lambda"] - vmin) / (vmax - vmin) > 0.6
                ax.text(j, i, txt, ha="center", va="center", fontsize=7, color="k" if bright else "w")
                if not r["step_le_radius"]:
                    ax.add_patch(
                        plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", ec="0.8", lw=0)
                    )
        im = ax.imshow(Z, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
        ax.set_xticks(range(len(ms)), [f"{m:g}" for m in ms], fontsize=8)
        ax.set_yticks(range(len(ds)), [f"{d:g}" for d in ds], fontsize=8)
        ax.set_xlabel("margin (m)")
        if k % cols == 0:
            ax.set_ylabel("diameter (m)")
        ax.set_title(f"step {s:g} m", fontsize=9)
    for k in range(len(ss), nrows * cols):
        axes[k // cols][k % cols].axis("off")
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), label="lam*")
    fig.suptitle(title + "  (hatched: step > radius)", fontsize=10)
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)
