"""The multi-objective view: pymoo's NSGA-II over (alphapath, d), and its plot.

The paper's fitness ``F = w1 * alphapath + w2 * d`` collapses two objectives, smoothness and
clearance, into one number. NSGA-II searches the tuned parameters for the Pareto front of the pair
instead; each weighting ``(w1, w2)`` then picks one point of that front, the one touched by the line
``w1 * alphapath + w2 * d = F*``. :class:`NSGA2Tuner` is a tuner like the others: its history holds
every evaluation and its best is the weighted optimum (the lowest score), which always lies on the
front of the evaluated points. ``result.extra["front"]`` holds the front's indices into the history.

A candidate that misses the goal on some scenarios has both objectives raised by
``penalty * (1 - success)``, so that it is dominated by any candidate that reaches the goal everywhere.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from vo_gym.agents.base import Recorder, TuneResult
from vo_gym.agents.ga import PymooTuner
from vo_gym.agents.objective import Evaluations, Objective

from vo_gym.core.extras import require

__all__ = ["NSGA2Tuner", "pareto_front", "plot_pareto"]


def _objectives(ev: Evaluations, penalty: float) -> np.ndarray:
    extra = penalty * (1.0 - ev.success)
    return np.stack((ev.alphapath + extra, ev.d + extra), axis=1)


def pareto_front(result: TuneResult) -> np.ndarray:
    """Indices into ``result.history`` of the non-dominated evaluations in (alphapath, d) among those
    that reached the goal on every scenario, sorted by alphapath."""
    require("pymoo", "tune", "the Pareto front")
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    h = result.history
    ok = np.array([t.success == 1.0 for t in h])
    if not ok.any():
        return np.zeros(0, dtype=int)
    idx = np.flatnonzero(ok)
    F = np.array([[h[i].alphapath, h[i].d] for i in idx])
    front = idx[NonDominatedSorting().do(F, only_non_dominated_front=True)]
    return front[np.argsort([h[i].alphapath for i in front], kind="stable")]


class NSGA2Tuner(PymooTuner):
    """pymoo's NSGA-II over (alphapath, d); the best is the weighted optimum of the evaluations.

    Args:
        seed: pymoo's seed.
        progress: show a tqdm bar.
        pop_size: individuals per generation (default 40).

    The default budget is 400 evaluations (10 generations of 40) for lam alone, 200 more per extra
    parameter.
    """

    name = "nsga2"
    min_pop_size = 4

    def __init__(self, *, seed: int | None = 0, progress: bool = False, pop_size: int = 40) -> None:
        super().__init__(seed=seed, progress=progress, pop_size=pop_size)

    def default_budget(self, n_params: int) -> int:
        return 400 + 200 * (n_params - 1)

    def tune(self, objective: Objective, budget: int | None = None) -> TuneResult:
        result = super().tune(objective, budget)
        result.extra["front"] = pareto_front(result).tolist()
        return result

    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.evaluator import Evaluator
        from pymoo.core.problem import Problem
        from pymoo.problems.static import StaticProblem

        n = objective.dim
        problem = Problem(n_var=n, n_obj=2, xl=np.zeros(n), xu=np.ones(n))
        pop_size = max(min(self.pop_size, recorder.remaining), 2)
        algorithm = NSGA2(pop_size=pop_size, eliminate_duplicates=True)
        algorithm.setup(problem, termination=("n_eval", recorder.budget), seed=self.seed, verbose=False)
        generations = 0
        while algorithm.has_next() and recorder.remaining > 0:
            pop = algorithm.ask()
            U = pop.get("X")
            if len(U) > recorder.remaining:
                recorder.evaluate(objective.from_unit(U[: recorder.remaining]))
                break
            ev = recorder.evaluate(objective.from_unit(U))
            Evaluator().eval(StaticProblem(problem, F=_objectives(ev, objective.penalty)), pop)
            algorithm.tell(infills=pop)
            generations += 1
        return {"generations": generations, "pop_size": pop_size}


def plot_pareto(result: TuneResult, path: str | Path, *, title: str = "") -> Path:
    """The front in the (alphapath, d) plane with the weighted optimum and its iso-F line, and the
    front's lam against F, alphapath and d."""
    from vo_gym.sim.plotting import require_matplotlib, save_figure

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
            label=f"weighted optimum (w1={fc.w1:g}, w2={fc.w2:g}): lam={b.params['lam']:.3f}, F={b.score:.4g}",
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
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("alphapath (3.7)")
    ax.set_ylabel("d (3.6)")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title(title or f"NSGA-II on {result.objective.scenario_label}")
    ax = axes[1]
    if front.size:
        order = front[np.argsort(lam[front])]
        ax.plot(lam[order], a[order], ".-", label="alphapath")
        ax.plot(lam[order], d[order], ".-", label="d")
        ax.plot(lam[order], fc.w1 * a[order] + fc.w2 * d[order], ".-", label="F")
        ax.axvline(b.params["lam"], color="red", ls="--", lw=0.8)
        ax.set_yscale("log")
    ax.set_xlabel("lam (front points)")
    ax.set_ylabel("value")
    ax.legend(fontsize=8)
    fig.tight_layout()
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)
