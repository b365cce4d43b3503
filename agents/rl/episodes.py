"""Episodes of λ policies on held-out seeds, and the tables and figures of ``vo-gym evaluate``.

:func:`evaluate_policies` runs each :class:`~vo_gym.agents.rl.policies.Policy` on the same held-out
seeds (``env.reset(seed=s)`` draws scenario ``s``; the seeds start at
:data:`~vo_gym.agents.rl.seeds.HELD_OUT_SEED0`, far above any seed training uses) and
:func:`summarise` computes from those :class:`Episode` records, per policy:

- ``success``: the goal was reached; ``collision``: a contact with an obstacle or a wall (the
  episode ends there); ``timeout``: neither (a local minimum, or the step budget ran out);
- ``margin_violation``: the path entered the safety margin somewhere (``min safe < 0``);
- ``fitness``: mean F (3.8) over the episodes that reached the goal (F is ``+inf`` otherwise);
  ``fitness_common``: the same over the seeds on which *every* policy reached the goal, the
  fair comparison when success rates differ;
- ``length_ratio``: path length over the straight start-goal distance (reached episodes);
- ``min_clearance``: the smallest distance from the robot's surface to an obstacle's, metres;
- ``mean_lambda``: the average λ the policy applied.

Rates come with Wilson 95 % intervals, means with seeded percentile-bootstrap 95 % intervals over
the seeds (:mod:`vo_gym.agents.stats`). :func:`paired_difference` gives the mean paired difference of F
between two policies on their common reached seeds, with its bootstrap interval.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from vo_gym.agents.rl.config import apply_wrappers
from vo_gym.agents.rl.policies import ENV_ID, LearnedPolicy, Policy
from vo_gym.agents.rl.seeds import HELD_OUT_SEED0
from vo_gym.agents.stats import mean_ci, rate_ci
from vo_gym.core.io import write_text_atomic
from vo_gym.sim.plotting import draw_scenario, require_matplotlib, save_figure

__all__ = [
    "Episode",
    "check_seeds",
    "held_out_seeds",
    "make_eval_env",
    "run_episode",
    "evaluate_policies",
    "summarise",
    "paired_difference",
    "format_table",
    "write_table",
    "write_episodes",
    "csv_text",
    "plot_paths",
]


@dataclass
class Episode:
    """One policy on one seed: the outcome, the fitness and the path.

    Attributes:
        policy, seed: which policy (its name), which held-out scenario.
        reached, collided: the goal was reached / the robot touched an obstacle or a wall.
        min_safe: the smallest ``safe`` (3.5) along the path, metres (< 0: the margin was entered).
        min_clearance: ``min_safe + margin``: the smallest distance between the robot's surface and an
            obstacle's, metres (``inf`` without obstacles).
        fitness: F (3.8) of the path, ``+inf`` when the goal was not reached; ``partial_fitness``: the
            terms of the path as it stands (finite).
        length_ratio: path length over the straight start-goal distance.
        steps: constant steps made.
        path: ``(n, 2)`` positions, metres; ``lams``: λ applied at each step.
        scenario: the scenario of the episode (for figures).
    """

    policy: str
    seed: int
    reached: bool
    collided: bool
    min_safe: float
    min_clearance: float
    fitness: float
    partial_fitness: float
    length_ratio: float
    steps: int
    path: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 2)))
    lams: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    scenario: Any = field(repr=False, default=None)

    @property
    def timeout(self) -> bool:
        """Neither reached nor collided: a local minimum or the step budget."""
        return not self.reached and not self.collided

    def row(self) -> dict[str, Any]:
        """The scalar fields (for CSV); ``fitness`` is ``inf`` when not reached."""
        return {
            "policy": self.policy,
            "seed": self.seed,
            "reached": self.reached,
            "collided": self.collided,
            "min_safe": self.min_safe,
            "min_clearance": self.min_clearance,
            "fitness": self.fitness,
            "partial_fitness": self.partial_fitness,
            "length_ratio": self.length_ratio,
            "steps": self.steps,
            "mean_lambda": float(self.lams.mean()) if self.lams.size else None,
        }


def check_seeds(seeds: Sequence[int], name: str = "seeds") -> list[int]:
    """``seeds`` as distinct whole numbers >= 0 (raises ``ValueError`` naming the bad one)."""
    out: list[int] = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ValueError(f"{name} must be whole numbers >= 0, got {s!r}")
        out.append(int(s))
    if not out:
        raise ValueError(f"{name} must hold at least one seed, got none")
    if len(set(out)) != len(out):
        raise ValueError(f"{name} must be distinct, got a repeated seed in {out[:10]}...")
    return out


def held_out_seeds(n: int, start: int = HELD_OUT_SEED0) -> list[int]:
    """``n`` consecutive evaluation seeds from ``start``."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"the number of evaluation episodes must be a whole number >= 1, got {n!r}")
    return list(range(int(start), int(start) + int(n)))


