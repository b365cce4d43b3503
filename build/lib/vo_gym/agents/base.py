"""The tuner interface: an objective and a budget of evaluations in, a :class:`TuneResult` out.

Every tuner (``grid``, ``ga``, ``tpe``, ``gp``, ``cma``, ``nsga2``) is a :class:`Tuner`::

    from vo_gym.agents import Objective, get_tuner
    from vo_gym.core.config import RobotConfig

    objective = Objective(("paper-a3",), RobotConfig(0.3, 0.1, 0.113))
    result = get_tuner("tpe", seed=0).tune(objective, budget=100)
    result.best_params, result.best.fitness, result.history[:3]

One *evaluation* is one candidate (a set of parameter values) scored on every scenario of the
objective. A tuner spends at most ``budget`` evaluations; every one of them is kept in the result's
``history`` (:class:`Trial`: parameters, score, fitness terms, wall time), in the order the tuner
made them. All evaluations go through a :class:`Recorder`, which enforces the budget, keeps the
history and drives the progress bar (tqdm), so the tuners only decide *where* to evaluate.

Seeding: a tuner built with the same ``seed`` makes the same history (times aside).
"""

from __future__ import annotations

import csv
import importlib
import io
import json
import math
import sys
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vo_gym.agents.objective import Evaluations, Objective
from vo_gym.core.config import check_real
from vo_gym.core.io import write_text_atomic

__all__ = [
    "Trial",
    "TuneResult",
    "Recorder",
    "Tuner",
    "BudgetExhausted",
    "GridTuner",
    "TUNERS",
    "get_tuner",
    "tuner_names",
    "check_budget",
    "write_text_atomic",
    "json_number",
]


def check_budget(budget: Any, name: str = "budget") -> int:
    """``budget`` as an int >= 1 (a number of evaluations)."""
    v = check_real(name, budget, integer=True)
    if v < 1:
        raise ValueError(f"{name} must be a whole number >= 1 (evaluations), got {budget!r}")
    return int(v)


def json_number(x: float) -> float | None:
    """``x`` for JSON: ``None`` for inf/NaN (JSON has neither); callers say why next to it."""
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class Trial:
    """One evaluation of a tuner's history.

    Attributes:
        number: its place in the history (0-based).
        params: the candidate, ``{name: value}``.
        score: the value the tuner minimised (finite: failures count as the objective's penalty).
        fitness: the paper's F, aggregated over the scenarios (``+inf`` if a scenario was not reached).
        alphapath, d: the fitness terms, aggregated like ``score``.
        min_safe: the smallest ``safe`` over the scenarios' paths, metres.
        success: fraction of the scenarios on which the goal was reached.
        time: wall-clock seconds from the start of the tuning session to this evaluation's result.
        batch: the batch (generation) it was evaluated in.
    """

    number: int
    params: dict[str, float]
    score: float
    fitness: float
    alphapath: float
    d: float
    min_safe: float
    success: float
    time: float
    batch: int

    def row(self) -> dict[str, Any]:
        """A flat dictionary (parameters as columns)."""
        out: dict[str, Any] = {"number": self.number, **self.params}
        out.update(
            score=self.score,
            fitness=self.fitness,
            alphapath=self.alphapath,
            d=self.d,
            min_safe=self.min_safe,
            success=self.success,
            time=self.time,
            batch=self.batch,
        )
        return out


