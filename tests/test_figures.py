"""What the figures show, read from the drawn matplotlib figure (issue 17): the NSGA-II front's log axes
have labels that do not run into each other, the evaluation's F notes lie outside the arena (never on an
obstacle), and the quick-start figure's path panel has axis labels and a legend for its markers and
circles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from vo_gym.app.cli import main

pytestmark = pytest.mark.extra("plot")

A3 = ["--diameter", "0.3", "--margin", "0.113", "--step", "0.1"]


def _capture(monkeypatch, module) -> list:
    """``(figure, renderer)`` of each figure ``module`` saves (drawn, so that every text has its place),
    saved as before."""
    figures = []
    save = module.save_figure

    def keep(fig, path, **kwargs):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        canvas = FigureCanvasAgg(fig)
        canvas.draw()  # places every text
        figures.append((fig, canvas.get_renderer()))
        return save(fig, path, **kwargs)

    monkeypatch.setattr(module, "save_figure", keep)
    return figures


def _shown_tick_labels(ax, which: str) -> list:
    axis = ax.xaxis if which == "x" else ax.yaxis
    lo, hi = sorted(axis.get_view_interval())
    out = []
    for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
        label = tick.label1
        if label.get_visible() and label.get_text() and lo <= tick.get_loc() <= hi:
            out.append(label)
    return out


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_the_pareto_fronts_log_axes_have_labels_that_do_not_overlap(tmp_path, monkeypatch, capsys):
    pytest.importorskip("pymoo")
    from vo_gym.agents.tuning import plots

    figures = _capture(monkeypatch, plots)
    assert main(["tune", *A3, "--method", "nsga2", "--plot", str(tmp_path / "front.png")]) == 0
    ((fig, renderer),) = figures
    by_label = {ax.get_xlabel(): ax for ax in fig.axes}
    front, values = by_label["alphapath (3.7)"], by_label["lam (front points)"]
    assert front.get_xscale() == front.get_yscale() == values.get_yscale() == "log"
    for ax, which in ((front, "x"), (front, "y"), (values, "y")):
        labels = _shown_tick_labels(ax, which)
        assert len(labels) >= 2, (which, [t.get_text() for t in labels])
        boxes = [t.get_window_extent(renderer) for t in labels]
        for (i, a), (j, b) in itertools.combinations(enumerate(boxes), 2):
            assert not _overlaps(a, b), f"{labels[i].get_text()!r} overlaps {labels[j].get_text()!r}"


def test_the_evaluations_notes_lie_outside_the_arena(tmp_path, monkeypatch):
    pytest.importorskip("gymnasium")
    from vo_gym.agents.rl import episodes
    from vo_gym.agents.rl.policies import ClassicAPFPolicy, StaticLambdaPolicy

    figures = _capture(monkeypatch, episodes)
    policies = [StaticLambdaPolicy(name="static λ = 0.24", lam=0.24), ClassicAPFPolicy(name="plain APF")]
    seeds = [1000004, 1000049]  # scenes with obstacles in the corner where the notes used to be
    eps = episodes.evaluate_policies(policies, {"scenario": "random", "max_steps": 120}, seeds)
    episodes.plot_paths(eps, seeds, tmp_path / "paths.png")
    ((fig, renderer),) = figures
    for ax in fig.axes:
        arena = ax.get_window_extent(renderer)
        notes = [t for t in ax.texts if t.get_text().startswith(("F = ", "collided", "no goal"))]
        assert len(notes) == len(policies)
        for t in notes:
            assert not _overlaps(t.get_window_extent(renderer), arena), t.get_text()
        # nor on each other
        for a, b in itertools.combinations(notes, 2):
            assert not _overlaps(a.get_window_extent(renderer), b.get_window_extent(renderer))


def test_the_quick_start_figures_path_panel_has_axis_labels_and_a_legend_of_its_marks(tmp_path, monkeypatch):
    from vo_gym.sim import plotting

    figures = _capture(monkeypatch, plotting)
    assert main(["tune", *A3, "--plot", str(tmp_path / "tune-paper-a3.png")]) == 0
    ((fig, _),) = figures
    ax = fig.axes[2]
    assert ax.get_title() == "best path"
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == [
        "path, lambda = 0.46",
        "start",
        "goal",
        "point obstacle",  # paper-a3's obstacle is a point: a black square
        "margin: safe = 0 (r + R + margin)",  # the solid red circle
        "contact: r + R (collision)",  # the dotted one
    ]
    # the legend's marks are those drawn: a black square, a solid and a dotted red line
    handles = {t.get_text(): h for t, h in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)}
    assert handles["point obstacle"].get_marker() == "s"
    assert handles["margin: safe = 0 (r + R + margin)"].get_linestyle() == "-"
    assert handles["contact: r + R (collision)"].get_linestyle() == ":"
    circles = [p for p in ax.patches if p.get_edgecolor()[:3] == (1.0, 0.0, 0.0)]
    assert sorted(np.round([c.radius for c in circles], 6)) == [0.15, 0.263]
