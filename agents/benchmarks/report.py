"""The BARN benchmark's table (text and Markdown, from the results of
:func:`vo_gym.agents.benchmarks.barn.barn_benchmark` or their JSON file) and its figure of paths.

Every table states the robot, its speed (the step over the control period) and the protocol, so that
no number stands without the settings it was measured with.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.benchmarks.barn import BarnRun
from vo_gym.sim.plotting import require_matplotlib, save_figure

__all__ = [
    "settings_line",
    "table_rows",
    "table_text",
    "table_markdown",
    "drive_settings_line",
    "drive_table_rows",
    "drive_table_markdown",
    "disagreements",
    "disagreements_markdown",
    "disagreement_pairs",
    "results_markdown",
    "plot_disagreements",
    "headroom_markdown",
    "failures_markdown",
    "plot_paths",
]

_HEAD = (
    "controller",
    "mode",
    "success",
    "collision",
    "timeout",
    "mean time s",
    "mean score",
    "length / L_opt",
    "clearance m",
    "F",
)


#: The columns of the differential-drive robot's table: the holonomic table's and the compute times.
_DRIVE_HEAD = _HEAD + ("µs/decision", "µs/step")


def _settings(
    results: dict[str, Any], protocol: dict[str, Any], robot: str, timing: str = "", notes: str = ""
) -> str:
    """The sentence above a table: its worlds, the ``robot`` clause, the protocol's success (``timing``
    after its time limit), ``L_opt``, the columns' ``notes`` and the intervals."""
    n = len(results["controllers"][0]["worlds"]) if results["controllers"] else 0
    return (
        f"{n} worlds ({results['scenarios']}); {robot}; success within {protocol['success_radius']:g} m "
        f"of the goal before {protocol['time_limit']:g} s{timing} without a contact; "
        f"L_opt: {results['L_opt']}; {notes}[95 % intervals: Wilson for rates, bootstrap for means]"
    )


def settings_line(results: dict[str, Any]) -> str:
    """One sentence with the robot, speed and protocol of ``results``."""
    r, p = results["robot"], results["protocol"]
    robot = (
        f"the robot a disc of {r['diameter']:g} m (BARN's Jackal: its body's width), margin "
        f"{r['margin']:g} m, a constant step of {r['step']:g} m per {p['period']:g} s "
        f"({results['speed_m_per_s']:g} m/s), holonomic and kinematic"
    )
    return _settings(results, p, robot)


def drive_settings_line(results: dict[str, Any]) -> str:
    """One sentence with the differential-drive robot, its limits and protocol of ``results``."""
    r, p = results["diff_drive"]["robot"], results["diff_drive"]["protocol"]
    robot = (
        f"the differential-drive robot (BARN's Jackal) a disc of {r['diameter']:g} m, margin "
        f"{r['margin']:g} m, at most {r['max_speed']:g} m/s and {r['max_turn_rate']:g} rad/s, accelerations "
        f"{r['accel']:g} m/s^2 and {r['turn_accel']:g} rad/s^2, one command per {p['period']:g} s "
        f"({1 / p['period']:g} Hz)"
    )
    notes = (
        "µs/decision: the controller's compute time per robot per period, µs/step: the whole batched "
        "rollout's; "
    )
    return _settings(results, p, robot, f" (periods x {p['period']:g} s)", notes)


def _robot_rows(results: dict[str, Any], robot: str) -> list[dict[str, Any]]:
    return [c for c in results["controllers"] if c.get("robot", "holonomic") == robot]


