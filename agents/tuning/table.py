"""The lam table: the optimal lam (and its fitness terms) for every robot configuration of a grid.

:func:`make_table` tunes every combination of diameters x steps x margins with one tuner and writes:

- ``FILE.csv``, one row per combination; it is also the run's journal: each row is appended as one
  complete line by a single ``write`` followed by ``fsync``, as soon as it is computed, so a run
  killed at any moment keeps every finished row (a torn last line, from a crash inside the write,
  is cut off on the next start);
- ``FILE.meta.json``, the run's settings (written atomically with the first row): a later run on the
  same ``FILE`` with the same settings resumes, computing only the combinations not in the CSV yet
  (none twice); with other settings it refuses and names the difference (unless the table has no row
  yet, or ``overwrite``). This file is what makes the four files the table's own; any other existing
  file of these names is refused unless ``overwrite``. ``FILE`` is a stem taken literally
  (``lam_0.1`` gives ``lam_0.1.csv``; :func:`vo_gym.agents.tuning.journal.table_files`). Nothing is
  written before the first row: a run that fails or is interrupted before it leaves no file;
- when every row is there, ``FILE.csv`` rewritten sorted (temporary file + ``os.replace``),
  ``FILE.json`` (settings and rows) and the heatmap ``FILE.png``.

The journal and the settings file are :mod:`vo_gym.agents.tuning.journal`'s, the heatmap
:func:`vo_gym.agents.tuning.plots.plot_heatmap`.

The combinations run in parallel: local worker processes (``workers``, :func:`vo_gym.agents.pool.run_tasks`,
which end with their parent, and on an interrupt hand over every row already finished) by default, or Ray
tasks (``ray="local"`` starts a local Ray instance with ``workers`` CPUs; any other value is the
address of a running cluster, whose nodes must have vo-gym installed, probed before anything is
written: :func:`probe_ray_address`). Only the parent process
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

import json
import math
import os
import socket
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vo_gym.agents.pool import MAX_WORKERS, SIGNAL_POLL_SECONDS, check_workers, run_tasks
from vo_gym.agents.tuning.base import check_budget, get_tuner, json_number, tuner_class
from vo_gym.agents.tuning.grid import GridTuner
from vo_gym.agents.tuning.journal import (
    Journal,
    csv_line,
    read_rows,
    read_settings,
    settings_difference,
    table_files,
)
from vo_gym.agents.tuning.objective import Objective, check_path_steps, make_robot, path_steps
from vo_gym.agents.tuning.plots import plot_heatmap
from vo_gym.core.algorithm2 import algorithm2_batch, lambda_grid, penalised_fitness
from vo_gym.core.config import StepSizeWarning, check_real
from vo_gym.core.io import ExistingFileError, check_new_files, check_out, write_text_atomic
from vo_gym.core.planner import WorkLimits

__all__ = [
    "TableSpec",
    "make_table",
    "tune_row",
    "tune_rows",
    "batched_grid",
    "parse_values",
    "BASE_COLUMNS",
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


#: The most values an axis (``--diameters``, ``--steps``, ``--margins``) may list, and the most
#: combinations a table may hold. Raise them (``vo_gym.agents.tuning.table.MAX_AXIS_VALUES = ...``)
#: to go beyond.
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
                            f"--{name}: the range {part!r} has {math.floor(count) + 1:.4g} values, more than "
                            f"the cap of {MAX_AXIS_VALUES} per axis "
                            "(vo_gym.agents.tuning.table.MAX_AXIS_VALUES): use a larger STEP, or raise the "
                            "cap to go beyond it"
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
            "(vo_gym.agents.tuning.table.MAX_AXIS_VALUES): list fewer, or raise the cap to go beyond it"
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
                f"{MAX_COMBINATIONS} (vo_gym.agents.tuning.table.MAX_COMBINATIONS): list fewer values, or "
                "raise the cap to go beyond it"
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


def _row(
    task: dict[str, Any], robot, seed: int | None, summ: dict[str, Any], evaluations: int, seconds: float
) -> dict[str, Any]:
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
    """Rows of one :func:`tune_rows` batch: as many grids as fit the chunk ``WorkLimits().chunk``."""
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
            collision_blind=objective.collisions == "allow", record_paths=False, guide=objective.guide,
            lookahead=objective.lookahead, search=objective.search,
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
        summ.update(
            {
                "lambda": float(grid[j % G]),
                "fitness": float(score.flat[j]),
                "success_rate": 1.0 if ok else 0.0,
            }
        )
        rows.append(_row(t, robot, None, summ, G, share))
    return rows


def _check_rows(csv_path: Path, rows: list[dict[str, Any]], spec: TableSpec) -> None:
    """Every row of the journal must have been computed with this table's method and seed."""
    seed = spec.seed if spec.method != "grid" else None
    for r in rows:
        if r["method"] != spec.method or r["seed"] != seed:
            raise ValueError(
                f"{str(csv_path)!r} holds a row computed with method {r['method']!r} and seed {r['seed']!r}, "
                f"not {spec.method!r} and {seed!r}: use another --out, or delete its files to start again"
            )


