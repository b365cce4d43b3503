"""Validated configuration: the robot, the potential field, the fitness and the planner.

Every value is checked when the object is built. A bad value raises a :class:`ValueError` that
names the field, the value and what was expected; NaN and infinity are refused everywhere.
Units: metres for lengths, radians for angles, steps for counts.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

__all__ = [
    "RobotConfig",
    "FieldConfig",
    "FitnessConfig",
    "PlannerConfig",
    "StepSizeWarning",
    "MAX_ROBOT_LENGTH",
    "check_real",
    "check_lambdas",
]


#: The largest diameter, step and margin a :class:`RobotConfig` accepts, metres. The scenarios of
#: vo-gym are rooms of a few metres (the random arena is a 6 m square); a larger value is almost
#: certainly a unit mistake (millimetres for metres). To go beyond it, raise this constant (e.g.
#: ``vo_gym.core.config.MAX_ROBOT_LENGTH = 1000.0``) before building the robot.
MAX_ROBOT_LENGTH: float = 10.0


class StepSizeWarning(UserWarning):
    """The step size exceeds the robot radius (the paper's assumption 4)."""


def check_real(
    name: str,
    value: Any,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    integer: bool = False,
) -> float:
    """Return ``value`` as a float after checking that it is a finite real number.

    ``positive`` asks for ``value > 0``; ``nonnegative`` for ``value >= 0``; ``integer`` for a whole
    number. The error names ``name``, the value and what was expected.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r} of type {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and not v > 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if nonnegative and not v >= 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    if integer and v != int(v):
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    return v


def check_lambdas(lam: Any, name: str = "lam", *, allow_inf: bool = False) -> np.ndarray:
    """Return the robot size factors ``lam`` as a 1-D float64 array, each finite and >= 0 (``allow_inf``:
    or ``+inf``, the classic APF without a virtual obstacle)."""
    try:
        arr = np.atleast_1d(np.asarray(lam, dtype=np.float64))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number or an array of numbers, got {lam!r}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must hold at least one value, got an empty array")
    bad = ~np.isfinite(arr) & ~(allow_inf & (arr == np.inf))
    if bad.any():
        what = "finite or +inf (the classic APF)" if allow_inf else "finite"
        raise ValueError(f"{name} must be {what}, got {float(arr[bad][0])!r} at index {int(np.argmax(bad))}")
    neg = arr < 0
    if neg.any():
        raise ValueError(
            f"{name} must be >= 0 (the robot size factor), got {arr[neg][0]!r} at index {int(np.argmax(neg))}"
        )
    return arr


class _Config:
    """Shared helpers: conversion to and from plain dictionaries."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)  # type: ignore[call-overload]

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, *, where: str = ""):
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise ValueError(f"{where or cls.__name__} must be a table of fields, got {data!r}")
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(
                f"{where or cls.__name__}: unknown field(s) {unknown}; expected some of {sorted(known)}"
            )
        return cls(**data)

    def replace(self, **changes: Any):
        return replace(self, **changes)  # type: ignore[type-var]


@dataclass(frozen=True)
class RobotConfig(_Config):
    """A disc robot that moves a constant ``step`` per control step.

    Attributes:
        diameter: robot diameter in metres (> 0). The radius ``R_r`` is half of it.
        step: distance moved per step in metres (> 0). Above the radius it warns
            (:class:`StepSizeWarning`): the paper assumes ``step <= R_r``.
        margin: the clearance wanted around obstacles, in metres (>= 0).

    Each of the three is at most :data:`MAX_ROBOT_LENGTH` (10 m).
    """

    diameter: float = 0.3
    step: float = 0.1
    margin: float = 0.113

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", check_real("diameter", self.diameter, positive=True))
        object.__setattr__(self, "step", check_real("step", self.step, positive=True))
        object.__setattr__(self, "margin", check_real("margin", self.margin, nonnegative=True))
        cap = float(MAX_ROBOT_LENGTH)
        for name in ("diameter", "step", "margin"):
            v = getattr(self, name)
            if v > cap:
                raise ValueError(
                    f"{name} must be at most {cap:g} m (vo_gym.core.config.MAX_ROBOT_LENGTH: a larger robot "
                    f"is almost certainly a unit mistake; raise that constant to go beyond it), got {v!r}"
                )
        if self.step > self.radius:
            warnings.warn(
                f"step={self.step} exceeds the robot radius {self.radius} (diameter "
                f"{self.diameter}): the paper assumes step <= radius (its assumption 4)",
                StepSizeWarning,
                stacklevel=3,
            )

    @property
    def radius(self) -> float:
        """``R_r``, half the diameter, in metres."""
        return 0.5 * self.diameter