def _num(x: Any, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def _with_ci(x: Any, ci: Sequence[float] | None, fmt: str) -> str:
    if x is None:
        return "-"
    return f"{x:{fmt}}" + (f" [{ci[0]:{fmt}}, {ci[1]:{fmt}}]" if ci else "")


def _cells(c: dict[str, Any]) -> list[str]:
    ci = c.get("ci", {})
    return [
        c["name"],
        c["mode"],
        _with_ci(c["success"], ci.get("success"), ".2f"),
        _with_ci(c["collision"], ci.get("collision"), ".2f"),
        _with_ci(c["timeout"], ci.get("timeout"), ".2f"),
        _with_ci(c["mean_time"], ci.get("mean_time"), ".1f"),
        _with_ci(c["mean_score"], ci.get("mean_score"), ".3f"),
        _num(c.get("length_ratio"), ".3f"),
        _num(c.get("min_clearance"), ".3f"),
        _num(c.get("F"), ".4f"),
    ]


def drive_table_rows(results: dict[str, Any]) -> list[list[str]]:
    """The cells of the differential-drive robot's table (:data:`_DRIVE_HEAD`), one list per controller."""
    return [
        _cells(c) + [_num(c.get("decision_us"), ".0f"), _num(c.get("step_us"), ".0f")]
        for c in _robot_rows(results, "diff-drive")
    ]


def table_rows(results: dict[str, Any]) -> list[list[str]]:
    """The table's cells, one list per controller of the holonomic robot (and BARN's DWA when the results
    hold it)."""
    rows = [_cells(c) for c in _robot_rows(results, "holonomic")]
    ref = results.get("reference")
    if ref:
        for label, d in (("BARN DWA, its log", ref), ("BARN DWA, published", ref["published"])):
            rows.append(
                [label, "Gazebo", f"{d['success']:.3f}", f"{d['collision']:.3f}", f"{d['timeout']:.3f}",
                 f"{d['mean_time']:.2f}", f"{d['mean_score']:.4f}", "-", "-", "-"]
            )  # fmt: skip
    return rows


def _aligned(head: Sequence[str], body: list[list[str]]) -> list[str]:
    rows = [list(head)] + body
    widths = [max(len(r[k]) for r in rows) for k in range(len(head))]
    return [
        "  ".join(cell.ljust(w) if k < 2 else cell.rjust(w) for k, (cell, w) in enumerate(zip(r, widths)))
        for r in rows
    ]


def table_text(results: dict[str, Any]) -> str:
    """The table as aligned text, headed by :func:`settings_line` (and the diff-drive robot's table, headed
    by :func:`drive_settings_line`, when the results hold it)."""
    lines = [settings_line(results)] + _aligned(_HEAD, table_rows(results))
    if "diff_drive" in results:
        lines += ["", drive_settings_line(results)] + _aligned(_DRIVE_HEAD, drive_table_rows(results))
    return "\n".join(lines)


def table_markdown(results: dict[str, Any]) -> str:
    """The table in Markdown, with :func:`settings_line` above it (the holonomic robot's rows)."""
    lines = [settings_line(results), "", "| " + " | ".join(_HEAD) + " |", "|" + "---|" * len(_HEAD)]
    lines += ["| " + " | ".join(r) + " |" for r in table_rows(results)]
    return "\n".join(lines)


def drive_table_markdown(results: dict[str, Any]) -> str:
    """The differential-drive robot's table in Markdown, with :func:`drive_settings_line` above it."""
    lines = [drive_settings_line(results), "", "| " + " | ".join(_DRIVE_HEAD) + " |",
             "|" + "---|" * len(_DRIVE_HEAD)]  # fmt: skip
    lines += ["| " + " | ".join(r) + " |" for r in drive_table_rows(results)]
    return "\n".join(lines)


def headroom_markdown(results: dict[str, Any]) -> str:
    """The headroom of an adaptive lam (:func:`vo_gym.agents.benchmarks.barn.lambda_headroom`) in Markdown."""
    lines = [
        "| mode | which lam | lam | success | mean score | F of that lam | per-world best F (same worlds) |",
        "|---|---|---|---|---|---|---|",
    ]
    for h in results.get("headroom", []):
        pw = h["per_world"]
        g = h.get("gains", {})
        mode = h["mode"] + (f", lookahead {h['lookahead']:.3g} m" if h.get("lookahead") else "")
        mode += f", eta {g['eta']:.3g}, rho0 {g['rho0']:.3g} m" if g else ""
        lines.append(
            f"| {mode} | best per world | per world | {pw['success']:.2f} | {pw['mean_score']:.4f} | - | - |"
        )
        for key, label in (
            ("single_by_success", "best single, by success"),
            ("single_by_score", "best single, by score"),
            ("single_by_F", "best single, by mean penalised F"),
            ("tuned", "tuned on other worlds"),
        ):
            if key in h:
                s = h[key]
                lines.append(
                    f"| {mode} | {label} | {s['lam']:.2f} | {s['success']:.2f} | {s['mean_score']:.4f} | "
                    f"{_num(s['F_single'], '.4f')} | {_num(s['F_per_world'], '.4f')} |"
                )
    return "\n".join(lines)


def _names(worlds: list[str], most: int = 6) -> str:
    if not worlds:
        return "-"
    shown = ", ".join(worlds[:most])
    return f"{len(worlds)}: {shown}" + (", ..." if len(worlds) > most else "")


def failures_markdown(results: dict[str, Any]) -> str:
    """Where each controller fails: the worlds it collided in and timed out in and, when the results hold
    BARN's DWA log, DWA's success rate on the worlds this controller fails and on those it does not."""
    ref = results.get("reference")
    dwa = {w["world"]: w["success"] for w in ref["worlds"]} if ref else {}
    head = ["controller", "mode", "collided", "timed out"]
    if dwa:
        head += ["DWA's success where it fails", "where it succeeds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in results["controllers"]:
        by = {o: [w["world"] for w in c["worlds"] if w["outcome"] == o] for o in ("collided", "timeout")}
        name = c["name"] + (" (diff-drive)" if c.get("robot") == "diff-drive" else "")
        cells = [name, c["mode"], _names(by["collided"]), _names(by["timeout"])]
        if dwa:
            failed = set(by["collided"]) | set(by["timeout"])
            bad = [dwa[w["world"]] for w in c["worlds"] if w["world"] in failed and w["world"] in dwa]
            good = [dwa[w["world"]] for w in c["worlds"] if w["world"] not in failed and w["world"] in dwa]
            cells += [
                _num(float(np.mean(bad)) if bad else None, ".2f"),
                _num(float(np.mean(good)) if good else None, ".2f"),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def disagreements(results: dict[str, Any], a: tuple[str, str], b: tuple[str, str]) -> dict[str, list[str]]:
    """The worlds where one of two diff-drive rows (``(name, mode)`` each) succeeds and the other does not:
    ``{"a_only": [...], "b_only": [...]}`` (world names, in the results' order)."""
    rows = {(c["name"], c["mode"]): c for c in _robot_rows(results, "diff-drive")}
    for key in (a, b):
        if key not in rows:
            raise ValueError(
                f"no diff-drive row {key[0]} ({key[1]}) in the results; expected one of {list(rows)}"
            )
    ok_a = [w["outcome"] == "succeeded" for w in rows[a]["worlds"]]
    ok_b = [w["outcome"] == "succeeded" for w in rows[b]["worlds"]]
    names = [w["world"] for w in rows[a]["worlds"]]
    return {
        "a_only": [n for n, x, y in zip(names, ok_a, ok_b) if x and not y],
        "b_only": [n for n, x, y in zip(names, ok_a, ok_b) if y and not x],
    }


def disagreements_markdown(
    results: dict[str, Any], pairs: Sequence[tuple[tuple[str, str], tuple[str, str]]]
) -> str:
    """Per pair of diff-drive rows, the worlds where only the first succeeds and where only the second does
    (:func:`disagreements`), with the other's outcome there."""
    lines = ["| A | B | only A succeeds | only B succeeds |", "|---|---|---|---|"]
    rows = {(c["name"], c["mode"]): c for c in _robot_rows(results, "diff-drive")}

    def what(key: tuple[str, str], worlds: list[str]) -> str:
        out = {w["world"]: w["outcome"] for w in rows[key]["worlds"]}
        return ", ".join(f"{n} ({out[n]})" for n in worlds) if worlds else "-"

    for a, b in pairs:
        d = disagreements(results, a, b)
        lines.append(
            f"| {a[0]} ({a[1]}) | {b[0]} ({b[1]}) | {len(d['a_only'])}: {what(b, d['a_only'])} | "
            f"{len(d['b_only'])}: {what(a, d['b_only'])} |"
        )
    return "\n".join(lines)


#: Colours of the controllers in the figure (the rest take matplotlib's cycle).
_COLOURS = {
    "classic-apf": "tab:red",
    "apf-vo-paper": "tab:blue",
    "apf-vo-tuned": "tab:green",
    "apf-vo-tuned-gains": "tab:purple",
    "dwa-barn": "tab:orange",
    "dwa-tuned": "tab:brown",
}


def plot_paths(
    run: BarnRun,
    path: str | Path,
    *,
    worlds: Sequence[int] | None = None,
    cols: int = 3,
    controllers: Sequence[int] | None = None,
    title: str | None = None,
) -> Path:
    """Draw the paths of every controller over some of the worlds of ``run`` (``worlds``: their positions in
    ``run.scenarios``; default the first six): the cylinders, each world's global path, start and goal with
    the success radius, each controller's run (solid along the global path, dotted straight to the goal)
    until it ended: at the success radius, in a cross at its first contact, in a circle at the time limit
    (or where the planner gave up). ``controllers``: the positions of the controllers drawn (default all);
    ``title`` replaces the figure's title."""
    plt = require_matplotlib()
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    ws = list(range(min(6, len(run.scenarios)))) if worlds is None else list(worlds)
    if not ws:
        raise ValueError("the figure needs at least one world")
    for w in ws:
        if not 0 <= w < len(run.scenarios):
            raise ValueError(f"world position {w} is not among the {len(run.scenarios)} worlds of the run")
    drawn = list(range(len(run.controllers))) if controllers is None else list(controllers)
    if not drawn or not all(0 <= c < len(run.controllers) for c in drawn):
        raise ValueError(
            f"controllers must be positions among the {len(run.controllers)} of the run, got {drawn}"
        )
    rows = -(-len(ws) // cols)
    fig, axes = plt.subplots(
        rows, min(cols, len(ws)), figsize=(3.0 * min(cols, len(ws)), 5.2 * rows), squeeze=False
    )
    for ax in axes.flat[len(ws) :]:
        ax.set_visible(False)
    handles = {}
    for ax, w in zip(axes.flat, ws):
        sc = run.scenarios[w]
        ax.add_collection(
            PatchCollection([Circle(c, r) for c, r in zip(sc.centers, sc.radii)], color="0.45", lw=0)
        )
        g = run.guides[w]
        (h,) = ax.plot(g.points[:, 0], g.points[:, 1], "--", color="0.6", lw=1.0)
        handles.setdefault("global path", h)
        ax.add_patch(Circle(sc.goal, run.protocol.success_radius, fill=False, ls=":", color="k", lw=0.8))
        ax.plot(*sc.start, "k^", ms=6)
        ax.plot(*sc.goal, "k*", ms=9)
        for c in drawn:
            ctrl = run.controllers[c]
            rec = run.worlds[c][w]
            pts = run.path(c, w)[: rec["end"] + 1]  # the run: until it succeeded, collided or timed out
            colour = _COLOURS.get(ctrl.name)
            style = "-" if ctrl.guided else ":"
            # earlier rows wider, so that a path drawn over an equal one still shows at its edges
            width = (1.2 if ctrl.guided else 1.5) + 1.2 * (len(drawn) - 1 - drawn.index(c)) / len(drawn)
            (h,) = ax.plot(pts[:, 0], pts[:, 1], style, color=colour, lw=width)
            handles.setdefault(ctrl.label, h)
            end = pts[-1]
            if rec["outcome"] == "collided":
                ax.plot(*end, "x", color=h.get_color(), ms=8, mew=2)
            elif rec["outcome"] == "timeout":
                ax.plot(*end, "o", color=h.get_color(), ms=6, mfc="none", mew=1.5)
        ax.set_title(sc.name, fontsize=10)
        ax.set_aspect("equal")
        # the region the robots drove through (the paths, the global path, the goal's circle), 0.6 m around
        pts = np.vstack([run.path(c, w)[: run.worlds[c][w]["end"] + 1] for c in drawn] + [g.points])
        r = run.protocol.success_radius
        lo = np.minimum(pts.min(axis=0), sc.goal - r) - 0.6
        hi = np.maximum(pts.max(axis=0), sc.goal + r) + 0.6
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.tick_params(labelsize=7)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(
        title
        or f"runs on {len(ws)} worlds (x: collided, o: timeout; dotted: straight to the goal, solid: along "
        "the global path)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.08, 1, 0.97))
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)


def disagreement_pairs(results: dict[str, Any]) -> list[tuple[tuple[str, str], tuple[str, str]]]:
    """The pairs compared by :func:`disagreements_markdown` in ``vo-gym barn --diff-drive``: each diff-drive
    APF+VO row along the global path against each DWA row."""
    rows = _robot_rows(results, "diff-drive")
    apf = [(c["name"], c["mode"]) for c in rows if c["controller"] == "apf-vo" and c["mode"] == "global-path"]
    dwa = [(c["name"], c["mode"]) for c in rows if c["controller"] == "dwa"]
    return [(a, b) for a in apf for b in dwa]


def results_markdown(results: dict[str, Any]) -> str:
    """What ``vo-gym barn --markdown`` writes: the table, the failures (the headroom), and with the
    differential-drive robot its table and where APF+VO and DWA disagree."""
    text = table_markdown(results) + "\n\n" + failures_markdown(results) + "\n"
    if "headroom" in results:
        text += "\n" + headroom_markdown(results) + "\n"
    if "diff_drive" in results:
        text += "\n" + drive_table_markdown(results) + "\n"
        pairs = disagreement_pairs(results)
        if pairs:
            text += "\n" + disagreements_markdown(results, pairs) + "\n"
    return text


def plot_disagreements(results: dict[str, Any], run: BarnRun, path: str | Path, *, most: int = 9) -> Path:
    """The paths of the diff-drive APF+VO rows along the global path and of the DWA rows on the worlds where
    any of them succeeds and another fails (at most ``most``; a note in the title when there are more, or
    none: then the first world is drawn)."""
    keys = disagreement_pairs(results)
    names = [(c.name, c.mode) for c in run.controllers]
    drawn = sorted({names.index(k) for pair in keys for k in pair})
    if not drawn:
        raise ValueError("the figure of disagreements needs diff-drive APF+VO and DWA rows, got none")
    ok = np.array([[w["outcome"] == "succeeded" for w in run.worlds[c]] for c in drawn])
    split = np.flatnonzero(ok.any(axis=0) & ~ok.all(axis=0))
    ws = split[:most].tolist() or [0]
    note = f" ({split.size} worlds, the first {most} drawn)" if split.size > most else ""
    title = (
        f"the diff-drive robot where APF+VO and DWA disagree: {split.size} of {len(run.scenarios)} worlds"
        f"{note} (x: collided, o: timeout)"
        if split.size
        else "APF+VO and DWA agree on every world (the first drawn)"
    )
    return plot_paths(run, path, worlds=ws, controllers=drawn, title=title)