def make_eval_env(policy: Policy, env_kwargs: Mapping[str, Any]) -> gym.Env:
    """The env of ``policy``: ``VirtualObstacle-v0`` with ``env_kwargs`` (the evaluation's),
    then the policy's own arguments, then its wrappers."""
    kwargs = {**dict(env_kwargs), **policy.env_kwargs}
    kwargs.pop("render_mode", None)
    env = apply_wrappers(gym.make(ENV_ID, **kwargs), policy.wrappers, f"wrappers of policy {policy.name!r}")
    if isinstance(policy, LearnedPolicy):
        policy.check_env(env)
    return env


def run_episode(env: gym.Env, policy: Policy, seed: int) -> Episode:
    """One episode with ``policy`` from ``env.reset(seed=seed)``; metrics from the env and its ``info``."""
    obs, info = env.reset(seed=int(seed))
    base = env.unwrapped
    sc = base.scenario
    collided = bool(info.get("collided", False))
    lams: list[float] = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        collided |= bool(info["collided"])
        lams.append(float(info["lam"]))
        if terminated or truncated:
            break
    path = np.asarray(base.path, dtype=np.float64)
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    min_safe = float(info["min_safe"])
    return Episode(
        policy=policy.name,
        seed=int(seed),
        reached=bool(info["reached"]),
        collided=collided,
        min_safe=min_safe,
        min_clearance=min_safe + base.robot.margin,
        fitness=float(info["fitness"]),
        partial_fitness=float(info["partial_fitness"]),
        length_ratio=length / float(sc.distance),
        steps=int(info["steps"]),
        path=path,
        lams=np.asarray(lams),
        scenario=sc,
    )


def evaluate_policies(
    policies: Sequence[Policy],
    env_kwargs: Mapping[str, Any],
    seeds: Sequence[int],
    progress: bool = False,
) -> list[Episode]:
    """Every policy on every seed (the same scenarios for all), policy by policy."""
    seeds = check_seeds(seeds)
    names = [c.name for c in policies]
    if not names:
        raise ValueError("policies must hold at least one policy, got none")
    if len(set(names)) != len(names):
        raise ValueError(f"policy names must be distinct, got {names}")
    episodes: list[Episode] = []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(policies) * len(seeds), desc="evaluate", unit="episode", leave=False)
    for c in policies:
        env = make_eval_env(c, env_kwargs)
        try:
            for s in seeds:
                episodes.append(run_episode(env, c, s))
                if bar is not None:
                    bar.update(1)
        finally:
            env.close()
    if bar is not None:
        bar.close()
    return episodes


# -- the table --------------------------------------------------------------------------------------


def _common_reached(episodes: Sequence[Episode], names: Sequence[str]) -> set[int]:
    by: dict[int, set[str]] = {}
    for e in episodes:
        if e.reached:
            by.setdefault(e.seed, set()).add(e.policy)
    return {s for s, got in by.items() if set(names) <= got}