@dataclass
class TuneResult:
    """What a tuner returns.

    Attributes:
        method: the tuner's name.
        objective: what was tuned.
        budget: the budget it was given.
        seed: its seed (``None`` for the grid, which is deterministic).
        history: every evaluation, in order.
        best_index: the position in ``history`` of the lowest score (the first on ties).
        wall_time: seconds of the tuning session.
        extra: tuner-specific information (e.g. the Optuna study name, the Pareto front).
    """

    method: str
    objective: Objective
    budget: int
    seed: int | None
    history: list[Trial]
    best_index: int
    wall_time: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> Trial:
        return self.history[self.best_index]

    @property
    def best_params(self) -> dict[str, float]:
        return dict(self.best.params)

    @property
    def lam(self) -> float:
        return float(self.best.params["lam"])

    @property
    def n_evaluations(self) -> int:
        return len(self.history)

    def scores(self) -> np.ndarray:
        return np.array([t.score for t in self.history])

    def best_so_far(self) -> np.ndarray:
        """The running minimum of the score, one value per evaluation."""
        return np.minimum.accumulate(self.scores())

    def evaluations_to(self, target: float) -> int | None:
        """How many evaluations it took until a score ``<= target`` (``None``: never)."""
        hit = np.flatnonzero(self.scores() <= target)
        return int(hit[0]) + 1 if hit.size else None

    def summary(self, *, details: bool = True) -> dict[str, Any]:
        """Plain numbers of the best candidate.

        Keys: ``lambda, fitness, alphapath, d, min_safe, reached`` (as ``vo-gym tune`` prints them;
        ``fitness`` is the score, equal to the paper's F when every scenario was reached), the other
        tuned parameters under their names, ``success_rate``, ``method, evaluations, seconds``. With
        ``details`` and one scenario, also ``min_clearance, collided, steps, length`` of its path.
        """
        b = self.best
        out: dict[str, Any] = {
            "lambda": float(b.params["lam"]),
            "fitness": float(b.score),
            "alphapath": float(b.alphapath),
            "d": float(b.d),
            "min_safe": float(b.min_safe),
            "reached": bool(b.success == 1.0),
        }
        for k, v in b.params.items():
            if k != "lam":
                out[k] = float(v)
        if details:
            rows = self.objective.details(b.params)
            if len(rows) == 1:
                r = rows[0]
                for k in ("min_clearance", "collided", "steps", "length"):
                    out[k] = r[k]
            else:
                out["collision_rate"] = float(np.mean([r["collided"] for r in rows]))
                out["length_ratio"] = float(
                    np.mean(
                        [
                            r["length"] / sc.distance
                            for r, sc in zip(rows, self.objective.scenarios)
                            if r["reached"]
                        ]
                        or [np.nan]
                    )
                )
                if not math.isfinite(out["length_ratio"]):
                    out["length_ratio"] = None
        out.update(
            success_rate=float(b.success),
            method=self.method,
            evaluations=self.n_evaluations,
            seconds=round(self.wall_time, 4),
            seed=self.seed,
        )
        return out

    def history_rows(self) -> list[dict[str, Any]]:
        return [t.row() for t in self.history]

    def history_csv(self) -> str:
        """The history as CSV text (``fitness`` is ``inf`` where a scenario was not reached)."""
        rows = self.history_rows()
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})
        return buf.getvalue()

    def write_history(self, path: str | Path) -> Path:
        """Write the history to ``path`` (``.csv`` or ``.json``) atomically."""
        p = Path(path)
        if p.suffix.lower() == ".csv":
            return write_text_atomic(p, self.history_csv())
        if p.suffix.lower() == ".json":
            rows = [
                {k: (json_number(v) if isinstance(v, float) else v) for k, v in r.items()}
                for r in self.history_rows()
            ]
            return write_text_atomic(p, json.dumps({"method": self.method, "history": rows}, indent=1))
        raise ValueError(f"history file must end in .csv or .json, got {str(p)!r}")


class BudgetExhausted(Exception):
    """Raised by :meth:`Recorder.evaluate` when asked to evaluate with no budget left."""


