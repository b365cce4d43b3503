"""The BARN benchmark: controllers run over a set of worlds under BARN's protocol, and BARN's table.

A :class:`Controller` is the paper's planner with its settings: the classic APF (``lam=None``) or APF with
the virtual obstacle at a lam, with optional gains ``eta``, ``rho0``, straight to the goal (``direct``) or
along the world's global path (``global-path``, with a ``lookahead``). :func:`run_benchmark` rolls every
controller out on every world in one batched planner call (:func:`vo_gym.core.planner.rollout_batch`:
a row per controller and world, each with its own lam, gains, global path and lookahead) and scores each
run as BARN does (:class:`Protocol`, :func:`run_outcome`):

- the planner moves one ``step`` per control ``period``, so its speed is ``step / period`` (0.1 m per
  0.2 s, 0.5 m/s, BARN's DWA speed cap, by default) and a point ``k`` steps along its path is reached
  at ``k * period`` seconds;
- a run **succeeds** at the first point within ``success_radius`` (BARN: 1 m) of the goal, if that comes
  within ``time_limit`` (BARN: 100 s) and no contact came before it; its time is that point's;
- it **collides** at its first contact (the robot overlapping an obstacle at a point or on the move to
  it, or leaving the arena's bounds: the planner's own contacts, :func:`first_contact`) within the time
  limit and not after its success;
- otherwise it is a **timeout**: beyond the time limit, or the planner gave up (a zero force) first;
  its time is the time limit;
- its **score** is BARN's, :func:`vo_gym.core.barn.barn_score`, against ``L_opt``: BARN's optimal length
  for a BARN world (:func:`vo_gym.core.barn.optimal_length`), the global path's length for any other
  scenario (a map's start-goal pair).

The planner's budget is the time limit plus the time to cover the success radius, so that every
success's path reaches the goal. A run's ``length``, ``min_clearance`` and ``F`` (the paper's fitness;
``None`` for a path that did not reach the goal) are those of the planner's whole path.

:func:`summarise` gives a controller's row: success, collision and timeout rates with Wilson intervals
(:func:`vo_gym.agents.stats.rate_ci`), BARN's mean time (over the successful runs) and mean score (over
every run, failures 0) with bootstrap intervals (:func:`vo_gym.agents.stats.mean_ci`), the mean length
over ``L_opt``, clearance and F over the successful runs. :func:`barn_benchmark` is ``vo-gym barn``:
the default controllers (:func:`default_controllers`), those tuned elsewhere and read back from
``vo-gym tune --json`` files (:func:`read_tuned`, refused when tuned on any of the evaluated worlds), the
table, ``docs/results/barn.json`` (:func:`write_results`, atomic), the figure of the paths and the
headroom of an adaptive lam (:func:`lambda_headroom`). BARN's own log of DWA (ROS move_base in Gazebo,
shipped as package data with its MIT licence) is :func:`dwa_log`.

The benchmark is an agents-level module beside the tuners rather than inside them: it evaluates
controllers, of which the tuned ones are only one kind, and it never tunes (tuned values are files).
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vo_gym.agents.stats import mean_ci, rate_ci
from vo_gym.agents.tuning.objective import DWA_FIELDS
from vo_gym.core.algorithm2 import DEFAULT_FAILURE_PENALTY, lambda_grid
from vo_gym.core.barn import (
    BARN_SUCCESS_RADIUS,
    BARN_TIME_LIMIT,
    BARN_WORLDS,
    JACKAL_DIAMETER,
    barn_score,
    barn_world,
    optimal_length,
)
from vo_gym.core.config import FieldConfig, PlannerConfig, RobotConfig, check_real
from vo_gym.core.diffdrive import DiffDriveConfig, TrackingConfig
from vo_gym.core.drive import DEFAULT_MARGIN, DEFAULT_RADIUS, DriveResult, drive_rollout, robot_config
from vo_gym.core.dwa import DWAConfig
from vo_gym.core.geometry import outside_box, segment_hits_circle
from vo_gym.core.global_path import GlobalPath, plan_global_path
from vo_gym.core.io import write_text_atomic
from vo_gym.core.paper import PAPER_LAMBDA
from vo_gym.core.planner import DEFAULT_LOOKAHEAD, BatchResult, rollout_batch
from vo_gym.core.scenarios import Scenario

__all__ = [
    "Protocol",
    "Controller",
    "BarnRun",
    "JACKAL",
    "DEFAULT_PERIOD",
    "MAP_SUCCESS_RADIUS",
    "MODES",
    "OUTCOMES",
    "PUBLISHED_DWA",
    "MAX_RUNS",
    "default_controllers",
    "DriveController",
    "DriveRun",
    "default_drive_controllers",
    "drive_protocol",
    "run_drive_benchmark",
    "read_tuned",
    "first_contact",
    "run_outcome",
    "reference_length",
    "run_benchmark",
    "summarise",
    "lambda_headroom",
    "dwa_log",
    "barn_benchmark",
    "write_results",
]

#: The control period of one constant step (seconds): 0.1 m per 0.2 s is 0.5 m/s, BARN's DWA speed cap.
DEFAULT_PERIOD: float = 0.2
#: BARN's Jackal as a disc (the width of its body, :data:`vo_gym.core.barn.JACKAL_DIAMETER`), the planner's
#: step 0.1 m and a margin of 0.05 m.
JACKAL: RobotConfig = RobotConfig(diameter=JACKAL_DIAMETER, step=0.1, margin=0.05)
#: The success radius on a map's start-goal pairs (metres): nav2's default goal tolerance
#: (``xy_goal_tolerance``), since BARN's 1 m would count most of a short pair as arrived.
MAP_SUCCESS_RADIUS: float = 0.25
#: A controller's modes.
MODES: tuple[str, ...] = ("direct", "global-path")
#: BARN's outcomes.
OUTCOMES: tuple[str, ...] = ("succeeded", "collided", "timeout")
#: BARN's published DWA figures (its README; Gazebo with the Jackal's dynamics, 50 test worlds x 10 runs).
PUBLISHED_DWA: dict[str, float] = {
    "success": 0.88,
    "collision": 0.048,
    "timeout": 0.072,
    "mean_time": 33.47,
    "mean_score": 0.1693,
}
#: The most runs (controllers x worlds) of one benchmark.
MAX_RUNS: int = 100_000
#: The largest tuned-parameters file :func:`read_tuned` reads (bytes).
MAX_TUNED_BYTES: int = 16 * 2**20


# ---------------------------------------------------------------------------------------------------
# the protocol and the controllers
# ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Protocol:
    """BARN's protocol for a constant-step planner.

    Attributes:
        period: seconds per constant step (> 0); the robot's speed is ``step / period``.
        time_limit: a run that has not succeeded by then is a timeout (seconds, > 0; BARN: 100).
        success_radius: a run succeeds within this distance of the goal (metres, > 0; BARN: 1).
    """

    period: float = DEFAULT_PERIOD
    time_limit: float = BARN_TIME_LIMIT
    success_radius: float = BARN_SUCCESS_RADIUS

    def __post_init__(self) -> None:
        for name in ("period", "time_limit", "success_radius"):
            object.__setattr__(self, name, check_real(name, getattr(self, name), positive=True))
        if self.time_limit / self.period > 1e7:
            raise ValueError(
                f"time_limit / period must be at most 1e7 steps, got {self.time_limit:g} s / "
                f"{self.period:g} s"
            )

    def speed(self, robot: RobotConfig) -> float:
        """The robot's speed, metres per second."""
        return robot.step / self.period

    @property
    def limit_steps(self) -> int:
        """The steps within the time limit: point ``k`` of a path is reached at ``k * period``."""
        return int(math.floor(self.time_limit / self.period + 1e-9))

    def budget(self, robot: RobotConfig) -> int:
        """The planner's step budget: the time limit and the steps that cover the success radius."""
        return self.limit_steps + int(math.ceil(self.success_radius / robot.step)) + 1

    def to_dict(self) -> dict[str, float]:
        return {"period": self.period, "time_limit": self.time_limit, "success_radius": self.success_radius}


