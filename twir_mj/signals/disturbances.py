"""Unknown input disturbances d(t) = [d_L, d_R] [N·m], added to the wheel torques in the plant.

The controller never sees them; the closed loop logs their true value at every control instant.
They are functions of continuous time: MuJoCo samples them at each physics step, the analytic
plant at each RK4 stage.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["Disturbance", "Sinusoid", "Constant", "Step", "Ramp", "Sum", "Push", "PushSum", "PAPER_EQ46", "pair_sampler", "no_disturbance"]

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


def no_disturbance(t: float) -> tuple[float, float]:
    """d(t) = 0 [N·m]: a plant's sampler before its first advance (a module function, so that a
    plant holding it pickles; `pair_sampler`'s closures do not, and are dropped by the plants'
    __getstate__ and rebuilt on the next advance — the same function of t, the same bits)."""
    return 0.0, 0.0


def pair_sampler(disturbance: Disturbance) -> Callable[[float], tuple[float, float]]:
    """t [s] → (d_L, d_R) [N·m] as two Python floats, bit for bit `disturbance(t)`'s entries, for the
    integrators' inner loop: the known disturbances (`Sinusoid`, `Constant`, `Step`, `Ramp` and `Sum`
    of a tuple of them) without building arrays; anything else through `disturbance(t)` itself.

    The arithmetic is that of `__call__`, in the same order: numpy's float64 operations on the
    entries round as Python's float operations, and `Sum` adds its parts onto 0.0 in turn.
    """
    kind = type(disturbance)
    if kind is Sinusoid:
        (a0, a1), (w0, w1), (p0, p1), (o0, o1) = (
            disturbance.amplitude, disturbance.frequency, disturbance.phase, disturbance.offset)
        a0, a1, w0, w1, p0, p1, o0, o1 = map(float, (a0, a1, w0, w1, p0, p1, o0, o1))
        sin = math.sin

        def sinusoid(t: float) -> tuple[float, float]:
            return a0 * sin(w0 * t + p0) + o0, a1 * sin(w1 * t + p1) + o1

        return sinusoid
    if kind is Constant:
        v0, v1 = (float(v) for v in np.array(disturbance.value, dtype=float))
        return lambda t: (v0, v1)
    if kind is Step:
        v0, v1 = (float(v) for v in np.array(disturbance.value, dtype=float))
        t_on, t_off = disturbance.t_on, disturbance.t_off
        return lambda t: (v0, v1) if t_on <= t < t_off else (0.0, 0.0)
    if kind is Ramp:
        v0, v1 = (float(v) for v in np.array(disturbance.value, dtype=float))
        t_on, t_off, rise = disturbance.t_on, disturbance.t_off, disturbance.rise_time

        def ramp(t: float) -> tuple[float, float]:
            if t < t_on or t >= t_off:
                return 0.0, 0.0
            frac = float(min(1.0, (t - t_on) / rise))
            return frac * v0, frac * v1

        return ramp
    if kind is Sum and isinstance(disturbance.parts, tuple):
        parts = tuple(pair_sampler(part) for part in disturbance.parts)
        if not parts:
            return lambda t: (0.0, 0.0)
        if len(parts) == 1 and type(disturbance.parts[0]) is Sinusoid:  # eq. (46)'s form, in one call
            part = disturbance.parts[0]
            a0, a1, w0, w1, p0, p1, o0, o1 = map(float, (*part.amplitude, *part.frequency, *part.phase, *part.offset))
            sin = math.sin

            def sum_of_sinusoid(t: float) -> tuple[float, float]:
                return 0.0 + (a0 * sin(w0 * t + p0) + o0), 0.0 + (a1 * sin(w1 * t + p1) + o1)

            return sum_of_sinusoid
        if len(parts) == 1:
            (only,) = parts

            def sum_of_one(t: float) -> tuple[float, float]:
                d0, d1 = only(t)
                return 0.0 + d0, 0.0 + d1

            return sum_of_one

        def sum_of_parts(t: float) -> tuple[float, float]:
            s0 = s1 = 0.0
            for part in parts:
                d0, d1 = part(t)
                s0 += d0
                s1 += d1
            return s0, s1

        return sum_of_parts

    def generic(t: float) -> tuple[float, float]:
        d = disturbance(t)
        return float(d[0]), float(d[1])

    return generic