class Recorder:
    """Evaluates candidates for a tuner: enforces the budget, keeps the history, shows progress.

    Args:
        objective: what to evaluate.
        budget: total evaluations allowed (including ``done`` ones of an earlier session).
        progress: show a tqdm bar on stderr.
        done: evaluations already made in an earlier session (a resumed study).
        desc: the bar's label.
    """

    def __init__(
        self, objective: Objective, budget: int, *, progress: bool = False, done: int = 0, desc: str = ""
    ) -> None:
        self.objective = objective
        self.budget = check_budget(budget)
        self.done = int(done)
        self.trials: list[Trial] = []
        self.batches = 0
        self.start = time.perf_counter()
        self.best_score = math.inf
        self._bar = None
        if progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=self.budget,
                initial=min(self.done, self.budget),
                desc=desc or "tuning",
                unit="eval",
                file=sys.stderr,
                dynamic_ncols=True,
                leave=False,
            )

    @property
    def remaining(self) -> int:
        return max(0, self.budget - self.done - len(self.trials))

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def evaluate(self, X: np.ndarray, *, truncate: bool = True) -> Evaluations:
        """Evaluate the candidates ``X`` ``(B, P)`` and record them.

        With ``truncate``, only the first :attr:`remaining` rows are evaluated when the batch is
        larger than what is left; with no budget left, :class:`BudgetExhausted` is raised.
        """
        X = self.objective.check_candidates(X)
        if self.remaining <= 0:
            raise BudgetExhausted(f"the budget of {self.budget} evaluations is spent")
        if len(X) > self.remaining:
            if not truncate:
                raise BudgetExhausted(f"{len(X)} candidates exceed the {self.remaining} evaluations left")
            X = X[: self.remaining]
        ev = self.objective.evaluate(X)
        t = self.elapsed()
        base = self.done + len(self.trials)
        for i in range(len(ev)):
            self.trials.append(
                Trial(
                    number=base + i,
                    params=self.objective.as_dict(ev.X[i]),
                    score=float(ev.score[i]),
                    fitness=float(ev.fitness[i]),
                    alphapath=float(ev.alphapath[i]),
                    d=float(ev.d[i]),
                    min_safe=float(ev.min_safe[i]),
                    success=float(ev.success[i]),
                    time=t,
                    batch=self.batches,
                )
            )
        self.batches += 1
        self.best_score = min(self.best_score, float(ev.score.min()))
        if self._bar is not None:
            self._bar.update(len(ev))
            self._bar.set_postfix_str(f"best F {self.best_score:.5g}", refresh=False)
        return ev

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def best_index(history: list[Trial]) -> int:
    """The lowest score's position (first on ties)."""
    if not history:
        raise ValueError("the tuner made no evaluation")
    return int(np.argmin([t.score for t in history]))


class Tuner(ABC):
    """A tuner of an :class:`~vo_gym.agents.objective.Objective`.

    Subclasses set :attr:`name`, implement :meth:`_run` (which evaluates only through the
    recorder) and :meth:`default_budget`.

    Args:
        seed: the random seed (the same seed gives the same history).
        progress: show a tqdm progress bar on stderr.
    """

    name: ClassVar[str] = ""

    def __init__(self, *, seed: int | None = 0, progress: bool = False) -> None:
        self.seed = None if seed is None else int(check_real("seed", seed, integer=True))
        if self.seed is not None and self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed!r}")
        self.progress = bool(progress)

    def default_budget(self, n_params: int) -> int:
        """The budget used when none is given, for ``n_params`` tuned parameters."""
        return 100

    def tune(self, objective: Objective, budget: int | None = None) -> TuneResult:
        """Minimise ``objective`` with at most ``budget`` evaluations (default :meth:`default_budget`)."""
        if not isinstance(objective, Objective):
            raise ValueError(f"objective must be an agents.Objective, got {objective!r}")
        b = self.default_budget(objective.dim) if budget is None else check_budget(budget)
        rec = self._recorder(objective, b)
        try:
            extra = self._run(objective, rec) or {}
        except BudgetExhausted:
            extra = {}
        finally:
            rec.close()
        history = extra.pop("history", None) or rec.trials
        return TuneResult(
            method=self.name,
            objective=objective,
            budget=rec.budget,
            seed=self.seed,
            history=history,
            best_index=best_index(history),
            wall_time=rec.elapsed(),
            extra=extra,
        )

    def _recorder(self, objective: Objective, budget: int) -> Recorder:
        return Recorder(objective, budget, progress=self.progress, desc=self.name)

    @abstractmethod
    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any] | None:
        """Spend the recorder's budget; return extra information (``history`` replaces the recorder's)."""