@dataclass(frozen=True)
class Controller:
    """The paper's planner with its settings (a row of the table).

    Attributes:
        name: what the row is (``classic-apf``, ``apf-vo-paper``, ``apf-vo-tuned``, ``apf-vo-tuned-gains``).
        mode: ``direct`` (straight to the goal) or ``global-path`` (along the world's global path).
        lam: the robot size factor (finite, >= 0); ``None``: the classic APF, without a virtual obstacle.
        eta, rho0: gains replacing the world's own (``None``: the world's own, vo-gym's defaults 1 and 2 m).
        lookahead: the lookahead along the global path (metres, > 0; ``global-path`` only).
        source: where the values come from (a file of tuned values, the paper).
        tuned_on: the names of the worlds the values were tuned on (empty: not tuned).
        tuned_for: the robot ``(diameter, step, margin)`` they were tuned for (``None``: not tuned).
    """

    name: str
    mode: str
    lam: float | None
    eta: float | None = None
    rho0: float | None = None
    lookahead: float = DEFAULT_LOOKAHEAD
    source: str = ""
    tuned_on: tuple[str, ...] = ()
    tuned_for: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a controller's name must be a non-empty string, got {self.name!r}")
        if self.mode not in MODES:
            raise ValueError(
                f"controller {self.name!r}: mode must be one of {', '.join(MODES)}, got {self.mode!r}"
            )
        if self.lam is not None:
            object.__setattr__(self, "lam", check_real("lam", self.lam, nonnegative=True))
        for name in ("eta", "rho0"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_real(name, getattr(self, name), positive=True))
        object.__setattr__(self, "lookahead", check_real("lookahead", self.lookahead, positive=True))
        object.__setattr__(self, "tuned_on", tuple(self.tuned_on))

    #: The robot the controller drives (:class:`DriveController`: ``diff-drive``).
    robot: ClassVar[str] = "holonomic"

    @property
    def kind(self) -> str:
        """The controller's kind: ``apf`` (the classic APF) or ``apf-vo`` (with the virtual obstacle)."""
        return "apf" if self.lam is None else "apf-vo"

    @property
    def guided(self) -> bool:
        return self.mode == "global-path"

    def field(self, sc: Scenario) -> FieldConfig:
        """The gains on ``sc``: its own, with ``eta`` and ``rho0`` replaced where given."""
        changes = {k: getattr(self, k) for k in ("eta", "rho0") if getattr(self, k) is not None}
        return sc.field_config.replace(**changes) if changes else sc.field_config

    def params(self, sc: Scenario) -> dict[str, Any]:
        """The parameters in full on ``sc`` (``lam`` ``None`` for the classic APF)."""
        f = self.field(sc)
        out: dict[str, Any] = {"lam": self.lam, "zeta": f.zeta, "eta": f.eta, "rho0": f.rho0}
        if self.guided:
            out["lookahead"] = self.lookahead
        return out

    @property
    def label(self) -> str:
        return f"{self.name} ({self.mode})"


def default_controllers() -> list[Controller]:
    """The rows without tuned values: the classic APF and APF with the virtual obstacle at the paper's lam
    (0.48, :data:`vo_gym.core.paper.PAPER_LAMBDA`), each straight to the goal and along the global path."""
    return [
        Controller("classic-apf", mode, None, source="Khatib's field without a virtual obstacle")
        for mode in MODES
    ] + [Controller("apf-vo-paper", mode, PAPER_LAMBDA, source="the paper's lam (robot 1)") for mode in MODES]


