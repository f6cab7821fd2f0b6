"""The scenario's signals: the reference x_d(t) and the input disturbances d(t) and pushes.

One spec per kind (`kind` chooses it in the file), each building its `twir_mj.signals` object
(`build()`): the references in `ReferenceSpec`, the disturbances in `DisturbanceSpec`. Numbers
the signals divide by, square or take the sine of are bounded here, each with its reason.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

from pydantic import Field, Strict, model_validator

from twir_mj.controllers.spec_base import Finite, PositiveFloat, StrictModel, listlike
from twir_mj.signals import disturbances, references

__all__ = [
    "ReferenceSpec",
    "SetpointSpec",
    "CircleSpec",
    "FigureEightSpec",
    "RoundedSquareSpec",
    "SpeedProfileSpec",
    "DisturbanceSpec",
    "SinusoidSpec",
    "ConstantSpec",
    "StepSpec",
    "RampSpec",
    "PushSpec",
    "Time",
    "Pair",
    "Scale",
    "Frequency",
    "FrequencyPair",
    "MAX_FREQUENCY",
    "SCALE_MIN",
    "SCALE_MAX",
]

MAX_FREQUENCY = 1e6
"""Largest |frequency| [rad/s] and |phase| [rad] of a sinusoid: sin(ω t + φ) must stay finite
(math.sin(inf) raises) for t ≤ MAX_DURATION; 10⁶ rad/s is far beyond the physics step's Nyquist."""
SCALE_MIN, SCALE_MAX = 1e-6, 1e6
"""Bounds of the reference shapes' scales that are divided by or squared (a figure-eight's
period, a speed profile's distance, speed and acceleration): inside, ω², t_a² stay finite."""

Time = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False)]  # [s] an event's time; finite
Pair = Annotated[tuple[Finite, Finite], listlike]  # one value per wheel (or F_x, F_y)
Scale = Annotated[float, Strict(), Field(ge=SCALE_MIN, le=SCALE_MAX, allow_inf_nan=False)]
Frequency = Annotated[float, Strict(), Field(ge=-MAX_FREQUENCY, le=MAX_FREQUENCY, allow_inf_nan=False)]
FrequencyPair = Annotated[tuple[Frequency, Frequency], listlike]


# References ---------------------------------------------------------------------------------------


class SetpointSpec(StrictModel):
    """Constant setpoint: x [m], θ [rad], ψ [rad], zero rates (references.Setpoint)."""

    kind: Literal["setpoint"]
    x: Finite = 0.0
    theta: Finite = 0.0
    psi: Finite = 0.0

    def build(self) -> references.Reference:
        return references.Setpoint(self.x, self.theta, self.psi)


class CircleSpec(StrictModel):
    """Circle of case 4: x_d = x0 + speed t, ψ_d = ψ0 + yaw_rate t (references.Circle)."""

    kind: Literal["circle"]
    speed: Finite = 1.125  # [m/s]
    yaw_rate: Finite = 0.25  # [rad/s]
    psi0: Finite = math.pi / 2  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.Circle(self.speed, self.yaw_rate, self.psi0, self.x0)


class FigureEightSpec(StrictModel):
    """Figure-eight: ψ_d = ψ0 + amplitude sin(2π t/period), x_d = x0 + speed t (references.FigureEight)."""

    kind: Literal["figure_eight"]
    speed: Finite = 0.5  # [m/s]
    period: Scale = 20.0  # [s]
    amplitude: Finite = references.J0_FIRST_ZERO  # [rad]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.FigureEight(self.speed, self.period, self.amplitude, self.psi0, self.x0)


class RoundedSquareSpec(StrictModel):
    """Square of sides `side` joined by quarter circles of `radius`, at `speed` (references.RoundedSquare)."""

    kind: Literal["rounded_square"]
    speed: Finite = 0.5  # [m/s]
    side: PositiveFloat = 1.0  # [m]
    radius: PositiveFloat = 0.3  # [m]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.RoundedSquare(self.speed, self.side, self.radius, self.psi0, self.x0)


class SpeedProfileSpec(StrictModel):
    """Straight run with a trapezoidal speed profile (references.SpeedProfile)."""

    kind: Literal["speed_profile"]
    distance: Scale = 2.0  # [m]
    max_speed: Scale = 0.5  # [m/s]
    max_accel: Scale = 0.5  # [m/s²]
    t_start: Time = 0.0  # [s]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.SpeedProfile(self.distance, self.max_speed, self.max_accel, self.t_start, self.psi0, self.x0)


ReferenceSpec = Annotated[
    Union[SetpointSpec, CircleSpec, FigureEightSpec, RoundedSquareSpec, SpeedProfileSpec], Field(discriminator="kind")
]


# Input disturbances and pushes ----------------------------------------------------------------


class SinusoidSpec(StrictModel):
    """d_i(t) = amplitude_i sin(frequency_i t + phase_i) + offset_i per wheel (eq. 46's form)."""

    kind: Literal["sinusoid"]
    amplitude: Pair  # [N·m]
    frequency: FrequencyPair  # [rad/s]
    phase: FrequencyPair = (0.0, 0.0)  # [rad]
    offset: Pair = (0.0, 0.0)  # [N·m]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Sinusoid(self.amplitude, self.frequency, self.phase, self.offset)


class ConstantSpec(StrictModel):
    """A constant torque on each wheel over the whole run."""

    kind: Literal["constant"]
    value: Pair  # [N·m]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Constant(self.value)


class _SwitchedOff(StrictModel):
    """A condition on over [t_on, t_off): t_off, when given, comes after t_on."""

    @model_validator(mode="after")
    def _on_before_off(self) -> Any:
        t_on, t_off = getattr(self, "t_on"), getattr(self, "t_off")
        if not t_on < t_off:
            raise ValueError(f"t_off: expected a time after t_on = {t_on:g} s (got {t_off!r})")
        return self


class StepSpec(_SwitchedOff):
    """A torque switched on at t_on and off at t_off > t_on (never, when t_off is not given)."""

    kind: Literal["step"]
    value: Pair  # [N·m]
    t_on: Time = 0.0  # [s]
    t_off: Annotated[Time, Field(gt=0)] = math.inf  # [s]; the default (never) is the only infinite time

    def build(self) -> disturbances.Disturbance:
        return disturbances.Step(self.value, self.t_on, self.t_off)


class RampSpec(_SwitchedOff):
    """Input torque rising linearly from 0 at t_on to `value` at t_on + rise_time (per physics step)."""

    kind: Literal["ramp"]
    value: Pair  # [N·m]
    t_on: Time = 0.0  # [s]
    rise_time: PositiveFloat = 1.0  # [s]
    t_off: Annotated[Time, Field(gt=0)] = math.inf  # [s]; the default (never) is the only infinite time

    def build(self) -> disturbances.Disturbance:
        return disturbances.Ramp(self.value, self.t_on, self.rise_time, self.t_off)


class PushSpec(StrictModel):
    """Horizontal force on the body's CoM, world frame (F_x, F_y) [N], over [t_on, t_on + duration)
    (per physics step). Logged as f_push; not part of d_true (which is an input torque)."""

    kind: Literal["push"]
    force: Pair  # [N]
    t_on: Time = 0.0  # [s]
    duration: PositiveFloat = 0.05  # [s]

    def build(self) -> disturbances.Push:
        return disturbances.Push(self.force, self.t_on, self.duration)


DisturbanceSpec = Annotated[
    Union[SinusoidSpec, ConstantSpec, StepSpec, RampSpec, PushSpec], Field(discriminator="kind")
]
