"""The lam table: the optimal lam (and its fitness terms) for every robot configuration of a grid.

:func:`make_table` tunes every combination of diameters x steps x margins with one tuner and writes:

- ``FILE.csv``, one row per combination; it is also the run's journal: each row is appended as one
  complete line by a single ``write`` followed by ``fsync``, as soon as it is computed, so a run
  killed at any moment keeps every finished row (a torn last line, from a crash inside the write,
  is cut off on the next start);
- ``FILE.meta.json``, the run's settings (written atomically at the start): a later run on the same
  ``FILE`` with the same settings resumes, computing only the combinations not in the CSV yet
  (none twice); with other settings it refuses and names the difference;
- when every row is there, ``FILE.csv`` rewritten sorted (temporary file + ``os.replace``),
  ``FILE.json`` (settings and rows) and the heatmap ``FILE.png``.

The combinations run in parallel: local worker processes (``workers``, spawned) by default, or Ray
tasks (``ray="local"`` starts a local Ray instance with ``workers`` CPUs; any other value is the
address of a running cluster, whose nodes must have vo-gym installed). Only the parent process
writes, holding an exclusive lock on the journal. Every row is computed by :func:`tune_row` from its
task alone, so local and Ray runs give the same table (the ``seconds`` column aside).

Batches. With the grid method on one scenario with lam alone (the default table), the rows are
computed by :func:`tune_rows` in batches instead: the grids of as many rows as fit the planner's chunk
(``WorkLimits().chunk`` paths; 162 rows of 101 points) in one
:func:`vo_gym.core.algorithm2.algorithm2_batch` rollout, whose rows equal the per-row rollouts bit for bit,
so the table is the same cell for cell. A batch's rows are journalled together when it ends, as
complete lines in one ``write`` and one ``fsync`` (a run killed mid-batch loses that batch only, a
torn last line is cut as above, and the run resumes as above).

Step larger than the radius. The paper assumes ``step <= radius`` (its assumption 4;
:class:`vo_gym.core.config.StepSizeWarning`). Such combinations are kept by default, with
``step_le_radius = False`` in their row and one warning for all of them; ``skip_step_over_radius``
leaves them out of the table instead.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from vo_gym.agents.base import check_budget, get_tuner, json_number, tuner_class, write_text_atomic
from vo_gym.agents.objective import Objective, make_robot

from vo_gym.core.config import StepSizeWarning, check_real

__all__ = [
    "TableSpec",
    "make_table",
    "tune_row",
    "tune_rows",
    "batched_grid",
    "parse_values",
    "read_rows",
    "plot_heatmap",
    "COLUMNS",
]

#: The CSV columns, in order (the tuned eta/rho0 columns follow ``lambda`` when tuned).
BASE_COLUMNS = [
    "diameter",
    "step",
    "margin",
    "radius",
    "step_le_radius",
    "method",
    "seed",
    "lambda",
    "fitness",
    "alphapath",
    "d",
    "min_safe",
    "min_clearance",
    "reached",
    "success_rate",
    "collided",
    "steps",
    "length",
    "evaluations",
    "seconds",
]
COLUMNS = BASE_COLUMNS


#: The most values an axis (``--diameters``, ``--steps``, ``--margins``) may list, and the most
#: combinations a table may hold. Raise them (``vo_gym.agents.table.MAX_AXIS_VALUES = ...``) to go beyond.
MAX_AXIS_VALUES: int = 10_000
MAX_COMBINATIONS: int = 1_000_000


def parse_values(text: str | Sequence[float], name: str) -> list[float]:
    """Values of a table axis: ``0.3,0.4`` or ``START:STOP:STEP`` (STOP included), each > 0
    (margins >= 0); duplicates are dropped, the order kept. At most :data:`MAX_AXIS_VALUES` values;
    a range is counted before it is expanded."""
    if isinstance(text, str):
        text = text.strip()
        if not text:
            raise ValueError(f"--{name} must list at least one value, got an empty string")
        vals: list[float] = []
        for part in text.split(","):
            part = part.strip()
            if not part:
                raise ValueError(f"--{name}: empty item in {text!r}")
            try:
                if ":" in part:
                    a, b, c = (float(x) for x in part.split(":"))
                    if not c > 0:
                        raise ValueError(f"--{name}: the STEP of {part!r} must be > 0")
                    if b < a:
                        raise ValueError(f"--{name}: the range {part!r} is empty (STOP < START)")
                    if not (math.isfinite(a) and math.isfinite(b)):
                        raise ValueError(f"--{name}: START and STOP of {part!r} must be finite")
                    count = (b - a) / c + 1e-9
                    if not count < MAX_AXIS_VALUES - len(vals):
                        raise ValueError(
                            f"--{name}: the range {part!r} has {math.floor(count) + 1:.4g} values, more than the cap "
                            f"of {MAX_AXIS_VALUES} per axis (vo_gym.agents.table.MAX_AXIS_VALUES): use a larger STEP, "
                            "or raise the cap to go beyond it"
                        )
                    n = int(math.floor(count)) + 1
                    vals.extend(round(a + c * k, 10) for k in range(n))
                else:
                    vals.append(float(part))
            except ValueError as exc:
                if str(exc).startswith(f"--{name}"):
                    raise
                raise ValueError(
                    f"--{name} expects numbers separated by commas or START:STOP:STEP, got {part!r}"
                ) from None
    else:
        vals = [float(v) for v in text]
    if not vals:
        raise ValueError(f"--{name} must list at least one value, got none")
    if len(vals) > MAX_AXIS_VALUES:
        raise ValueError(
            f"--{name} lists {len(vals)} values, more than the cap of {MAX_AXIS_VALUES} per axis "
            "(vo_gym.agents.table.MAX_AXIS_VALUES): list fewer, or raise the cap to go beyond it"
        )
    for v in vals:
        check_real(name, v, nonnegative=name == "margins", positive=name != "margins")
    return list(dict.fromkeys(vals))  # duplicates dropped in one pass, the first occurrence kept


@dataclass(frozen=True)
class TableSpec:
    """Everything that defines a table (and must match for a resume)."""

    diameters: tuple[float, ...]
    steps: tuple[float, ...]
    margins: tuple[float, ...]
    method: str
    objective: Objective  # its robot is a placeholder: each row sets its own
    budget: int | None = None
    seed: int = 0
    skip_step_over_radius: bool = False
    tuner_options: tuple[tuple[str, Any], ...] = ()

    def combos(self) -> list[tuple[float, float, float]]:
        n = len(self.diameters) * len(self.steps) * len(self.margins)
        if n > MAX_COMBINATIONS:
            raise ValueError(
                f"the table has {n} combinations (diameters x steps x margins), more than the cap of "
                f"{MAX_COMBINATIONS} (vo_gym.agents.table.MAX_COMBINATIONS): list fewer values, or raise "
                "the cap to go beyond it"
            )
        out = []
        for d in self.diameters:
            for s in self.steps:
                for m in self.margins:
                    if self.skip_step_over_radius and s > 0.5 * d:
                        continue
                    out.append((d, s, m))
        return out

    def settings(self) -> dict[str, Any]:
        desc = self.objective.describe()
        desc.pop("robot")
        return {
            "diameters": list(self.diameters),
            "steps": list(self.steps),
            "margins": list(self.margins),
            "method": self.method,
            "budget": self.budget,
            "seed": self.seed,
            "skip_step_over_radius": self.skip_step_over_radius,
            "tuner_options": dict(self.tuner_options),
            "objective": desc,
        }

    def columns(self) -> list[str]:
        extra = [n for n in self.objective.names if n != "lam"]
        i = BASE_COLUMNS.index("lambda") + 1
        return BASE_COLUMNS[:i] + extra + BASE_COLUMNS[i:]


def _key(d: float, s: float, m: float) -> tuple[float, float, float]:
    return (float(d), float(s), float(m))


def tune_row(task: dict[str, Any]) -> dict[str, Any]:
    """Tune one combination (runs in a worker process or a Ray task); returns its table row."""
    d, s, m = task["combo"]
    robot = make_robot(d, s, m, warn=False)
    objective: Objective = task["objective"].with_robot(robot)
    opts = dict(task["tuner_options"])
    if task["method"] != "grid":
        opts["seed"] = task["seed"]
    tuner = get_tuner(task["method"], progress=False, **opts)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StepSizeWarning)
        res = tuner.tune(objective, task["budget"])
        summ = res.summary()
    seed = task["seed"] if task["method"] != "grid" else None
    return _row(task, robot, seed, summ, res.n_evaluations, time.perf_counter() - t0)


def _row(task: dict[str, Any], robot, seed: int | None, summ: dict[str, Any], evaluations: int, seconds: float) -> dict[str, Any]:
    """The table row of ``task``'s combination from its tuned result's summary ``summ``."""
    d, s, m = task["combo"]
    row: dict[str, Any] = {
        "diameter": d,
        "step": s,
        "margin": m,
        "radius": robot.radius,
        "step_le_radius": s <= robot.radius,
        "method": task["method"],
        "seed": seed,
    }
    row["lambda"] = summ["lambda"]
    for n in task["objective"].names:
        if n != "lam":
            row[n] = summ[n]
    for k in ("fitness", "alphapath", "d", "min_safe"):
        row[k] = summ[k]
    row["min_clearance"] = summ.get("min_clearance", summ["min_safe"] + m)
    row["reached"] = summ["reached"]
    row["success_rate"] = summ["success_rate"]
    row["collided"] = summ.get("collided", summ.get("collision_rate", 0.0) > 0)
    row["steps"] = summ.get("steps")
    row["length"] = summ.get("length")
    row["evaluations"] = evaluations
    row["seconds"] = round(seconds, 4)
    return row


def _grid_lams(task: dict[str, Any]) -> tuple[float, np.ndarray] | None:
    """``(resolution, grid)`` when the grid tuner of ``task`` evaluates Algorithm 2's grid
    (:func:`vo_gym.core.algorithm2.lambda_grid` over [0, 1]) on one scenario with lam alone; else None."""
    from vo_gym.agents.grid import GridTuner

    from vo_gym.core.algorithm2 import lambda_grid

    objective: Objective = task["objective"]
    if task["method"] != "grid" or objective.dim != 1 or len(objective.scenarios) != 1:
        return None
    p0 = objective.params[0]
    if (p0.low, p0.high) != (0.0, 1.0):
        return None
    tuner = GridTuner(**dict(task["tuner_options"]))
    budget = tuner.default_budget(1) if task["budget"] is None else task["budget"]
    points = tuner.points(objective, budget)[:, 0]
    if tuner.resolution is not None:
        r = tuner.resolution
    elif budget >= 2:
        r = 1.0 / (budget - 1)
    else:
        return None
    grid = lambda_grid(r)
    return (r, grid) if np.array_equal(grid, points) else None


def batched_grid(spec: TableSpec) -> bool:
    """Whether :func:`make_table` computes the rows of ``spec`` in batches (:func:`tune_rows`): the
    grid method on one scenario with lam alone, over [0, 1]."""
    if spec.method != "grid":
        return False
    task = {"objective": spec.objective, "method": spec.method, "budget": spec.budget,
            "tuner_options": spec.tuner_options}  # fmt: skip
    return _grid_lams(task) is not None


def _rows_per_batch(grid_points: int) -> int:
    """Rows of one :func:`tune_rows` batch: as many grids as fit the planner's chunk (``WorkLimits().chunk``)."""
    from vo_gym.core.planner import WorkLimits

    return max(1, WorkLimits().chunk // grid_points)


def tune_rows(tasks: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of several grid tasks (one :func:`~vo_gym.core.algorithm2.algorithm2_batch` rollout for all
    of them), equal cell for cell to :func:`tune_row`'s (the ``seconds`` column aside: each row gets
    an equal share of the batch's time).

    Every task must be one that :func:`batched_grid` accepts, with the same objective, budget and
    options (the tasks of one table); the others go to :func:`tune_row`, one by one. The best lam of a
    row is the grid tuner's: the lowest score of the objective (its penalised F, with its penalty and
    collision rule; ties to the smallest lam), among every lam, failures included.
    """
    from vo_gym.core.algorithm2 import algorithm2_batch, penalised_fitness

    tasks = list(tasks)
    if not tasks:
        return []
    first = _grid_lams(tasks[0])
    if first is None:
        return [tune_row(t) for t in tasks]
    resolution, grid = first
    t0 = time.perf_counter()
    objective: Objective = tasks[0]["objective"]
    robots = []
    for t in tasks:
        d, s, m = t["combo"]
        robot = make_robot(d, s, m, warn=False)
        objective.with_robot(robot)  # the objective's own checks (the start clear of obstacles)
        robots.append(robot)
    G = grid.size
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StepSizeWarning)
        batch = algorithm2_batch(
            robots, objective.scenarios[0], resolution=resolution, field=objective.field,
            fitness=objective.fitness, planner=objective.planner,
            collision_blind=objective.collisions == "allow", record_paths=False,
        )  # fmt: skip
    res = batch.rollout
    score = penalised_fitness(res, objective.penalty, objective.collisions).reshape(len(tasks), G)
    best = np.argmin(score, axis=1) + G * np.arange(len(tasks))  # the first minimum: the smallest lam
    share = (time.perf_counter() - t0) / len(tasks)
    rows = []
    for t, robot, j in zip(tasks, robots, best.tolist()):
        summ = res.summary(j)
        ok = bool(res.reached[j]) and (objective.collisions == "allow" or not bool(res.collided[j]))
        # the grid tuner's lam and score (the penalised F), not the rollout's raw fitness
        summ.update({"lambda": float(grid[j % G]), "fitness": float(score.flat[j]), "success_rate": 1.0 if ok else 0.0})
        rows.append(_row(t, robot, None, summ, G, share))
    return rows


# -- the journal -----------------------------------------------------------------------------------
def _format(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


_BOOLEANS = {"true": True, "false": False}


def _parse(col: str, text: str) -> Any:
    """One CSV cell of column ``col`` (raises ``ValueError`` saying what was expected)."""
    if text == "":
        return None
    if col in ("step_le_radius", "reached", "collided"):
        if text not in _BOOLEANS:
            raise ValueError(f"column {col!r} must be true or false, got {text!r}")
        return _BOOLEANS[text]
    if col in ("method",):
        return text
    try:
        if col in ("seed", "steps", "evaluations"):
            return int(text)
        return float(text)
    except ValueError:
        kind = "a whole number" if col in ("seed", "steps", "evaluations") else "a number"
        raise ValueError(f"column {col!r} must be {kind}, got {text!r}") from None


def _line(columns: Sequence[str], row: dict[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_format(row.get(c)) for c in columns])
    return buf.getvalue()


def read_rows(path: str | Path, columns: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The complete rows of a table CSV (a torn last line is ignored)."""
    text = Path(path).read_text(encoding="utf-8")
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        return []
    header = lines[0]
    if columns is not None and header != list(columns):
        raise ValueError(
            f"{str(path)!r} has the columns {header}, expected {list(columns)}: it was made by another "
            "version or with other --params; use another --out"
        )
    rows = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line:
            continue
        if len(line) != len(header):
            raise ValueError(
                f"{str(path)!r}, line {lineno}: {len(line)} fields, expected {len(header)} (the header's): "
                "the file is corrupt; delete the line or use another --out"
            )
        try:
            rows.append({c: _parse(c, v) for c, v in zip(header, line)})
        except ValueError as exc:
            raise ValueError(f"{str(path)!r}, line {lineno}: {exc}: the file is corrupt; fix the line or use another --out") from None
    return rows


class _Journal:
    """The CSV as an append-only journal of complete lines (see the module docstring)."""

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = path
        self.columns = columns
        self.fd = -1

    def lock(self) -> bool:
        """Create (if needed) and lock the file; return whether it held data before."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        try:
            import fcntl

            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            self.fd = -1
            raise ValueError(f"{str(self.path)!r} is being written by another vo-gym table run") from None
        except ImportError:  # pragma: no cover - not POSIX
            pass
        return os.fstat(self.fd).st_size > 0

    def open(self) -> list[dict[str, Any]]:
        """Cut a torn last line, write the header if new; return the rows there (after :meth:`lock`)."""
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            os.ftruncate(self.fd, data.rfind(b"\n") + 1)
            data = data[: data.rfind(b"\n") + 1]
        if not data:
            self._write(_line(self.columns, dict(zip(self.columns, self.columns))))
            return []
        return read_rows(self.path, self.columns)

    def _write(self, text: str) -> None:
        os.write(self.fd, text.encode("utf-8"))
        os.fsync(self.fd)

    def append(self, row: dict[str, Any]) -> None:
        self._write(_line(self.columns, row))

    def append_many(self, rows: Sequence[dict[str, Any]]) -> None:
        """Several complete lines in one ``write`` and one ``fsync`` (a batch's rows, computed together)."""
        if rows:
            self._write("".join(_line(self.columns, r) for r in rows))

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def _paths(out: str | Path) -> tuple[Path, Path, Path, Path]:
    p = Path(out)
    base = p.with_suffix("") if p.suffix.lower() in (".csv", ".json", ".png") else p
    return (
        base.with_suffix(".csv"),
        base.with_suffix(".json"),
        base.with_suffix(".png"),
        base.with_name(base.name + ".meta.json"),
    )


def _check_meta(meta_path: Path, settings: dict[str, Any], csv_exists: bool) -> None:
    if meta_path.exists():
        old = json.loads(meta_path.read_text(encoding="utf-8"))
        if old != json.loads(json.dumps(settings)):
            diff = sorted(
                k for k in set(old) | set(settings) if old.get(k) != json.loads(json.dumps(settings)).get(k)
            )
            raise ValueError(
                f"the table {str(meta_path.with_name(meta_path.name[: -len('.meta.json')]))!r} was started with "
                f"other settings (they differ in {', '.join(diff)}): use another --out, or delete its files to start again"
            )
    elif csv_exists:
        raise ValueError(f"{str(meta_path)!r} is missing next to an existing table CSV: use another --out")
    else:
        write_text_atomic(meta_path, json.dumps(settings, indent=1, sort_keys=True))


def _check_rows(csv_path: Path, rows: list[dict[str, Any]], spec: TableSpec) -> None:
    """Every row of the journal must have been computed with this table's method and seed."""
    seed = spec.seed if spec.method != "grid" else None
    for r in rows:
        if r["method"] != spec.method or r["seed"] != seed:
            raise ValueError(
                f"{str(csv_path)!r} holds a row computed with method {r['method']!r} and seed {r['seed']!r}, "
                f"not {spec.method!r} and {seed!r}: use another --out, or delete its files to start again"
            )


def make_table(
    spec: TableSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = False,
    plot: bool = True,
    log=None,
    batch: bool = True,
) -> dict[str, Any]:
    """Compute (or finish) the table of ``spec`` into ``out`` (see the module docstring).

    ``batch`` (default): with the grid method on one scenario with lam alone (:func:`batched_grid`),
    the rows are computed in batches by :func:`tune_rows`, each one batched rollout of as many rows'
    grids as fit the planner's chunk (``WorkLimits().chunk`` paths), in this process unless the table
    holds more than :data:`PARALLEL_MIN_PATHS` paths; each batch's rows are journalled as it ends.
    The rows equal :func:`tune_row`'s (``batch=False``, one tuner per row) cell for cell, ``seconds``
    aside.

    Returns ``{"rows": [...], "computed": k, "resumed": j, "csv": ..., "json": ..., "png": ...}``.
    """
    tuner_class(spec.method)  # a clear error for an unknown method, before anything is written
    if spec.budget is not None:
        check_budget(spec.budget)
    # the tuner's own checks (options, the grid's size) before anything is written, too
    probe = get_tuner(spec.method, progress=False, **dict(spec.tuner_options))
    if spec.method == "grid":
        probe.points(spec.objective, probe.default_budget(spec.objective.dim) if spec.budget is None else spec.budget)
    combos = spec.combos()
    if not combos:
        raise ValueError(
            "no combination to compute: every step exceeds the radius and --skip-step-over-radius is set"
        )
    if workers is None:
        nw = os.cpu_count() or 1
    else:
        nw = int(check_real("workers", workers, positive=True, integer=True))
    log = log or (lambda msg: print(msg, file=sys.stderr))
    over = [c for c in combos if c[1] > 0.5 * c[0]]
    if over:
        log(
            f"warning: {len(over)} of {len(combos)} combinations have a step larger than the radius (the paper "
            "assumes step <= radius); they are kept with step_le_radius=false (--skip-step-over-radius leaves them out)"
        )
    csv_path, json_path, png_path, meta_path = _paths(out)
    columns = spec.columns()
    settings = spec.settings()
    journal = _Journal(csv_path, columns)
    # The lock comes first: a second run cannot write its settings or its rows while this one holds it.
    had_rows = journal.lock()
    try:
        _check_meta(meta_path, settings, had_rows)
        existing = journal.open()
        _check_rows(csv_path, existing, spec)
        done = {_key(r["diameter"], r["step"], r["margin"]) for r in existing}
        wanted = {_key(*c) for c in combos}
        stray = done - wanted
        if stray:
            raise ValueError(
                f"{str(csv_path)!r} holds rows not in this table ({sorted(stray)[:3]}...): use another --out"
            )
        todo = [c for c in combos if _key(*c) not in done]
        if existing:
            log(f"resuming {csv_path}: {len(existing)} rows already written, {len(todo)} to compute")
        tasks = [
            {
                "combo": c,
                "objective": spec.objective,
                "method": spec.method,
                "budget": spec.budget,
                "seed": spec.seed,
                "tuner_options": spec.tuner_options,
            }
            for c in todo
        ]
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=len(combos),
                initial=len(existing),
                desc="table",
                unit="row",
                file=sys.stderr,
                leave=False,
            )

        def write(row: dict[str, Any]) -> None:
            journal.append(row)
            if bar is not None:
                bar.update(1)

        def write_all(rows_: list[dict[str, Any]]) -> None:
            journal.append_many(rows_)
            if bar is not None:
                bar.update(len(rows_))

        try:
            if tasks and batch and batched_grid(spec):
                G = _grid_lams(tasks[0])[1].size  # type: ignore[index]
                per = _rows_per_batch(G)
                batches = [tasks[i : i + per] for i in range(0, len(tasks), per)]
                if ray is not None:
                    _run_ray(batches, write_all, ray, nw, fn=tune_rows)
                elif nw == 1 or len(batches) == 1 or len(tasks) * G < PARALLEL_MIN_PATHS:
                    for b in batches:
                        write_all(tune_rows(b))
                else:
                    _run_processes(batches, write_all, nw, fn=tune_rows)
            elif tasks:
                if ray is not None:
                    _run_ray(tasks, write, ray, nw)
                elif nw == 1 or len(tasks) == 1:
                    for t in tasks:
                        write(tune_row(t))
                else:
                    _run_processes(tasks, write, nw)
        finally:
            if bar is not None:
                bar.close()
        rows = read_rows(csv_path, columns)
    finally:
        journal.close()
    order = {_key(*c): i for i, c in enumerate(combos)}
    rows.sort(key=lambda r: order[_key(r["diameter"], r["step"], r["margin"])])
    keys = [_key(r["diameter"], r["step"], r["margin"]) for r in rows]
    if len(set(keys)) != len(keys):  # pragma: no cover - guarded by the single locked writer
        raise ValueError(f"{str(csv_path)!r} holds duplicate rows")
    write_text_atomic(
        csv_path, "".join([_line(columns, dict(zip(columns, columns)))] + [_line(columns, r) for r in rows])
    )
    payload = {
        "settings": settings,
        "columns": columns,
        "rows": [{k: (json_number(v) if isinstance(v, float) else v) for k, v in r.items()} for r in rows],
    }
    write_text_atomic(json_path, json.dumps(payload, indent=1))
    result = {
        "rows": rows,
        "computed": len(todo),
        "resumed": len(existing),
        "csv": str(csv_path),
        "json": str(json_path),
    }
    if plot:
        plot_heatmap(rows, png_path, title=f"lam* ({spec.method}, {spec.objective.scenario_label})")
        result["png"] = str(png_path)
    return result


#: Batched grid tables (see :func:`make_table`) of fewer paths (rows x grid points) than this run in the
#: calling process: spawning workers costs more than rolling out about a million paths on one core.
PARALLEL_MIN_PATHS: int = 1 << 20

#: How often (seconds) a worker's watchdog checks that its parent is alive.
WATCHDOG_SECONDS = 0.5


def _die_with_parent(parent: int) -> None:
    """Worker initializer: end this process when the parent ``parent`` dies (SIGTERM, SIGKILL...).

    On Linux the kernel delivers SIGTERM on the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    everywhere, a daemon thread polls ``os.getppid()`` and exits the process once it changes
    (the orphan is re-parented), which also covers a parent that died before the prctl call.
    """
    import signal
    import threading

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(WATCHDOG_SECONDS)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="vo-gym-parent-watchdog", daemon=True).start()


