"""The paper's analytic plant: the nonlinear model of eq. (5) integrated with fixed-step RK4.

Input torques d(t) and pushes are evaluated at every RK4 stage, on the half-open interval of each
step (the last stage takes the value just before the step's end); the heading-frame kinematics give
the floor path (x_w, y_w). Conditions, as far as the contact-free model can express them:
- push(t): its component along the heading F_h enters as the generalized forces
  (Q_x, Q_θ) = (F_h, F_h l cos θ) (virtual work on the CoM at x + l sin θ); the lateral component
  would only roll the robot, which the model excludes.
- set_slope(angle, direction): g → g cos α in eq. (5), plus the along-floor gravity
  a_t = −g sin α cos(ψ − direction) as (Q_x, Q_θ) = ((M + 2m) a_t, M l a_t cos θ).
- set_friction: not representable (the model rolls without slip): ConditionError.
- add_payload(mass, height): the body becomes plant_api.payload_params'.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from twir_mj.model import accelerations, coefficients
from twir_mj.params import Params
from twir_mj.plant_api import ConditionError, DisturbanceFn, PushFn, payload_params
from twir_mj.state import NX, S

__all__ = ["AnalyticPlant"]

Vector = NDArray[np.float64]


class AnalyticPlant:
    """The paper's nonlinear model, eq. (5), integrated with fixed-step RK4."""

    def __init__(self, params: Params, substeps: int = 2) -> None:
        if substeps < 1:
            raise ValueError("substeps must be ≥ 1")
        self.params = params
        self._params0 = params
        self.substeps = substeps
        self._x = np.zeros(NX)
        self._xy = np.zeros(2)
        self._slope = (0.0, 0.0)  # (angle, uphill direction) [rad]
        self._p_eff = params  # params with g → g cos(slope)
        self._coef = coefficients(params)  # eq. (5)'s coefficients of _p_eff
        self.failure_reason = ""

    can_slip = False
    """The model rolls without slip."""
    measures_contact = False
    """A contact-free model: no contact forces to measure."""
    has_imu = False
    """No sensor model: the state itself is what it reports."""

    def contact_forces(self) -> Vector:
        raise ConditionError("the analytic plant has no contacts: contact forces need --plant mujoco")

    def enable_imu(self) -> None:
        raise ConditionError("the analytic plant has no IMU: sensor.model imu needs --plant mujoco")

    def imu_reading(self) -> tuple[Vector, Vector, Vector]:
        raise ConditionError("the analytic plant has no IMU: sensor.model imu needs --plant mujoco")

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""
        self._slope = (float(angle), float(direction))
        self._p_eff = replace(self.params, g=self.params.g * math.cos(angle))
        self._coef = coefficients(self._p_eff)

    def set_friction(self, mu: float) -> None:
        raise ConditionError("the analytic plant rolls without slip: a friction change needs --plant mujoco")

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload to the body from now on (see the module docstring)."""
        self.params = payload_params(self.params, mass, height)
        self.set_slope(*self._slope)

    def _generalized_accel(self, x: Vector, f_heading: float) -> tuple[float, float]:
        """(ẍ, θ̈) [m/s², rad/s²] of the extra generalized forces of a push / slope (mass matrix of eq. 5)."""
        p = self.params
        th = x[S.THETA]
        a_t = -p.g * math.sin(self._slope[0]) * math.cos(x[S.PSI] - self._slope[1])  # along-floor gravity
        q_x = f_heading + (p.M + 2 * p.m) * a_t
        q_th = (f_heading + p.M * a_t) * p.l * math.cos(th)
        a = p.M + 2 * p.m + 2 * p.J / p.r**2
        b = p.M * p.l * math.cos(th)
        c = p.M * p.l**2 + p.I2
        det = a * c - b * b
        return (c * q_x - b * q_th) / det, (a * q_th - b * q_x) / det

    def reset(self, x0: Vector) -> None:
        """Place the robot at x0 on the plant as built (level floor, no payload)."""
        self.params = self._params0
        self.set_slope(0.0, 0.0)
        self.failure_reason = ""
        self._x = np.array(x0, dtype=float)
        psi = float(x0[S.PSI])
        self._xy = float(x0[S.X]) * np.array([math.cos(psi), math.sin(psi)])

    def sense(self) -> Vector:
        return self._x.copy()

    def position_xy(self) -> Vector:
        return self._xy.copy()

    def _rhs(
        self, t: float, y: list[float], u_l: float, u_r: float, disturbance: DisturbanceFn, push: PushFn | None
    ) -> list[float]:
        """d/dt of y = [paper state (6), x_w, y_w] at time t, on plain floats (eq. 5 plus the floor path)."""
        d = disturbance(t)
        psi, speed = y[S.PSI], y[S.DX]
        dy = list(accelerations(self._coef, y[S.THETA], speed, y[S.DTHETA], y[S.DPSI], u_l + float(d[0]), u_r + float(d[1])))
        if push is not None or self._slope[0] != 0.0:
            f = push(t) if push is not None else np.zeros(2)
            ddx, ddth = self._generalized_accel(y, float(f[0] * math.cos(psi) + f[1] * math.sin(psi)))
            dy[S.DX] += ddx
            dy[S.DTHETA] += ddth
        dy.append(speed * math.cos(psi))
        dy.append(speed * math.sin(psi))
        return dy

    def advance(
        self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float, push: PushFn | None = None
    ) -> None:
        """Classical RK4 over [t0, t0 + duration] in `substeps` steps, on plain floats."""
        if self.failure_reason:
            return
        h = duration / self.substeps
        y = [*self._x.tolist(), *self._xy.tolist()]
        u_l, u_r = float(u[0]), float(u[1])
        t = t0
        try:
            with np.errstate(all="ignore"):
                for j in range(self.substeps):
                    t = t0 + j * h
                    # Inputs act on the half-open [t, t + h), as MuJoCo samples them at the start of
                    # each physics step: the last stage takes their value just before the step's end
                    # (by 1e-9 h, far above the rounding of t0 + (j + 1) h, far below any input's
                    # time scale), so a step switching at a control instant acts from that instant.
                    t_end = t0 + (j + 1) * h - 1e-9 * h
                    k1 = self._rhs(t, y, u_l, u_r, disturbance, push)
                    k2 = self._rhs(t + h / 2, [a + h / 2 * b for a, b in zip(y, k1)], u_l, u_r, disturbance, push)
                    k3 = self._rhs(t + h / 2, [a + h / 2 * b for a, b in zip(y, k2)], u_l, u_r, disturbance, push)
                    k4 = self._rhs(t_end, [a + h * b for a, b in zip(y, k3)], u_l, u_r, disturbance, push)
                    y = [a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
        except (ValueError, OverflowError, ZeroDivisionError) as exc:  # math.cos(inf): a state it cannot take
            self.failure_reason = f"analytic model: state out of range at t = {t:.4f} s ({exc})"
            y = [math.nan] * len(y)
        if not self.failure_reason and not all(math.isfinite(v) for v in y):
            self.failure_reason = f"analytic model: state not finite at t = {t0 + duration:.4f} s"
        self._x, self._xy = np.array(y[:NX]), np.array(y[NX:])
