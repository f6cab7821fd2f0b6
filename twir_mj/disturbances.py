"""Unknown input disturbances d(t) = [d_L, d_R] [N·m], added to the wheel torques in the plant.

The controller never sees them; the closed loop logs their true value at every control instant.
They are functions of continuous time: MuJoCo samples them at each physics step, the analytic
plant at each RK4 stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["Disturbance", "Sinusoid", "Constant", "Step", "Ramp", "Sum", "Push", "PushSum", "PAPER_EQ46"]

Vector = NDArray[np.float64]


class Disturbance(Protocol):
    def __call__(self, t: float) -> Vector: ...


@dataclass(frozen=True, slots=True)
class Sinusoid:
    """d_i(t) = amplitude_i sin(frequency_i t + phase_i) + offset_i, per wheel (eq. 46's form).

    Units: amplitude and offset [N·m], frequency [rad/s], phase [rad].
    """

    amplitude: tuple[float, float]
    frequency: tuple[float, float]
    phase: tuple[float, float] = (0.0, 0.0)
    offset: tuple[float, float] = (0.0, 0.0)

    def __call__(self, t: float) -> Vector:
        a, w, p, o = self.amplitude, self.frequency, self.phase, self.offset
        return np.array([a[0] * math.sin(w[0] * t + p[0]) + o[0], a[1] * math.sin(w[1] * t + p[1]) + o[1]])


@dataclass(frozen=True, slots=True)
class Constant:
    """A constant torque on each wheel [N·m]."""

    value: tuple[float, float]

    def __call__(self, t: float) -> Vector:
        return np.array(self.value, dtype=float)


@dataclass(frozen=True, slots=True)
class Step:
    """A torque [N·m] switched on at t_on [s] (and off at t_off, if given)."""

    value: tuple[float, float]
    t_on: float = 0.0
    t_off: float = math.inf

    def __call__(self, t: float) -> Vector:
        on = self.t_on <= t < self.t_off
        return np.array(self.value, dtype=float) if on else np.zeros(2)


@dataclass(frozen=True, slots=True)
class Ramp:
    """A torque [N·m] rising linearly from 0 at t_on [s] to `value` at t_on + rise_time, then held
    (until t_off, if given). Continuous-time: sampled per physics step / RK4 stage like the others."""

    value: tuple[float, float]
    t_on: float = 0.0
    rise_time: float = 1.0
    t_off: float = math.inf

    def __call__(self, t: float) -> Vector:
        if t < self.t_on or t >= self.t_off:
            return np.zeros(2)
        frac = min(1.0, (t - self.t_on) / self.rise_time)
        return frac * np.array(self.value, dtype=float)


@dataclass(frozen=True, slots=True)
class Push:
    """A horizontal force on the body [N], world frame (F_x, F_y), at the body's centre of mass,
    over [t_on, t_on + duration) [s]. Not an input torque: the plant applies it (MuJoCo through
    xfrc_applied on the chassis, the analytic plant as generalized forces), once per physics step."""

    force: tuple[float, float]
    t_on: float = 0.0
    duration: float = 0.05

    def __call__(self, t: float) -> Vector:
        on = self.t_on <= t < self.t_on + self.duration
        return np.array(self.force, dtype=float) if on else np.zeros(2)


@dataclass(frozen=True, slots=True)
class PushSum:
    """The sum of several pushes (zero when empty): t [s] → world (F_x, F_y) [N]."""

    parts: Sequence[Push] = ()

    def __call__(self, t: float) -> Vector:
        total = np.zeros(2)
        for part in self.parts:
            total += part(t)
        return total


@dataclass(frozen=True, slots=True)
class Sum:
    """The sum of several disturbances (zero when empty)."""

    parts: Sequence[Disturbance] = ()

    def __call__(self, t: float) -> Vector:
        total = np.zeros(2)
        for part in self.parts:
            total += part(t)
        return total


PAPER_EQ46 = Sinusoid(
    amplitude=(0.3, 0.4), frequency=(1.0, 2.0), phase=(math.pi / 6, math.pi / 4), offset=(0.2, -0.2)
)
"""Eq. (46): d = [0.3 sin(t + π/6) + 0.2, 0.4 sin(2t + π/4) − 0.2] N·m."""