@dataclass(frozen=True)
class DriveController(Controller):
    """A controller of the differential-drive robot (a row of the diff-drive table): the APF through the
    tracking law (``controller="apf"``: :class:`Controller`'s ``lam``, gains and lookahead, and the tracking
    ``gain``) or the Dynamic Window Approach (``controller="dwa"``: ``dwa``, the fields of
    :class:`vo_gym.core.dwa.DWAConfig` changed from BARN's values, as ``(field, value)`` pairs), rolled out
    by :func:`vo_gym.core.drive.drive_rollout`.

    Attributes:
        controller: ``"apf"`` or ``"dwa"``.
        gain: (APF) the tracking law's heading gain (1/s; ``None``: the default 3).
        dwa: (DWA) the changed fields of its configuration (empty: BARN's parameters).
        tuned_for: the disc ``(diameter, step, margin)`` the values were tuned for (``step``: the distance of
            one period at full speed).
    """

    controller: str = "apf"
    gain: float | None = None
    dwa: tuple[tuple[str, float], ...] = ()

    robot: ClassVar[str] = "diff-drive"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.controller not in ("apf", "dwa"):
            raise ValueError(
                f"controller {self.name!r}: controller must be 'apf' or 'dwa', got {self.controller!r}"
            )
        if self.controller == "dwa":
            if self.lam is not None or self.eta is not None or self.rho0 is not None or self.gain is not None:
                raise ValueError(f"controller {self.name!r}: DWA takes no lam, eta, rho0 or gain")
            if not self.guided:
                raise ValueError(f"controller {self.name!r}: DWA follows the global path (mode global-path)")
        elif self.dwa:
            raise ValueError(f"controller {self.name!r}: dwa applies to controller='dwa' only")
        if self.gain is not None:
            object.__setattr__(self, "gain", check_real("gain", self.gain, positive=True))
        object.__setattr__(self, "dwa", tuple((str(k), float(v)) for k, v in self.dwa))
        DWAConfig(**dict(self.dwa))  # the fields and their values are checked (one line) here

    @property
    def kind(self) -> str:
        return "dwa" if self.controller == "dwa" else super().kind

    def dwa_config(self, drive: DiffDriveConfig, radius: float) -> DWAConfig:
        """The DWA's configuration for the robot ``drive`` of ``radius``: BARN's, with ``dwa`` changed."""
        return DWAConfig.for_robot(drive, robot_radius=radius, **dict(self.dwa))

    def params(self, sc: Scenario) -> dict[str, Any]:
        if self.controller == "dwa":
            cfg = self.dwa_config(DiffDriveConfig(), DEFAULT_RADIUS)
            keys = ("pdist_scale", "gdist_scale", "occdist_scale", "speed_scale", "local_goal_distance",
                    "sim_time", "vx_samples", "vtheta_samples", "inflation_radius")  # fmt: skip
            return {k: getattr(cfg, k) for k in keys}
        out = super().params(sc)
        out["gain"] = TrackingConfig().gain if self.gain is None else self.gain
        return out

    @property
    def label(self) -> str:
        return f"{self.name} ({self.mode}, diff-drive)"


def default_drive_controllers() -> list[DriveController]:
    """The diff-drive rows without tuned values: the classic APF and APF with the virtual obstacle at the
    paper's lam, each straight to the goal and along the global path, and DWA with BARN's parameters along
    the global path."""
    return (
        [DriveController("classic-apf", m, None, source="Khatib's field, the tracking law") for m in MODES]
        + [DriveController("apf-vo-paper", m, PAPER_LAMBDA, source="the paper's lam") for m in MODES]
        + [DriveController("dwa-barn", "global-path", None, controller="dwa", source="BARN's DWA parameters")]
    )