def _claim_files(
    journal: Journal, meta_path: Path, others: Sequence[Path], settings: dict[str, Any], overwrite: bool
) -> bool:
    """Whether the table starts afresh (``True``) or resumes the rows in its journal (``False``);
    refuses to take files that are not the table's own (``others``: the JSON and the heatmap it will
    write).

    The table's files are its own when its settings file ``FILE.meta.json`` holds the same settings
    (a resume, or a finished table run again); a table with other settings but no row yet (a run
    stopped before its first row) is replaced; any other existing file is refused unless
    ``overwrite``.
    """
    old = read_settings(meta_path)
    if old is not None:
        diff = settings_difference(old, settings)
        if not diff:
            return False
        if journal.complete_rows() > 0 and not overwrite:
            raise ExistingFileError(
                f"the table {str(meta_path)[: -len('.meta.json')]!r} was started with other settings (they "
                f"differ in {', '.join(diff)}): use another --out, or pass --overwrite to start it again"
            )
        check_new_files(others, overwrite=overwrite)
        return True
    if journal.complete_rows() > 0 or (not journal.created and journal.path.stat().st_size > 0):
        if not overwrite:
            raise ExistingFileError(
                f"{str(journal.path)!r} exists without the table's settings file {str(meta_path)!r}: it is "
                "not a table of vo-gym's to resume; use another --out, or pass --overwrite to replace it"
            )
    check_new_files(others, overwrite=overwrite)
    return True