# name -> "module:Class" (imported on demand: optuna and pymoo take a while to import)
TUNERS: dict[str, str] = {
    "grid": "vo_gym.agents.base:GridTuner",
    "ga": "vo_gym.agents.ga:GATuner",
    "tpe": "vo_gym.agents.optuna_tuners:TPETuner",
    "gp": "vo_gym.agents.optuna_tuners:GPTuner",
    "cma": "vo_gym.agents.cma_tuner:CMATuner",
    "nsga2": "vo_gym.agents.pareto:NSGA2Tuner",
}


def tuner_names() -> list[str]:
    return list(TUNERS)


def tuner_class(name: str) -> type[Tuner]:
    if name not in TUNERS:
        raise ValueError(f"unknown method {name!r}; expected one of {', '.join(TUNERS)}")
    module, _, cls = TUNERS[name].partition(":")
    return getattr(importlib.import_module(module), cls)


def get_tuner(name: str, **options: Any) -> Tuner:
    """A tuner by name (``grid, ga, tpe, gp, cma, nsga2``); ``options`` go to its constructor."""
    return tuner_class(name)(**options)


class GridTuner(Tuner):
    """The paper's Algorithm 2 behind the tuner interface: every point of a grid, lowest score wins.

    With lam alone the grid is :func:`vo_gym.core.algorithm2.lambda_grid` over lam's bounds, with
    ``resolution`` (when given; the budget must then hold the whole grid) or ``budget`` points
    (default 101: resolution 0.01 on [0, 1], the values ``vo-gym tune`` has always used). With
    several parameters it is the full factorial grid of ``floor(budget ** (1 / P))`` points per
    axis (log-spaced for log-scale parameters; default 11 per axis). Points are evaluated in
    ascending order (lam varying fastest), so ties go to the smallest lam, as in Algorithm 2.
    Deterministic: the seed is ignored.
    """

    name = "grid"

    def __init__(
        self, *, seed: int | None = None, progress: bool = False, resolution: float | None = None
    ) -> None:
        super().__init__(seed=None, progress=progress)
        self.resolution = None if resolution is None else check_real("resolution", resolution, positive=True)

    def default_budget(self, n_params: int) -> int:
        if n_params == 1 and self.resolution is not None:
            return 1 << 62  # the grid's own size (checked in points())
        return 101 if n_params == 1 else 11**n_params

    def points(self, objective: Objective, budget: int) -> np.ndarray:
        """The grid, ``(N, P)`` with ``N <= budget``."""
        from vo_gym.core.algorithm2 import lambda_grid

        p0 = objective.params[0]
        if objective.dim == 1:
            if self.resolution is not None:
                g = lambda_grid(self.resolution, p0.low, p0.high)
                if len(g) > budget:
                    raise ValueError(
                        f"a grid of resolution {self.resolution} has {len(g)} points, more than the "
                        f"budget of {budget} evaluations: raise --budget or coarsen --resolution"
                    )
                return g[:, None]
            if budget < 2:
                return np.array([[p0.x0]])
            return lambda_grid((p0.high - p0.low) / (budget - 1), p0.low, p0.high)[:budget, None]
        n = int(math.floor(budget ** (1.0 / objective.dim) + 1e-9))
        if n < 2:
            raise ValueError(
                f"a grid over {objective.dim} parameters needs a budget of at least {2**objective.dim} "
                f"(2 points per axis), got {budget}"
            )
        axes = [p.from_unit(np.linspace(0.0, 1.0, n)) for p in objective.params]
        mesh = np.meshgrid(*axes[::-1], indexing="ij")  # the first parameter (lam) varies fastest
        return np.stack([m.reshape(-1) for m in mesh[::-1]], axis=1)

    def _recorder(self, objective: Objective, budget: int) -> Recorder:
        self._points = self.points(objective, budget)
        return Recorder(objective, len(self._points), progress=self.progress, desc=self.name)

    def _run(self, objective: Objective, recorder: Recorder) -> dict[str, Any]:
        pts = self._points
        chunk = 4096
        for i in range(0, len(pts), chunk):
            recorder.evaluate(pts[i : i + chunk])
        return {"grid_points": len(pts)}