def _run_processes(tasks: list[Any], write, workers: int, fn=None) -> None:
    """``fn(task)`` (default :func:`tune_row`) of every task in spawned worker processes; ``write`` each result."""
    fn = tune_row if fn is None else fn
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    with ProcessPoolExecutor(
        max_workers=min(workers, len(tasks)),
        mp_context=mp.get_context("spawn"),
        initializer=_die_with_parent,
        initargs=(os.getpid(),),
    ) as pool:
        pending = {pool.submit(fn, t) for t in tasks}
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    write(f.result())
        except BaseException:
            for f in pending:
                f.cancel()
            raise


def _run_ray(tasks: list[Any], write, address: str, workers: int, fn=None) -> None:
    """``fn(task)`` (default :func:`tune_row`) of every task as Ray tasks; ``write`` each result."""
    fn = tune_row if fn is None else fn
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ValueError("--ray needs Ray: pip install 'vo-gym[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
        else:
            try:
                ray.init(address=address, log_to_driver=False, logging_level="ERROR")
            except Exception as exc:
                raise ValueError(f"cannot connect to the Ray cluster at {address!r}: {exc}") from exc
    try:
        remote = ray.remote(fn)
        refs = [remote.remote(t) for t in tasks]
        try:
            while refs:
                ready, refs = ray.wait(refs, num_returns=1)
                write(ray.get(ready[0]))
        except BaseException:
            for r in refs:
                ray.cancel(r, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def plot_heatmap(rows: Iterable[dict[str, Any]], path: str | Path, *, title: str = "lam*") -> Path:
    """lam* as colour over (margin, diameter), one panel per step; each cell prints lam* and F*.

    Cells whose step exceeds the radius are marked with a hatch; missing combinations stay blank.
    """
    from vo_gym.sim.plotting import require_matplotlib, save_figure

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