def summarise(episodes: Sequence[Episode], *, n_boot: int = 2000, seed: int = 0) -> list[dict[str, Any]]:
    """One row per policy (in order of appearance): rates with Wilson intervals, means with
    bootstrap intervals; ``None`` where no episode qualifies (e.g. mean F when none reached)."""
    if not episodes:
        raise ValueError("episodes must hold at least one Episode, got none")
    names = list(dict.fromkeys(e.policy for e in episodes))
    common = _common_reached(episodes, names)
    rows = []
    for name in names:
        eps = [e for e in episodes if e.policy == name]
        n = len(eps)
        reached = [e for e in eps if e.reached]
        row: dict[str, Any] = {"policy": name, "episodes": n}
        for key, count in (
            ("success", sum(e.reached for e in eps)),
            ("collision", sum(e.collided for e in eps)),
            ("timeout", sum(e.timeout for e in eps)),
            ("margin_violation", sum(e.min_safe < 0 for e in eps)),
        ):
            row[key], row[f"{key}_lo"], row[f"{key}_hi"] = rate_ci(int(count), n)
        row["common_seeds"] = sum(e.seed in common for e in reached)
        for key, values in (
            ("fitness", [e.fitness for e in reached]),
            ("fitness_common", [e.fitness for e in reached if e.seed in common]),
            ("length_ratio", [e.length_ratio for e in reached]),
            ("min_clearance", [e.min_clearance for e in eps if math.isfinite(e.min_clearance)]),
            ("mean_lambda", [float(e.lams.mean()) for e in eps if e.lams.size]),
        ):
            if values:
                row[key], row[f"{key}_lo"], row[f"{key}_hi"] = mean_ci(values, n_boot=n_boot, seed=seed)
            else:
                row[key] = row[f"{key}_lo"] = row[f"{key}_hi"] = None
        rows.append(row)
    return rows


def paired_difference(
    episodes: Sequence[Episode], a: str, b: str, *, n_boot: int = 2000, seed: int = 0
) -> dict[str, Any]:
    """Mean of ``F(a) - F(b)`` over the seeds on which both reached the goal (negative: ``a`` is
    better), with a bootstrap 95 % interval, and how many seeds each won."""
    fa = {e.seed: e.fitness for e in episodes if e.policy == a and e.reached}
    fb = {e.seed: e.fitness for e in episodes if e.policy == b and e.reached}
    names = {e.policy for e in episodes}
    for n in (a, b):
        if n not in names:
            raise ValueError(f"policy {n!r} is not among the episodes' {sorted(names)}")
    both = sorted(set(fa) & set(fb))
    out: dict[str, Any] = {"a": a, "b": b, "seeds": len(both), "a_better": 0, "b_better": 0}
    if not both:
        out.update(mean=None, lo=None, hi=None)
        return out
    diff = np.array([fa[s] - fb[s] for s in both])
    out["mean"], out["lo"], out["hi"] = mean_ci(diff, n_boot=n_boot, seed=seed)
    out["a_better"] = int(np.sum(diff < 0))
    out["b_better"] = int(np.sum(diff > 0))
    return out