def read_tuned(path: str | Path) -> Controller:
    """The controller of a ``vo-gym tune --json`` file (read as JSON, never executed): ``apf-vo-tuned`` when
    lam alone was tuned, ``apf-vo-tuned-gains`` when gains (and the lookahead) were too; its mode, lam,
    ``eta``, ``rho0`` and lookahead; ``tuned_on``, the names of the worlds it was tuned on; ``source``,
    the file. The robot the values were tuned for is checked by :func:`barn_benchmark`."""
    p = Path(path)
    where = f"tuned-values file {str(p)!r}"
    if p.is_dir():
        raise ValueError(f"{where} is a directory: expected the JSON that vo-gym tune --json prints")
    if not p.is_file():
        raise ValueError(f"{where} does not exist")
    try:
        size = p.stat().st_size
        if size > MAX_TUNED_BYTES:
            raise ValueError(f"{where} is {size} bytes, more than MAX_TUNED_BYTES = {MAX_TUNED_BYTES}")
        data = json.loads(p.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise ValueError(f"cannot read {where}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{where} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a JSON object (vo-gym tune --json), got {type(data).__name__}")
    missing = [k for k in ("lambda", "mode", "tuned", "diameter", "step", "margin") if k not in data]
    if missing:
        raise ValueError(f"{where}: missing the key(s) {missing} (expected the output of vo-gym tune --json)")
    tuned = data["tuned"]
    drive = data.get("robot") == "diff-drive"
    dwa = drive and data.get("controller") == "dwa"
    if not isinstance(tuned, list) or not tuned or (tuned[0] != "lam" and not dwa):
        raise ValueError(f"{where}: 'tuned' must list the tuned parameters, lam first, got {tuned!r}")
    names = data.get("scenarios") or [data.get("scenario")]
    if not all(isinstance(n, str) for n in names):
        raise ValueError(f"{where}: 'scenarios' must be the names of the tuning worlds, got {names!r}")

    def number(key: str, default: Any = None) -> Any:
        v = data.get(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{where}: {key} must be a finite number, got {v!r}")
        return float(v)

    try:
        if dwa:
            fields = data.get("dwa")
            if not isinstance(fields, dict):
                raise ValueError(
                    "'dwa' must hold the DWA's configuration (vo-gym tune --controller dwa --json)"
                )
            changed = tuple((DWA_FIELDS[n], number(n)) for n in tuned if n in DWA_FIELDS)
            if len(changed) != len(tuned):
                raise ValueError(
                    f"'tuned' must name DWA's parameters ({', '.join(DWA_FIELDS)}), got {tuned!r}"
                )
            return DriveController(
                name="dwa-tuned", mode=data["mode"], lam=None, controller="dwa", dwa=changed, source=str(p),
                tuned_on=tuple(names), tuned_for=(number("diameter"), number("step"), number("margin")),
            )  # fmt: skip
        if drive:
            return DriveController(
                name="apf-vo-tuned" if tuned == ["lam"] else "apf-vo-tuned-gains", mode=data["mode"],
                lam=number("lambda"), eta=number("eta"), rho0=number("rho0"),
                lookahead=number("lookahead", DEFAULT_LOOKAHEAD), gain=number("gain"), source=str(p),
                tuned_on=tuple(names), tuned_for=(number("diameter"), number("step"), number("margin")),
            )  # fmt: skip
        ctrl = Controller(
            name="apf-vo-tuned" if tuned == ["lam"] else "apf-vo-tuned-gains",
            mode=data["mode"],
            lam=number("lambda"),
            eta=number("eta"),
            rho0=number("rho0"),
            lookahead=number("lookahead", DEFAULT_LOOKAHEAD),
            source=str(p),
            tuned_on=tuple(names),
            tuned_for=(number("diameter"), number("step"), number("margin")),
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return ctrl


# ---------------------------------------------------------------------------------------------------
# one run
# ---------------------------------------------------------------------------------------------------

#: Segments checked together by :func:`first_contact`.
_CONTACT_CHUNK = 64


def first_contact(points: np.ndarray, sc: Scenario, radius: float) -> int | None:
    """The index of the first point of a path at which the robot of ``radius`` is in contact: the move to it
    from the point before passes strictly closer than ``r_i + radius`` to a circle's centre
    (:func:`vo_gym.core.geometry.segment_hits_circle`, the planner's swept contact, which covers the
    overlap at the point itself), or the point lies outside the scenario's ``bounds`` shrunk by the radius.
    ``None``: no contact. The planner flags a path ``collided`` exactly when this is not ``None``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    first = None
    if sc.bounds is not None:
        x0, y0, x1, y1 = sc.bounds
        box = (x0 + radius, y0 + radius, x1 - radius, y1 - radius)
        out = np.flatnonzero(outside_box(pts[:, 0], pts[:, 1], box))
        if out.size:
            first = int(out[0])
    if sc.n_obstacles and n > 1:
        cx, cy = sc.centers[:, 0:1], sc.centers[:, 1:2]
        reach = (sc.radii + radius)[:, None]
        stop = n - 1 if first is None else first
        for lo in range(0, stop, _CONTACT_CHUNK):
            hi = min(stop, lo + _CONTACT_CHUNK)
            a, b = pts[lo:hi], pts[lo + 1 : hi + 1]
            hit = segment_hits_circle(a[:, 0], a[:, 1], b[:, 0], b[:, 1], cx, cy, reach).any(axis=0)
            if hit.any():
                j = lo + 1 + int(np.argmax(hit))
                first = j if first is None else min(first, j)
                break
    return first


def _world_row(res: Any, i: int, sc: Scenario, robot: Any, protocol: Protocol, L: float) -> dict[str, Any]:
    """The table's record of row ``i`` of a rollout (the planner's or the diff-drive robot's) on world
    ``sc``, whose optimal length is ``L``."""
    outcome, t, end = run_outcome(res.path(i), sc, robot, protocol)
    F = float(res.fitness[i])
    return {
        "world": sc.name,
        "outcome": outcome,
        "time": round(t, 6),
        "score": float(barn_score(outcome == "succeeded", t, L)),
        "length": float(res.length[i]),
        "L_opt": L,
        "min_clearance": float(res.min_clearance[i]),
        "F": F if math.isfinite(F) else None,
        "steps": int(res.steps[i]),
        "end": end,
        "reached_goal": bool(res.reached[i]),
    }


def run_outcome(
    points: np.ndarray, sc: Scenario, robot: RobotConfig, protocol: Protocol
) -> tuple[str, float, int]:
    """``(outcome, time, end)`` of one run under ``protocol`` (see the module docstring): ``outcome`` one of
    :data:`OUTCOMES`, its time in seconds, and the index of the path's point where the run ended."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    near = np.flatnonzero(np.hypot(*(pts - sc.goal).T) <= protocol.success_radius)
    arrive = int(near[0]) if near.size else None
    contact = first_contact(pts, sc, robot.radius)
    limit = protocol.limit_steps
    if arrive is not None and arrive <= limit and (contact is None or contact > arrive):
        return "succeeded", arrive * protocol.period, arrive
    if contact is not None and contact <= limit:
        return "collided", contact * protocol.period, contact
    return "timeout", protocol.time_limit, min(len(pts) - 1, limit)


_BARN_NAME = re.compile(r"barn:([0-9]{1,3})")


def _barn_index(sc: Scenario) -> int | None:
    """``i`` when ``sc`` is BARN's world ``i`` (its name and its cylinders), else ``None``."""
    m = _BARN_NAME.fullmatch(sc.name)
    if m is None or int(m.group(1)) >= BARN_WORLDS:
        return None
    ref = barn_world(int(m.group(1)))
    same = sc is ref or (
        np.array_equal(sc.centers, ref.centers)
        and np.array_equal(sc.start, ref.start)
        and np.array_equal(sc.goal, ref.goal)
    )
    return int(m.group(1)) if same else None


def reference_length(sc: Scenario, path: GlobalPath | None) -> tuple[float, str]:
    """``(L_opt, what)``: BARN's optimal length for a BARN world, else the length of its global path."""
    i = _barn_index(sc)
    if i is not None:
        return optimal_length(i), "BARN's optimal length"
    if path is None:
        raise ValueError(f"scenario {sc.name!r}: L_opt of a world that is not BARN's needs its global path")
    return float(path.length), "the global path's length"


# ---------------------------------------------------------------------------------------------------
# the benchmark
# ---------------------------------------------------------------------------------------------------


@dataclass
class BarnRun:
    """What :func:`run_benchmark` returns.

    Attributes:
        controllers, scenarios, robot, protocol: what was run.
        rollout: the batched rollout, controller ``c`` on world ``w`` at row ``c * len(scenarios) + w``.
        guides: each world's global path.
        worlds: per controller, per world, the run's numbers (the JSON's ``worlds`` entries; besides the
            issue's keys ``steps``, the planner's steps, ``end``, the index of the path's point where the
            run ended, and ``reached_goal``, whether the planner's path reached the goal).
        seconds: the wall time of the rollout and the scoring.
    """

    controllers: list[Controller]
    scenarios: list[Scenario]
    robot: RobotConfig
    protocol: Protocol
    rollout: BatchResult
    guides: list[GlobalPath]
    worlds: list[list[dict[str, Any]]]
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)

    def row(self, c: int, w: int) -> int:
        return c * len(self.scenarios) + w

    def path(self, c: int, w: int) -> np.ndarray:
        return self.rollout.path(self.row(c, w))


def _plan(scenarios: Sequence[Scenario], robot: RobotConfig) -> list[GlobalPath]:
    out = []
    for sc in scenarios:
        try:
            out.append(plan_global_path(sc, robot.radius, margin=robot.margin))
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if sc.name in msg else f"scenario {sc.name!r}: {msg}") from None
    return out


def _checked_size(scenarios: Sequence[Scenario], controllers: Sequence[Any]) -> tuple[list, list]:
    """The worlds and controllers of a benchmark as lists, if there are some of each and at most
    :data:`MAX_RUNS` runs (``ValueError`` otherwise)."""
    scs, ctrls = list(scenarios), list(controllers)
    if not scs or not ctrls:
        raise ValueError(f"a benchmark needs worlds and controllers, got {len(scs)} and {len(ctrls)}")
    if len(scs) * len(ctrls) > MAX_RUNS:
        raise ValueError(
            f"{len(ctrls)} controllers x {len(scs)} worlds is more than MAX_RUNS = {MAX_RUNS} runs"
        )
    return scs, ctrls


def run_benchmark(
    scenarios: Sequence[Scenario],
    controllers: Sequence[Controller],
    robot: RobotConfig = JACKAL,
    protocol: Protocol | None = None,
) -> BarnRun:
    """Every controller on every world, in one :func:`~vo_gym.core.planner.rollout_batch` call with the
    paths recorded, each run scored by :func:`run_outcome`. Every world's global path is planned once
    (for the robot's radius and margin) and serves the guided rows and ``L_opt`` of a world that is not
    BARN's; a world without a global path is refused, naming it."""
    t0 = time.perf_counter()
    scs, ctrls = _checked_size(scenarios, controllers)
    protocol = protocol or Protocol()
    guides = _plan(scs, robot)
    lengths = [reference_length(sc, g) for sc, g in zip(scs, guides)]
    rows_sc = [sc for _ in ctrls for sc in scs]
    t1 = time.perf_counter()
    res = rollout_batch(
        rows_sc,
        robot,
        np.array([np.inf if c.lam is None else c.lam for c in ctrls for _ in scs]),
        field=[c.field(sc) for c in ctrls for sc in scs],
        planner=PlannerConfig(max_steps=protocol.budget(robot)),
        record_paths=True,
        guide=[g if c.guided else None for c in ctrls for g in guides],
        lookahead=np.array([c.lookahead for c in ctrls for _ in scs]),
    )
    step_us = (time.perf_counter() - t1) / max(int(res.steps.sum()), 1) * 1e6
    worlds: list[list[dict[str, Any]]] = []
    for c in range(len(ctrls)):
        per = []
        for w, sc in enumerate(scs):
            i = c * len(scs) + w
            per.append(_world_row(res, i, sc, robot, protocol, lengths[w][0]))
        worlds.append(per)
    return BarnRun(ctrls, scs, robot, protocol, res, guides, worlds, time.perf_counter() - t0,
                   extra={"L_opt": [w for _, w in lengths], "step_us": [step_us] * len(ctrls)})  # fmt: skip


@dataclass
class DriveRun(BarnRun):
    """What :func:`run_drive_benchmark` returns: :class:`BarnRun`'s fields, ``rollout`` the first of the
    rollouts, ``drive`` the robot's limits, and each controller's rollout (``rollouts``, ``firsts``: the
    row of its first world)."""

    drive: DiffDriveConfig = field(default_factory=DiffDriveConfig)
    rollouts: list[DriveResult] = field(default_factory=list)
    firsts: list[int] = field(default_factory=list)

    def path(self, c: int, w: int) -> np.ndarray:
        return self.rollouts[c].path(self.firsts[c] + w)


def drive_protocol(protocol: Protocol | None = None, drive: DiffDriveConfig | None = None) -> Protocol:
    """``protocol`` (BARN's by default) with the period of the differential-drive robot (``drive``,
    BARN's Jackal at 20 Hz by default): its time is periods x period."""
    p = protocol or Protocol()
    return Protocol(period=(drive or DiffDriveConfig()).period, time_limit=p.time_limit,
                    success_radius=p.success_radius)  # fmt: skip


def run_drive_benchmark(
    scenarios: Sequence[Scenario],
    controllers: Sequence[DriveController],
    drive: DiffDriveConfig | None = None,
    protocol: Protocol | None = None,
    *,
    radius: float = DEFAULT_RADIUS,
    margin: float = DEFAULT_MARGIN,
) -> DriveRun:
    """Every controller of the differential-drive robot on every world, scored as :func:`run_benchmark`
    scores the holonomic planner (:func:`run_outcome` on its recorded positions, the time periods x the
    robot's period; ``protocol``'s period is replaced by the robot's, :func:`drive_protocol`). The rows run
    in batched :func:`vo_gym.core.drive.drive_rollout` calls, one per controller kind and tracking gain (all
    APF rows in one, all DWA rows in another), each world's global path planned once for the disc's radius
    and margin. Each world's entry adds ``decision_us`` (the controller's compute time per decision of that
    run, microseconds: its share of the batched calls) and the row's ``step_us`` (the call's wall time over
    its rows' periods: the whole rollout's cost per robot per period)."""
    t0 = time.perf_counter()
    drive = drive or DiffDriveConfig()
    scs, ctrls = _checked_size(scenarios, controllers)
    for c in ctrls:
        if not isinstance(c, DriveController):
            raise ValueError(f"controller {c.name!r} is not a DriveController: it drives the holonomic robot")
    protocol = drive_protocol(protocol, drive)
    robot = robot_config(drive, radius, margin)
    guides = _plan(scs, robot)
    lengths = [reference_length(sc, g) for sc, g in zip(scs, guides)]
    budget = protocol.budget(robot)
    groups: dict[tuple, list[int]] = {}
    for k, c in enumerate(ctrls):
        groups.setdefault((c.controller, c.gain), []).append(k)
    rollouts: list[Any] = [None] * len(ctrls)
    firsts = [0] * len(ctrls)
    step_us = [0.0] * len(ctrls)
    S = len(scs)
    for (kind, gain), members in groups.items():
        cs = [ctrls[k] for k in members]
        kw: dict[str, Any] = dict(
            robot=drive, radius=radius, margin=margin, max_periods=budget, record_paths=True,
            guide=[g if c.guided else None for c in cs for g in guides],
        )  # fmt: skip
        t1 = time.perf_counter()
        if kind == "dwa":
            cfgs = [c.dwa_config(drive, radius) for c in cs]
            res = drive_rollout(
                [sc for _ in cs for sc in scs], "dwa", dwa=[d for d in cfgs for _ in scs], **kw
            )
        else:
            tracking = TrackingConfig() if gain is None else TrackingConfig(gain=gain)
            # equal gains as one object: the rollout groups its rows by the field's configuration
            same: dict[FieldConfig, FieldConfig] = {}
            fields = [same.setdefault(f, f) for f in (c.field(sc) for c in cs for sc in scs)]
            res = drive_rollout(
                [sc for _ in cs for sc in scs], "apf",
                lam=np.array([np.inf if c.lam is None else c.lam for c in cs for _ in scs]),
                field=fields, tracking=tracking,
                lookahead=np.array([c.lookahead for c in cs for _ in scs]), **kw,
            )  # fmt: skip
        per_step = (time.perf_counter() - t1) / max(int(res.steps.sum()), 1) * 1e6
        for j, k in enumerate(members):
            rollouts[k], firsts[k], step_us[k] = res, j * S, per_step
    worlds: list[list[dict[str, Any]]] = []
    for c in range(len(ctrls)):
        res, per = rollouts[c], []
        for w, sc in enumerate(scs):
            i = firsts[c] + w
            row = _world_row(res, i, sc, robot, protocol, lengths[w][0])
            per.append({**row, "decision_us": float(res.decision_time[i] * 1e6)})
        worlds.append(per)
    run = DriveRun(
        ctrls, scs, robot, protocol, rollouts[0], guides, worlds, time.perf_counter() - t0,
        extra={"L_opt": [w for _, w in lengths], "step_us": step_us}, drive=drive, rollouts=rollouts,
        firsts=firsts,
    )  # fmt: skip
    return run


def _ci(values: list[float], seed: int = 0) -> list[float] | None:
    if not values:
        return None
    _, lo, hi = mean_ci(values, seed=seed)
    return [lo, hi]


def summarise(worlds: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """A controller's row from its runs (see the module docstring): ``success``, ``collision``,
    ``timeout`` (fractions), ``mean_time`` (seconds, over the successful runs; ``None`` without one),
    ``mean_score`` (over every run), ``length_ratio`` (length over ``L_opt``), ``min_clearance`` and ``F``
    (means over the successful runs; ``min_clearance_worst``: the smallest), ``n_worlds``, and ``ci``: 95 %
    intervals (Wilson for the rates, a seeded percentile bootstrap for the means)."""
    n = len(worlds)
    if n == 0:
        raise ValueError("a controller's row needs at least one run, got none")
    count = {o: sum(w["outcome"] == o for w in worlds) for o in OUTCOMES}
    ok = [w for w in worlds if w["outcome"] == "succeeded"]
    times = [w["time"] for w in ok]
    scores = [w["score"] for w in worlds]
    ratio = [w["length"] / w["L_opt"] for w in ok]
    clear = [w["min_clearance"] for w in ok]
    fs = [w["F"] for w in ok if w["F"] is not None]
    rates = {"success": "succeeded", "collision": "collided", "timeout": "timeout"}

    def mean(v: list[float]) -> float | None:
        return float(np.mean(v)) if v else None

    out: dict[str, Any] = {k: count[o] / n for k, o in rates.items()}
    if all("decision_us" in w for w in worlds):
        out["decision_us"] = float(np.mean([w["decision_us"] for w in worlds]))
    out.update(
        mean_time=mean(times),
        mean_score=float(np.mean(scores)),
        length_ratio=mean(ratio),
        min_clearance=mean(clear),
        min_clearance_worst=float(min(clear)) if clear else None,
        F=mean(fs),
        n_worlds=n,
        ci={
            **{k: list(rate_ci(count[o], n)[1:]) for k, o in rates.items()},
            "mean_time": _ci(times),
            "mean_score": _ci(scores),
        },
    )
    return out


# ---------------------------------------------------------------------------------------------------
# the headroom of an adaptive lam
# ---------------------------------------------------------------------------------------------------


def lambda_headroom(
    scenarios: Sequence[Scenario],
    robot: RobotConfig = JACKAL,
    protocol: Protocol | None = None,
    *,
    mode: str = "direct",
    resolution: float = 0.05,
    lookahead: float = DEFAULT_LOOKAHEAD,
    eta: float | None = None,
    rho0: float | None = None,
    tuned: float | None = None,
) -> dict[str, Any]:
    """What a lam chosen per world could win over one lam for all, on ``scenarios`` in ``mode``: every lam of
    :func:`~vo_gym.core.algorithm2.lambda_grid` (``resolution``) on every world (one batched call; the
    world's own gains, or ``eta`` and ``rho0``), each run scored as :func:`run_benchmark` scores it.

    Returns, for each criterion, the per-world best against the best single lam on these worlds (an
    oracle: tuned on the evaluated worlds themselves) and, given ``tuned`` (a lam tuned elsewhere), that lam:

    - ``success``: any lam succeeds on a world (per world) against the highest success rate of one lam;
    - ``score``: the mean over the worlds of the best score (per world) against the highest mean score;
    - ``F``: the lowest F among the successful lam of each world against the lam of the lowest mean
      penalised F (what the tuners minimise: failures count ``1000 * (1 + ...)``), compared on the worlds
      where that single lam succeeds (``F_single``, ``F_per_world`` on the same worlds, and their mean
      difference ``regret``).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    protocol = protocol or Protocol()
    t0 = time.perf_counter()
    grid = lambda_grid(resolution)
    lams = np.concatenate([grid, [tuned]]) if tuned is not None else grid
    ctrls = [Controller(f"lam={lam:g}", mode, float(lam), eta, rho0, lookahead) for lam in lams]
    run = run_benchmark(scenarios, ctrls, robot, protocol)
    G, S = len(lams), len(run.scenarios)
    ok = np.array([[w["outcome"] == "succeeded" for w in per] for per in run.worlds])  # (G, S)
    score = np.array([[w["score"] for w in per] for per in run.worlds])
    F = np.array([[np.inf if w["F"] is None else w["F"] for w in per] for per in run.worlds])
    pen = np.where(ok, np.minimum(F, DEFAULT_FAILURE_PENALTY), 2 * DEFAULT_FAILURE_PENALTY)
    g = slice(0, grid.size)  # the grid's rows (the tuned lam is not a candidate of the oracle)
    rate = ok[g].mean(axis=1)
    best_rate = int(np.lexsort((-score[g].mean(axis=1), -rate))[0])  # highest success, then score
    best_score = int(np.argmax(score[g].mean(axis=1)))
    best_F = int(np.argmin(pen[g].mean(axis=1)))
    F_world = np.where(ok[g], F[g], np.inf).min(axis=0)  # (S,)

    def single(k: int) -> dict[str, Any]:
        mask = ok[k]
        return {
            "lam": float(lams[k]),
            "success": float(mask.mean()),
            "mean_score": float(score[k].mean()),
            "F_single": float(F[k, mask].mean()) if mask.any() else None,
            "F_per_world": float(F_world[mask].mean()) if mask.any() else None,
            "regret": float((F[k, mask] - F_world[mask]).mean()) if mask.any() else None,
        }

    out: dict[str, Any] = {
        "mode": mode,
        "lookahead": lookahead if mode == "global-path" else None,
        "gains": {k: v for k, v in ctrls[0].params(run.scenarios[0]).items() if k in ("eta", "rho0")},
        "grid": {"resolution": resolution, "points": int(grid.size)},
        "worlds": S,
        "per_world": {
            "success": float(ok[g].any(axis=0).mean()),
            "mean_score": float(score[g].max(axis=0).mean()),
            "best_lam_by_score": [float(grid[k]) for k in np.argmax(score[g], axis=0)],
        },
        "single_by_success": single(best_rate),
        "single_by_score": single(best_score),
        "single_by_F": single(best_F),
        "seconds": round(time.perf_counter() - t0, 3),
    }
    if tuned is not None:
        out["tuned"] = single(G - 1)
    return out


# ---------------------------------------------------------------------------------------------------
# BARN's DWA
# ---------------------------------------------------------------------------------------------------


def dwa_log() -> dict[str, Any]:
    """BARN's own log of DWA (ROS move_base in Gazebo) on its 50 test worlds, 10 runs each
    (``vo_gym/data/barn/dwa_out.txt``, from the BARN Challenge repository's ``res/dwa_out.txt``, MIT
    licence): per world its success, collision and timeout fractions and mean successful time, and the
    summary as BARN's ``report_test.py`` computes it (rates: the mean of the worlds' fractions; mean time:
    the mean over the worlds of their mean successful time), with the mean score recomputed from the runs'
    times with vo-gym's ``L_opt`` (the log's last column is not BARN's score, and is not used)."""
    ref = resources.files("vo_gym").joinpath("data/barn/dwa_out.txt")
    runs: dict[int, list[tuple[bool, bool, bool, float]]] = {}
    for k, line in enumerate(ref.read_text(encoding="utf-8").splitlines()):
        parts = line.split()
        if not parts:
            continue
        try:
            w, s, c, t, sec = int(parts[0]), int(parts[1]), int(parts[2]), int(parts[3]), float(parts[4])
        except (IndexError, ValueError):
            raise ValueError(f"the shipped DWA log is damaged at line {k + 1}: {line!r}") from None
        runs.setdefault(w, []).append((bool(s), bool(c), bool(t), sec))
    worlds = []
    for w in sorted(runs):
        rs = runs[w]
        ok = [r[3] for r in rs if r[0]]
        L = optimal_length(w)
        worlds.append(
            {
                "world": f"barn:{w}",
                "runs": len(rs),
                "success": float(np.mean([r[0] for r in rs])),
                "collision": float(np.mean([r[1] for r in rs])),
                "timeout": float(np.mean([r[2] for r in rs])),
                "mean_time": float(np.mean(ok)) if ok else None,
                "mean_score": float(np.mean([barn_score(r[0], r[3], L) for r in rs])),
            }
        )
    times = [w["mean_time"] for w in worlds if w["mean_time"] is not None]
    return {
        "name": "barn-dwa",
        "what": "BARN's DWA (ROS move_base, Gazebo, the Jackal's dynamics), its own log of 10 runs a world",
        "success": float(np.mean([w["success"] for w in worlds])),
        "collision": float(np.mean([w["collision"] for w in worlds])),
        "timeout": float(np.mean([w["timeout"] for w in worlds])),
        "mean_time": float(np.mean(times)),
        "mean_score": float(np.mean([w["mean_score"] for w in worlds])),
        "published": dict(PUBLISHED_DWA),
        "worlds": worlds,
    }


# ---------------------------------------------------------------------------------------------------
# vo-gym barn
# ---------------------------------------------------------------------------------------------------


def _check_tuned(ctrl: Controller, robot: RobotConfig, scenarios: Sequence[Scenario]) -> None:
    if ctrl.tuned_for is not None:
        mine = (robot.diameter, robot.step, robot.margin)
        diff = [
            f"{k} {a:g} m, not {b:g} m"
            for k, a, b in zip(("diameter", "step", "margin"), ctrl.tuned_for, mine)
            if a != b
        ]
        if diff:
            raise ValueError(f"{ctrl.source}: tuned for another robot ({', '.join(diff)})")
    evaluated = {sc.name for sc in scenarios}
    overlap = sorted(evaluated & set(ctrl.tuned_on))
    if overlap:
        raise ValueError(
            f"{ctrl.source}: tuned on {len(overlap)} of the evaluated worlds ({', '.join(overlap[:3])}"
            f"{', ...' if len(overlap) > 3 else ''}): tuned values must come from other worlds (barn-train)"
        )


def barn_benchmark(
    scenarios: Sequence[Scenario],
    *,
    tuned: Sequence[str | Path] = (),
    robot: RobotConfig = JACKAL,
    protocol: Protocol | None = None,
    label: str = "",
    command: str = "",
    headroom: float | None = None,
    dwa: bool = False,
    diff_drive: bool = False,
    drive: DiffDriveConfig | None = None,
) -> tuple[dict[str, Any], BarnRun]:
    """``vo-gym barn``: the default controllers and the tuned ones (``tuned``: ``vo-gym tune --json`` files)
    on ``scenarios``; returns the results (the JSON of :func:`write_results`) and the run (its paths).

    The results: ``speed_m_per_s``, ``robot_diameter``, ``controllers`` (``name, mode, params, success,
    collision, timeout, mean_time, mean_score, worlds`` and the rest of :func:`summarise`, ``source``,
    ``tuned_on``), and ``robot``, ``protocol``, ``scenarios`` (``label``), ``L_opt`` (what it is),
    ``command``, ``seconds``; with ``headroom`` (a lam grid resolution), :func:`lambda_headroom` in each
    mode (``headroom``, with the tuned lam of each mode beside it), and with the gains (and lookahead) of each
    ``apf-vo-tuned-gains`` controller (its lam beside it); with ``dwa``, :func:`dwa_log` (``reference``).

    Every row carries ``robot`` (``holonomic`` or ``diff-drive``), ``controller`` (``apf``, ``apf-vo`` or
    ``dwa``) and ``step_us`` (its batched rollout's wall time per robot per step, microseconds). With
    ``diff_drive``, the rows of the differential-drive robot (``drive``, BARN's Jackal at 20 Hz by default)
    follow: :func:`default_drive_controllers` and the diff-drive files among ``tuned`` (``vo-gym tune --robot
    diff-drive --json``), run by :func:`run_drive_benchmark`, with ``decision_us`` (the controller's compute
    time per decision); ``diff_drive`` in the results holds that robot, its protocol and its wall time, and
    the run returned holds that run as ``extra["drive_run"]`` (a :class:`DriveRun`).
    """
    t0 = time.perf_counter()
    scs = list(scenarios)
    ctrls: list[Controller] = list(default_controllers())
    dctrls: list[DriveController] = list(default_drive_controllers()) if diff_drive else []
    drive = drive or DiffDriveConfig()
    drobot = robot_config(drive, robot.radius, robot.margin)
    for path in tuned:
        c = read_tuned(path)
        if isinstance(c, DriveController):
            if not diff_drive:
                raise ValueError(f"{c.source}: tuned for the diff-drive robot: add --diff-drive")
            _check_tuned(c, drobot, scs)
            dctrls.append(c)
        else:
            _check_tuned(c, robot, scs)
            ctrls.append(c)
    protocol = protocol or Protocol()
    run = run_benchmark(scs, ctrls, robot, protocol)
    rows = [_row(c, per, scs, us) for c, per, us in zip(ctrls, run.worlds, run.extra["step_us"])]
    drun = None
    if dctrls:
        drun = run_drive_benchmark(scs, dctrls, drive, protocol, radius=robot.radius, margin=robot.margin)
        rows += [_row(c, per, scs, us) for c, per, us in zip(dctrls, drun.worlds, drun.extra["step_us"])]
    L_what = sorted(set(run.extra["L_opt"]))
    out: dict[str, Any] = {
        "speed_m_per_s": protocol.speed(robot),
        "robot_diameter": robot.diameter,
        "robot": {"shape": "disc", **robot.to_dict()},
        "protocol": {**protocol.to_dict(), "planner": "constant step, holonomic, kinematic"},
        "scenarios": label or _tuned_label(tuple(sc.name for sc in scs)),
        "L_opt": " / ".join(L_what),
        "controllers": rows,
        "benchmark_seconds": round(run.seconds, 3),
    }
    if headroom is not None:
        out["headroom"] = [
            lambda_headroom(
                scs, robot, protocol, mode=mode, resolution=headroom, tuned=_tuned_lam(ctrls, mode)
            )
            for mode in MODES
        ] + [
            lambda_headroom(
                scs,
                robot,
                protocol,
                mode=c.mode,
                resolution=headroom,
                lookahead=c.lookahead,
                eta=c.eta,
                rho0=c.rho0,
                tuned=c.lam,
            )  # fmt: skip
            for c in ctrls
            if c.name == "apf-vo-tuned-gains"
        ]
    if dwa:
        out["reference"] = dwa_log()
    if drun is not None:
        out["diff_drive"] = {
            "speed_m_per_s": drive.max_speed,
            "robot": {"shape": "disc", "diameter": robot.diameter, "margin": robot.margin, **drive.to_dict()},
            "tracking": TrackingConfig().to_dict(),
            "protocol": {**drun.protocol.to_dict(), "planner": "differential drive, BARN's Jackal limits"},
            "benchmark_seconds": round(drun.seconds, 3),
        }
    out["seconds"] = round(time.perf_counter() - t0, 3)
    if command:
        out["command"] = command
    if drun is not None:
        run.extra["drive_run"] = drun
    return out, run


def _row(c: Controller, per: list[dict[str, Any]], scs: Sequence[Scenario], step_us: float) -> dict[str, Any]:
    """A controller's entry of the results (see :func:`barn_benchmark`)."""
    s = summarise(per)
    return {
        "name": c.name,
        "mode": c.mode,
        "robot": c.robot,
        "controller": c.kind,
        "params": c.params(scs[0]),
        "success": s.pop("success"),
        "collision": s.pop("collision"),
        "timeout": s.pop("timeout"),
        "mean_time": s.pop("mean_time"),
        "mean_score": s.pop("mean_score"),
        **s,
        "step_us": step_us,
        "source": c.source,
        "tuned_on": _tuned_label(c.tuned_on),
        "worlds": per,
    }


def _tuned_lam(ctrls: Sequence[Controller], mode: str) -> float | None:
    for c in ctrls:
        if c.name == "apf-vo-tuned" and c.mode == mode:
            return c.lam
    return None


def _tuned_label(names: tuple[str, ...]) -> str:
    """``barn-train`` or ``barn-test`` when ``names`` are exactly that set, else the names (shortened)."""
    from vo_gym.core.barn import BARN_TEST_WORLDS, BARN_TRAIN_WORLDS

    if not names:
        return ""
    for label, worlds in (("barn-train", BARN_TRAIN_WORLDS), ("barn-test", BARN_TEST_WORLDS)):
        if list(names) == [f"barn:{i}" for i in worlds]:
            return f"{label} ({len(worlds)} worlds)"
        for k in range(2, len(worlds)):  # every k-th world of the set (vo-gym tune --every k)
            if len(names) > 1 and list(names) == [f"barn:{i}" for i in list(worlds)[::k]]:
                return f"{label}, every {k}th world ({len(names)} worlds)"
    return ", ".join(names) if len(names) <= 4 else f"{names[0]} + {len(names) - 1} more"


def _json_ready(x: Any) -> Any:
    """``x`` with non-finite floats as ``None`` (JSON has neither inf nor NaN)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    return x


def write_results(results: dict[str, Any], path: str | Path) -> Path:
    """Write the results of :func:`barn_benchmark` to ``path`` as JSON, atomically."""
    p = Path(path)
    if p.suffix.lower() != ".json":
        raise ValueError(f"the results file must end in .json, got {str(p)!r}")
    return write_text_atomic(p, json.dumps(_json_ready(results), indent=1) + "\n")
