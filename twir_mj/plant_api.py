"""What the closed loop needs from a plant: the `Plant` interface, its input signals and names.

Both plants (`twir_mj.mujoco_plant.MujocoPlant`, `twir_mj.analytic_plant.AnalyticPlant`) take,
over one control period, a held torque command u [N·m] plus an input disturbance d(t) [N·m]
the controller does not see, and an optional horizontal push on the body; they report the paper
state afterwards. This module imports neither MuJoCo nor a plant.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import BadInput
from twir_mj.params import Params

__all__ = ["Plant", "DisturbanceFn", "PushFn", "ConditionError", "payload_params", "no_disturbance", "PLANTS"]

Vector = NDArray[np.float64]

DisturbanceFn = Callable[[float], Vector]
"""Input disturbance at time t [s] → [d_L, d_R] [N·m], added to the wheel torques."""

PushFn = Callable[[float], Vector]
"""Horizontal force on the body at time t [s] → world (F_x, F_y) [N], at the body's CoM."""

PLANTS = ("mujoco", "analytic")
"""Plant names, the same in code (`twir_mj.plants.make_plant`) and on the command line."""


class ConditionError(BadInput):
    """A condition (friction change, …) this plant cannot represent; says which plant can (exit 2)."""


def no_disturbance(t: float) -> Vector:
    """d(t) = 0 [N·m]."""
    return np.zeros(2)


def payload_params(p: Params, mass: float, height: float) -> Params:
    """The body with a payload of `mass` [kg] at `height` [m] above the axle: the paper's body of
    mass M + m_p with CoM at (M l + m_p h)/(M + m_p) (derived inertias follow from M and l)."""
    M = p.M + mass
    return replace(p, M=M, l=(p.M * p.l + mass * height) / M)


class Plant(Protocol):
    """Everything the closed loop (`twir_mj.env.Environment`) uses of a plant."""

    params: Params
    """The plant's true parameters (a payload changes them); never shown to a controller."""
    failure_reason: str
    """Why the state stopped being finite (e.g. MuJoCo's warning), "" while it is."""
    can_slip: bool
    """Whether wheel–floor friction is modelled (so a friction change means something)."""
    measures_contact: bool
    """Whether `contact_forces` measures the wheels' contact forces (MuJoCo) or has none (analytic)."""
    has_imu: bool
    """Whether the plant can read an IMU and wheel encoders (`enable_imu`, `imu_reading`)."""

    def reset(self, x0: Vector) -> None:
        """Place the robot at paper state x0 (rolling without slip) at t = 0, on a level floor."""

    def sense(self) -> Vector:
        """The current paper state [x, θ, ψ, ẋ, θ̇, ψ̇], shape (6,); NaN once diverged."""

    def position_xy(self) -> Vector:
        """World position of the axle midpoint on the floor [m], shape (2,)."""

    def advance(
        self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float, push: PushFn | None = None
    ) -> None:
        """Hold torque u over [t0, t0 + duration], adding disturbance(t) to it and pushing with push(t)."""

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""

    def set_friction(self, mu: float) -> None:
        """Wheel–floor sliding friction from now on; ConditionError where `can_slip` is False."""

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload of `mass` [kg] at `height` [m] above the axle from now on (payload_params)."""

    def contact_forces(self) -> Vector:
        """Each wheel's (normal, |tangential|) contact force [N], shape (2, 2); ConditionError where
        `measures_contact` is False."""
        ...

    def enable_imu(self) -> None:
        """Read the IMU from now on; ConditionError where `has_imu` is False."""

    def imu_reading(self) -> tuple[Vector, Vector, Vector]:
        """Accelerometer [m/s²] (3,), gyro [rad/s] (3,), wheel hinge angles [rad] (2,)."""
        ...