_COLUMNS = [
    ("success", "success", "{:.0%}"),
    ("collision", "collision", "{:.0%}"),
    ("timeout", "timeout", "{:.0%}"),
    ("margin_violation", "margin violation", "{:.0%}"),
    ("fitness", "mean F (reached)", "{:.3f}"),
    ("fitness_common", "mean F (all reached)", "{:.3f}"),
    ("length_ratio", "length / straight", "{:.3f}"),
    ("min_clearance", "min clearance (m)", "{:.3f}"),
    ("mean_lambda", "mean λ", "{:.2f}"),
]


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """A Markdown table, each cell ``value [low, high]`` (95 % intervals)."""
    common = {r.get("common_seeds") for r in rows}
    labels = [
        f"mean F (the {common.pop()} seeds all reached)"
        if key == "fitness_common" and len(common) == 1
        else label
        for key, label, _ in _COLUMNS
    ]
    head = "| policy | episodes | " + " | ".join(labels) + " |"
    sep = "| --- | ---: | " + " | ".join("---:" for _ in _COLUMNS) + " |"
    lines = [head, sep]
    for r in rows:
        cells = []
        for key, _, fmt in _COLUMNS:
            v = r.get(key)
            if v is None:
                cells.append("—")
            elif r.get(key + "_lo") is None:
                cells.append(fmt.format(v))
            else:
                cells.append(f"{fmt.format(v)} [{fmt.format(r[key + '_lo'])}, {fmt.format(r[key + '_hi'])}]")
        lines.append(f"| {r['policy']} | {r['episodes']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def csv_text(rows: Sequence[Mapping[str, Any]]) -> str:
    """Rows of mappings as CSV text: the union of their keys; ``None`` an empty cell, infinities spelt out."""
    buf = io.StringIO()
    keys = list(dict.fromkeys(k for r in rows for k in r))
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        out = {}
        for k in keys:
            v = r.get(k)
            if v is None:
                out[k] = ""
            elif isinstance(v, float) and not math.isfinite(v):
                out[k] = "inf" if v > 0 else ("-inf" if v < 0 else "nan")
            else:
                out[k] = v
        w.writerow(out)
    return buf.getvalue()


def write_table(
    rows: Sequence[dict[str, Any]], out_dir: str | Path, *, stem: str = "evaluation", preamble: str = ""
) -> tuple[Path, Path]:
    """``<stem>.md`` (``preamble`` then the table) and ``<stem>.csv`` in ``out_dir``, written atomically.

    Empty CSV cells are values that do not exist (e.g. mean F when no episode reached the goal).
    """
    out = Path(out_dir)
    md = write_text_atomic(
        out / f"{stem}.md", (preamble + "\n\n" if preamble else "") + format_table(rows) + "\n"
    )
    csv_path = write_text_atomic(out / f"{stem}.csv", csv_text(rows))
    return md, csv_path


def write_episodes(episodes: Sequence[Episode], path: str | Path) -> Path:
    """Every episode's scalars as CSV (``fitness`` is ``inf`` when the goal was not reached)."""
    return write_text_atomic(path, csv_text([e.row() for e in episodes]))


def plot_paths(episodes: Sequence[Episode], seeds: Sequence[int], path: str | Path, *, dpi: int = 80) -> Path:
    """The paths of every policy on the scenarios of ``seeds`` (one panel per seed), written
    atomically. Each panel lists every policy's F (or how it failed) in its colour; moving
    obstacles are drawn where they start, with an arrow of 5 s of their motion."""
    seeds = check_seeds(seeds, "plot seeds")
    have = {e.seed for e in episodes}
    missing = [s for s in seeds if s not in have]
    if missing:
        raise ValueError(f"plot seeds {missing} are not among the evaluated seeds")
    plt = require_matplotlib()
    names = list(dict.fromkeys(e.policy for e in episodes))
    fig, axes = plt.subplots(1, len(seeds), figsize=(3.3 * len(seeds), 3.8), squeeze=False)
    colours = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown"]
    styles = ["-", "--", "-.", ":", "-", "--"]
    handles = {}
    for ax, seed in zip(axes[0], seeds):
        eps = {e.policy: e for e in episodes if e.seed == seed}
        sc = next(iter(eps.values())).scenario
        draw_scenario(ax, sc, None, safety=False)
        if sc.velocities is not None and np.any(sc.velocities):
            for c, v in zip(sc.centers, sc.velocities):
                if np.any(v):
                    ax.annotate(
                        "", c + 5.0 * v, c, arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 0.8}
                    )
        notes = []
        for k, name in enumerate(names):
            e = eps.get(name)
            if e is None:
                continue
            colour = colours[k % len(colours)]
            (line,) = ax.plot(e.path[:, 0], e.path[:, 1], styles[k % len(styles)], color=colour, lw=1.3)
            handles.setdefault(name, line)
            notes.append(
                (f"F = {e.fitness:.3f}" if e.reached else ("collided" if e.collided else "no goal"), colour)
            )
        for j, (text, colour) in enumerate(notes):
            ax.text(
                0.02,
                0.98 - 0.065 * j,
                text,
                color=colour,
                fontsize=7,
                transform=ax.transAxes,
                va="top",
                bbox={"facecolor": "white", "alpha": 0.7, "lw": 0, "pad": 0.5},
            )
        if sc.bounds is not None:
            x0, y0, x1, y1 = sc.bounds
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"seed {seed}", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="lower center",
        ncol=min(len(handles), 5),
        fontsize=8,
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    out = save_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return out