@dataclass(frozen=True)
class FieldConfig(_Config):
    """Gains of the potential field (docs/model.md, equations 3.1 to 3.4).

    Attributes:
        zeta: attractive gain (> 0).
        eta: repulsive gain of real and virtual obstacles (> 0).
        rho0: influence distance of an obstacle in metres (> 0); the paper uses 2 m.
    """

    zeta: float = 1.0
    eta: float = 1.0
    rho0: float = 2.0

    def __post_init__(self) -> None:
        for name in ("zeta", "eta", "rho0"):
            object.__setattr__(self, name, check_real(name, getattr(self, name), positive=True))


@dataclass(frozen=True)
class FitnessConfig(_Config):
    """Weights of the paper's fitness (equations 3.5 to 3.8, Algorithm 1).

    Attributes:
        w: penalty factor on ``safe`` where it is negative (Algorithm 1), >= 0; the paper uses 20.
        w1: weight of ``alphapath`` (>= 0).
        w2: weight of ``d`` (>= 0).
        S: normalising length of ``d`` in metres (> 0); the paper uses 2.
        band: positions with ``safe <= band`` form the window A..B, in metres (>= 0). ``None``
            (the default) means the robot's step size.
    """

    w: float = 20.0
    w1: float = 1.0
    w2: float = 1.0
    S: float = 2.0
    band: float | None = None

    def __post_init__(self) -> None:
        for name in ("w", "w1", "w2"):
            object.__setattr__(self, name, check_real(name, getattr(self, name), nonnegative=True))
        object.__setattr__(self, "S", check_real("S", self.S, positive=True))
        if self.band is not None:
            object.__setattr__(self, "band", check_real("band", self.band, nonnegative=True))

    def band_for(self, robot: RobotConfig) -> float:
        """The window's band in metres for ``robot`` (its step when ``band`` is None)."""
        return robot.step if self.band is None else float(self.band)


@dataclass(frozen=True)
class PlannerConfig(_Config):
    """Choices of the constant-step planner that docs/model.md leaves open.

    Attributes:
        budget_factor: the step budget is ``ceil(budget_factor * |goal - start| / step)`` (> 0).
        max_steps: an explicit step budget; overrides ``budget_factor`` when given (>= 1).
        rho_floor: distances below this (metres, > 0) are raised to it inside the repulsion, so
            that a robot at or inside an obstacle gets a large finite push rather than a division
            by zero or a sign flip.
    """

    budget_factor: float = 10.0
    max_steps: int | None = None
    rho_floor: float = 1e-6

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "budget_factor", check_real("budget_factor", self.budget_factor, positive=True)
        )
        if self.max_steps is not None:
            v = check_real("max_steps", self.max_steps, positive=True, integer=True)
            object.__setattr__(self, "max_steps", int(v))
        object.__setattr__(self, "rho_floor", check_real("rho_floor", self.rho_floor, positive=True))

    def budget(self, distance: float, step: float) -> int:
        """The step budget for a start-goal ``distance`` and a ``step`` (both metres)."""
        if self.max_steps is not None:
            return self.max_steps
        return max(1, int(math.ceil(self.budget_factor * distance / step)))
