"""When a run ends early, and why in words: the one rule that `simulate`, the batched engine and
the Gymnasium engines apply.

A run has diverged when the plant's true state is not finite (the plant's own `failure_reason`
where it has one), the robot has fallen when |θ_true| > π/2, and the run has diverged when the
controller returns a torque that is not finite, in this precedence. `termination` is the check
of one robot (on Python floats: it runs once per control period), `state_checks` the same rule
on (m, 6) arrays of many.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.state import S

__all__ = [
    "FALL_PITCH",
    "Status",
    "COMPLETED",
    "FELL",
    "DIVERGED",
    "STATE_NOT_FINITE",
    "Termination",
    "fell_reason",
    "non_finite_torque",
    "termination",
    "state_checks",
    "torque_finite",
    "torques_finite",
]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

FALL_PITCH: Final = math.pi / 2
"""|θ| beyond which the robot has fallen over [rad]."""

Status = Literal["completed", "fell", "diverged"]
"""How a run ended."""
COMPLETED: Final = "completed"
FELL: Final = "fell"
DIVERGED: Final = "diverged"

STATE_NOT_FINITE: Final = "the plant's state is not finite"
"""The reason of a divergence where the plant names none of its own."""


@dataclass(frozen=True, slots=True)
class Termination:
    """Why a run cannot go on: the robot fell, or the simulation diverged; `reason` in words."""

    status: Literal["fell", "diverged"]
    reason: str


def fell_reason(theta: float) -> str:
    """The reason of a fall at pitch θ [rad]."""
    return f"|θ| = {abs(theta):.4g} rad > π/2"


def non_finite_torque(controller: str, t: float) -> Termination:
    """The termination of a run whose controller (by name) returned a torque that is not finite
    at control instant t [s]."""
    return Termination(DIVERGED, f"{controller} returned a non-finite torque at t = {t:.6g} s")


def termination(x_true: Array, failure: str = "") -> Termination | None:
    """Diverged (x_true (6,) not finite: `failure`, else STATE_NOT_FINITE) or fell
    (|θ| > FALL_PITCH), else None; on Python floats (no numpy call per control period)."""
    x = x_true.tolist()
    if not math.isfinite(sum(x)) and not all(map(math.isfinite, x)):  # the sum is finite when all are
        return Termination(DIVERGED, failure or STATE_NOT_FINITE)
    theta = x[S.THETA]
    if abs(theta) > FALL_PITCH:
        return Termination(FELL, fell_reason(theta))
    return None


def state_checks(x_true: Array) -> tuple[Mask, Mask]:
    """`termination`'s rule on the rows of x_true (m, 6): (finite, fell) per row, where a robot
    whose state is not finite has not fallen (divergence goes first)."""
    finite = np.isfinite(x_true).all(axis=1)
    return finite, finite & (np.abs(x_true[:, S.THETA]) > FALL_PITCH)


def torque_finite(u: object) -> bool:
    """np.all(np.isfinite(u)), without numpy's per-call overhead for a 1-D float array."""
    if type(u) is np.ndarray and u.ndim == 1 and u.dtype.kind == "f":
        vals = u.tolist()
        return math.isfinite(sum(vals)) or all(map(math.isfinite, vals))  # the sum is finite when all are
    return bool(np.all(np.isfinite(u)))


def torques_finite(u: Array) -> Mask:
    """Per row of u (m, 2): is the torque finite."""
    return np.isfinite(u).all(axis=1)