def make_table(
    spec: TableSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    ray: str | None = None,
    progress: bool = False,
    plot: bool = True,
    log: Callable[[str], None] | None = None,
    batch: bool = True,
    overwrite: bool = False,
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
    check_out(out)
    tuner_class(spec.method)  # a clear error for an unknown method, before anything is written
    if spec.budget is not None:
        check_budget(spec.budget)
    # the tuner's own checks (options, the grid's size) before anything is written, too
    probe = get_tuner(spec.method, progress=False, **dict(spec.tuner_options))
    if spec.method == "grid":
        probe.points(
            spec.objective, probe.default_budget(spec.objective.dim) if spec.budget is None else spec.budget
        )
    combos = spec.combos()
    if not combos:
        raise ValueError(
            "no combination to compute: every step exceeds the radius and --skip-step-over-radius is set"
        )
    # the work of the heaviest row (the smallest step), before anything is written
    d, s, m = min(combos, key=lambda c: c[1])
    evaluations = probe.evaluations(
        spec.objective, probe.default_budget(spec.objective.dim) if spec.budget is None else spec.budget
    )
    steps, largest = path_steps(
        spec.objective.scenarios, make_robot(d, s, m, warn=False), spec.objective.planner, evaluations
    )
    check_path_steps(
        steps,
        f"a row of the table (step {s:g})",
        f" ({evaluations} evaluations x {len(spec.objective.scenarios)} scenarios, step budgets up to "
        f"{largest})",
        "fewer evaluations (--budget, a coarser --resolution), fewer scenarios or larger steps",
    )
    if workers is None:
        nw = min(os.cpu_count() or 1, MAX_WORKERS)  # (a machine of more cores: the cap)
    else:
        nw = check_workers(workers)
    log = log or (lambda msg: print(msg, file=sys.stderr))
    over = [c for c in combos if c[1] > 0.5 * c[0]]
    if over:
        log(
            f"warning: {len(over)} of {len(combos)} combinations have a step larger than the radius (the "
            "paper assumes step <= radius); they are kept with step_le_radius=false "
            "(--skip-step-over-radius leaves them out)"
        )
    if ray is not None:  # before anything is written: Ray is there, and so is the cluster
        _ray_module()
        if ray != "local":
            probe_ray_address(ray)
    csv_path, json_path, png_path, meta_path = table_files(out)
    columns = spec.columns()
    settings = spec.settings()
    journal = Journal(csv_path, columns)
    # The lock comes first: a second run cannot write its settings or its rows while this one holds it.
    journal.lock()
    wrote_settings: list[Path] = []
    try:
        others = (json_path, png_path) if plot else (json_path,)
        fresh = _claim_files(journal, meta_path, others, settings, overwrite)
        existing = journal.open(fresh=fresh)
        if journal.fresh:  # a new table: its settings are written with its first row, not before

            def write_settings() -> None:
                wrote_settings.append(meta_path)
                write_text_atomic(meta_path, json.dumps(settings, indent=1, sort_keys=True))

            journal.before_first_row = write_settings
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
                else:  # a small table is rolled out here: spawning workers would cost more
                    local = nw if len(tasks) * G >= PARALLEL_MIN_PATHS else 1
                    run_tasks(tune_rows, batches, local, lambda _, rows_: write_all(rows_))
            elif tasks:
                if ray is not None:
                    _run_ray(tasks, write, ray, nw)
                else:
                    run_tasks(tune_row, tasks, nw, lambda _, row: write(row))
        finally:
            if bar is not None:
                bar.close()
        rows = read_rows(csv_path, columns)
    except BaseException:
        # a run that ends before its first row leaves nothing behind: no header-only CSV, no settings
        if not journal.started:
            journal.discard_if_unused()
            for path in wrote_settings:
                path.unlink(missing_ok=True)
        raise
    finally:
        journal.close()
    order = {_key(*c): i for i, c in enumerate(combos)}
    rows.sort(key=lambda r: order[_key(r["diameter"], r["step"], r["margin"])])
    keys = [_key(r["diameter"], r["step"], r["margin"]) for r in rows]
    if len(set(keys)) != len(keys):  # pragma: no cover - guarded by the single locked writer
        raise ValueError(f"{str(csv_path)!r} holds duplicate rows")
    write_text_atomic(
        csv_path,
        "".join([csv_line(columns, dict(zip(columns, columns)))] + [csv_line(columns, r) for r in rows]),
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


#: Seconds that ``make_table(..., ray=ADDRESS)`` waits for a TCP connection to ``ADDRESS`` before it
#: refuses the address (:func:`probe_ray_address`). Once something accepts the connection, Ray is given
#: one attempt to connect (its setting ``RAY_gcs_server_port_wait_time_s`` = 1, unless the environment
#: sets it), which ends in about 40 s when what answers is not a Ray cluster; Ray's default (20 attempts)
#: takes about 12 minutes.
RAY_CONNECT_SECONDS: float = 10.0


def _ray_module():
    try:
        import ray
    except ImportError:
        raise ValueError("--ray needs Ray: pip install 'vo-gym[ray]'") from None
    return ray


def _split_address(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a Ray address such as ``10.0.0.5:6379`` or ``ray://head:10001``; ``None`` for
    ``auto`` or an address without a port (Ray resolves those itself)."""
    text = address.strip()
    if "://" in text:
        text = text.split("://", 1)[1]
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        return None
    port_n = int(port)
    if not 0 < port_n < 65536:
        raise ValueError(f"--ray {address!r}: the port must be in 1..65535, got {port_n}")
    return host.strip("[]"), port_n


def probe_ray_address(address: str, seconds: float | None = None) -> None:
    """Refuse (``ValueError``, one line) a Ray address at which nothing accepts a TCP connection within
    ``seconds`` (default :data:`RAY_CONNECT_SECONDS`), before Ray is asked to connect there."""
    hp = _split_address(address)
    if hp is None:
        return
    wait = RAY_CONNECT_SECONDS if seconds is None else seconds
    try:
        with socket.create_connection(hp, timeout=wait):
            pass
    except TimeoutError:
        raise ValueError(
            f"cannot connect to the Ray cluster at {address!r}: no answer within {wait:g} s; start the "
            "cluster (ray start --head) or check the address"
        ) from None
    except OSError as exc:
        raise ValueError(
            f"cannot connect to the Ray cluster at {address!r}: {exc.strerror or exc}; start the cluster "
            "(ray start --head) or check the address"
        ) from None


def _bounded_ray_connect() -> None:
    """One attempt for Ray's connection to a cluster (see :data:`RAY_CONNECT_SECONDS`)."""
    os.environ.setdefault("RAY_gcs_server_port_wait_time_s", "1")


def _run_ray(tasks: list[Any], write, address: str, workers: int, fn=None) -> None:
    """``fn(task)`` (default :func:`tune_row`) of every task as Ray tasks; ``write`` each result."""
    fn = tune_row if fn is None else fn
    ray = _ray_module()
    started = not ray.is_initialized()
    if started:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
        else:
            probe_ray_address(address)
            _bounded_ray_connect()
            try:
                ray.init(address=address, log_to_driver=False, logging_level="ERROR")
            except Exception as exc:
                raise ValueError(f"cannot connect to the Ray cluster at {address!r}: {exc}") from exc
    try:
        remote = ray.remote(fn)
        refs = [remote.remote(t) for t in tasks]
        try:
            while refs:
                # bounded, as vo_gym.agents.pool.run_tasks's wait: a signal on another thread is handled
                ready, refs = ray.wait(refs, num_returns=1, timeout=SIGNAL_POLL_SECONDS)
                for ref in ready:
                    write(ray.get(ref))
        except BaseException:
            for r in refs:
                ray.cancel(r, force=True)
            raise
    finally:
        if started:
            ray.shutdown()
