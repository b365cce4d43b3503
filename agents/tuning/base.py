"""The tuner interface: an objective and a budget of evaluations in, a :class:`TuneResult` out.

Every tuner (``grid``, ``ga``, ``tpe``, ``gp``, ``cma``, ``nsga2``) is a :class:`Tuner`::

    from vo_gym.agents import Objective, get_tuner
    from vo_gym.core.paper import DEFAULT_ROBOT, TEST_SCENARIO

    objective = Objective((TEST_SCENARIO,), DEFAULT_ROBOT)  # paper-a3, the paper's first robot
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
import operator
import sys
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vo_gym.agents.tuning.objective import Evaluations, Objective
from vo_gym.core.config import check_real
from vo_gym.core.io import write_text_atomic

__all__ = [
    "Trial",
    "History",
    "TuneResult",
    "Recorder",
    "Tuner",
    "BudgetExhausted",
    "TUNERS",
    "get_tuner",
    "tuner_names",
    "check_budget",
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


#: What an evaluation measured, in the order of the history files' columns (after the parameters): the fields
#: of :class:`Trial` that :meth:`Trial.row` flattens and :class:`History` stores as arrays.
RESULT_FIELDS = ("score", "fitness", "alphapath", "d", "min_safe", "success", "collision", "time", "batch")
_result_values = operator.attrgetter(*RESULT_FIELDS)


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
        success: fraction of the scenarios on which the path succeeded (reached the goal and, unless
            the objective is collision-blind, without a collision).
        collision: fraction of the scenarios on which the path overlapped an obstacle.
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
    collision: float = 0.0

    def row(self) -> dict[str, Any]:
        """A flat dictionary (parameters as columns)."""
        out: dict[str, Any] = {"number": self.number, **self.params}
        out.update(zip(RESULT_FIELDS, _result_values(self)))
        return out


@dataclass
class TuneResult:
    """What a tuner returns.

    Attributes:
        method: the tuner's name.
        objective: what was tuned.
        budget: the budget it was given.
        seed: its seed (``None`` for the grid, which is deterministic).
        history: every evaluation, in order (a :class:`History` or a list of :class:`Trial`).
        best_index: the position in ``history`` of the lowest score (the first on ties).
        wall_time: seconds of the tuning session.
        extra: tuner-specific information (e.g. the Optuna study name, the Pareto front).
    """

    method: str
    objective: Objective
    budget: int
    seed: int | None
    history: Sequence[Trial]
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
        return _column(self.history, "score")

    def column(self, name: str) -> np.ndarray:
        """One field (``score``, ``fitness``, ...) or one parameter (``lam``...) of every evaluation."""
        return _column(self.history, name)

    def best_so_far(self) -> np.ndarray:
        """The running minimum of the score, one value per evaluation."""
        return np.minimum.accumulate(self.scores())

    def evaluations_to(self, target: float) -> int | None:
        """How many evaluations it took until a score ``<= target`` (``None``: never)."""
        hit = np.flatnonzero(self.scores() <= target)
        return int(hit[0]) + 1 if hit.size else None

    def summary(self, *, details: bool = True) -> dict[str, Any]:
        """Plain numbers of the best candidate.

        Keys: ``lambda, fitness, paper_fitness, alphapath, d, min_safe, reached, collided`` (as
        ``vo-gym tune`` prints them; ``fitness`` is the score the tuner minimised, equal to the
        paper's F, ``paper_fitness``, when every scenario succeeded; ``paper_fitness`` is ``inf``
        when a scenario was not reached; ``collided``: the path overlapped an obstacle on some
        scenario), the other tuned parameters under their names, ``success_rate``, ``collisions``
        (``fail`` or ``allow``), ``tuned`` (the tuned parameters' names), ``mode`` (``direct`` or
        ``global-path``, with its ``lookahead`` when it is not tuned), ``method, evaluations, seconds``.
        With ``details`` and one scenario, also ``min_clearance, steps, length`` of its path; with several,
        ``collision_rate`` and ``length_ratio`` (and ``reached`` says whether every scenario's path arrived).
        """
        b = self.best
        out: dict[str, Any] = {
            "lambda": float(b.params["lam"]) if "lam" in b.params else None,  # none for DWA
            "fitness": float(b.score),
            "paper_fitness": float(b.fitness),
            "alphapath": float(b.alphapath),
            "d": float(b.d),
            "min_safe": float(b.min_safe),
            "reached": bool(b.success == 1.0),
            "collided": bool(b.collision > 0),
        }
        for k, v in b.params.items():
            if k != "lam":
                out[k] = float(v)
        if details:
            rows = self.objective.details(b.params)
            if len(rows) == 1:
                r = rows[0]
                for k in ("reached", "min_clearance", "collided", "steps", "length"):
                    out[k] = r[k]
            else:
                out["reached"] = bool(all(r["reached"] for r in rows))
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
        out["tuned"] = list(self.objective.names)
        out["mode"] = self.objective.mode
        if self.objective.guide is not None and "lookahead" not in b.params:
            out["lookahead"] = self.objective.lookahead
        out.update(
            success_rate=float(b.success),
            collisions=self.objective.collisions,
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


class History(Sequence):
    """The evaluations of a tuning session, stored as arrays and read as :class:`Trial` objects.

    A grid of 100,001 lam values makes 100,001 evaluations: building a ``Trial`` for each as it is
    evaluated costs more than the rollouts themselves, so the recorder appends whole batches here and
    a ``Trial`` is made only when one is read (``history[i]``, iteration). :meth:`column` reads one
    field for every evaluation at once.
    """

    FIELDS = RESULT_FIELDS

    def __init__(self, names: Sequence[str], first: int = 0) -> None:
        self.names = tuple(names)
        self.first = int(first)
        self._parts: list[dict[str, np.ndarray]] = []
        self._cache: dict[str, np.ndarray] | None = None
        self._n = 0

    def add(self, ev: Evaluations, time: float, batch: int) -> None:
        """Append the evaluations ``ev`` (made ``time`` seconds into the session, batch ``batch``)."""
        n = len(ev)
        part = {
            "X": np.array(ev.X, dtype=np.float64),
            "score": np.array(ev.score, dtype=np.float64),
            "fitness": np.array(ev.fitness, dtype=np.float64),
            "alphapath": np.array(ev.alphapath, dtype=np.float64),
            "d": np.array(ev.d, dtype=np.float64),
            "min_safe": np.array(ev.min_safe, dtype=np.float64),
            "success": np.array(ev.success, dtype=np.float64),
            "collision": np.array(ev.collision, dtype=np.float64),
            "time": np.full(n, float(time)),
            "batch": np.full(n, int(batch), dtype=np.int64),
        }
        self._parts.append(part)
        self._n += n
        self._cache = None

    def _arrays(self) -> dict[str, np.ndarray]:
        if self._cache is None:
            if self._parts:
                self._cache = {k: np.concatenate([p[k] for p in self._parts]) for k in self._parts[0]}
            else:
                self._cache = {k: np.zeros(0) for k in ("X", *self.FIELDS)}
                self._cache["X"] = np.zeros((0, len(self.names)))
        return self._cache

    def column(self, name: str) -> np.ndarray:
        """One field (``score``, ``fitness``, ...) or one parameter (``lam``...) of every evaluation."""
        a = self._arrays()
        if name in self.names:
            return a["X"][:, self.names.index(name)].copy()
        if name in self.FIELDS:
            return a[name].copy()
        raise ValueError(f"unknown history column {name!r}; expected one of {[*self.names, *self.FIELDS]}")

    def __len__(self) -> int:
        return self._n

    def _trial(self, i: int) -> Trial:
        a = self._arrays()
        return Trial(
            number=self.first + i,
            params={n: float(v) for n, v in zip(self.names, a["X"][i])},
            score=float(a["score"][i]),
            fitness=float(a["fitness"][i]),
            alphapath=float(a["alphapath"][i]),
            d=float(a["d"][i]),
            min_safe=float(a["min_safe"][i]),
            success=float(a["success"][i]),
            time=float(a["time"][i]),
            batch=int(a["batch"][i]),
            collision=float(a["collision"][i]),
        )

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._trial(k) for k in range(*i.indices(self._n))]
        k = int(i)
        if not -self._n <= k < self._n:
            raise IndexError(f"history index {i} out of range for {self._n} evaluations")
        return self._trial(k % self._n)

    def __repr__(self) -> str:
        return f"History({self._n} evaluations of {list(self.names)})"


def _column(history: Sequence[Trial], name: str) -> np.ndarray:
    """One field of every evaluation of a history (a :class:`History` or a list of trials)."""
    if isinstance(history, History):
        return history.column(name)
    if name in History.FIELDS:
        return np.array([getattr(t, name) for t in history], dtype=np.float64)
    return np.array([t.params[name] for t in history], dtype=np.float64)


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
        self.trials = History(objective.names, first=self.done)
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
        self.trials.add(ev, t, self.batches)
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


def best_index(history: Sequence[Trial]) -> int:
    """The lowest score's position (first on ties)."""
    if not len(history):
        raise ValueError("the tuner made no evaluation")
    return int(np.argmin(_column(history, "score")))


class Tuner(ABC):
    """A tuner of an :class:`~vo_gym.agents.tuning.objective.Objective`.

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

    def evaluations(self, objective: Objective, budget: int) -> int:
        """The most evaluations :meth:`tune` makes with ``budget`` (the budget itself, unless the tuner's
        own rule makes fewer): what its work is estimated from before it starts."""
        return int(budget)

    def tune(self, objective: Objective, budget: int | None = None) -> TuneResult:
        """Minimise ``objective`` with at most ``budget`` evaluations (default :meth:`default_budget`)."""
        if not isinstance(objective, Objective):
            raise ValueError(f"objective must be an agents.Objective, got {objective!r}")
        b = self.default_budget(objective.dim) if budget is None else check_budget(budget)
        objective.check_work(self.evaluations(objective, b), f"a {self.name} tuning")
        rec = self._recorder(objective, b)
        try:
            extra = self._run(objective, rec) or {}
        except BudgetExhausted:
            extra = {}
        finally:
            rec.close()
        history = extra.pop("history", None)
        if history is None or not len(history):
            history = rec.trials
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


# name -> "module:Class", imported on demand (each tuner module imports this one)
TUNERS: dict[str, str] = {
    "grid": "vo_gym.agents.tuning.grid:GridTuner",
    "ga": "vo_gym.agents.tuning.ga:GATuner",
    "tpe": "vo_gym.agents.tuning.tpe:TPETuner",
    "gp": "vo_gym.agents.tuning.gp:GPTuner",
    "cma": "vo_gym.agents.tuning.cmaes:CMATuner",
    "nsga2": "vo_gym.agents.tuning.nsga2:NSGA2Tuner",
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
