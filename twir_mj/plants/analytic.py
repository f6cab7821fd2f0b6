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
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from twir_mj.signals import disturbances
from twir_mj.signals.disturbances import no_disturbance, pair_sampler
from twir_mj.model.equations import coefficients
from twir_mj.model.params import Params
from twir_mj.plants.api import ConditionError, DisturbanceFn, PushFn, payload_params
from twir_mj.model.state import NX, S

__all__ = ["AnalyticPlant"]

Vector = NDArray[np.float64]

_ZERO2 = np.zeros(2)  # the push when there is none (read only)
_NUMPY_FREE = (disturbances.Sinusoid, disturbances.Constant, disturbances.Step, disturbances.Ramp)


def _samples_without_numpy(d: object) -> bool:
    """Whether `pair_sampler(d)` runs on Python floats alone (no numpy overflow flags to silence)."""
    if type(d) is disturbances.Sum and isinstance(d.parts, tuple):
        return all(_samples_without_numpy(part) for part in d.parts)
    return type(d) in _NUMPY_FREE


class AnalyticPlant:
    """The paper's nonlinear model, eq. (5), integrated with fixed-step RK4."""

    def __init__(self, params: Params, substeps: int = 2) -> None:
        if substeps < 1:
            raise ValueError("substeps must be ≥ 1")
        self.params = params
        self._params0 = params
        self.substeps = substeps
        self._y = [0.0] * (NX + 2)  # [paper state (6), x_w, y_w] as floats
        self._slope = (0.0, 0.0)  # (angle, uphill direction) [rad]
        self._p_eff = params  # params with g → g cos(slope)
        self._coef = coefficients(params)  # eq. (5)'s coefficients of _p_eff
        self._d_src: object = None  # the disturbance whose sampler _d_pair is
        self._d_pair: Callable[[float], tuple[float, float]] = no_disturbance
        self._d_numpy = False
        self._refresh_constants()
        self.failure_reason = ""

    can_slip = False
    """The model rolls without slip."""
    measures_contact = False
    """A contact-free model: no contact forces to measure."""
    has_imu = False
    """No sensor model: the state itself is what it reports."""
    steps_physics = False
    """RK4 of the model itself: d(t) sampled at the stages (no physics-step tables)."""
    stage_inputs = True
    """`advance(..., inputs=)` takes d(t) and the push at the RK4 stage times as tables
    (`sim.tables.BlockTables`, analytic layout, one period as nested Python lists)."""

    def contact_forces(self) -> Vector:
        raise ConditionError("the analytic plant has no contacts: contact forces need --plant mujoco")

    def enable_imu(self) -> None:
        raise ConditionError("the analytic plant has no IMU: sensor.model imu needs --plant mujoco")

    def imu_reading(self) -> tuple[Vector, Vector, Vector]:
        raise ConditionError("the analytic plant has no IMU: sensor.model imu needs --plant mujoco")

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""
        self._slope = (float(angle), float(direction))
        self._p_eff = self.params.changed(g=self.params.g * math.cos(angle))
        self._coef = coefficients(self._p_eff)
        self._refresh_constants()

    def _refresh_constants(self) -> None:
        """The floats `advance` reads: eq. (5)'s coefficients of _p_eff, with the products of
        parameters alone that it forms (a·c of det, 2·k_i of the Coriolis term), and the push /
        slope mass-matrix groups of `_generalized_accel_at` (each the same expression, so the same value)."""
        k = self._coef
        self._k = (k.r, k.two_C, k.Ml, k.Mgl, k.k_i, k.k_yaw, k.a, k.c_, k.i_psi0, k.d, k.two_r, k.C_d2,
                   k.two_r2, k.a * k.c_, 2 * k.k_i)
        p = self.params
        a = p.M + 2 * p.m + 2 * p.J / p.r**2
        c = p.M * p.l**2 + p.I2
        self._k_push = (-p.g * math.sin(self._slope[0]), self._slope[1], p.M + 2 * p.m, p.M, p.l, p.M * p.l,
                        a, c, a * c)

    def set_friction(self, mu: float) -> None:
        raise ConditionError("the analytic plant rolls without slip: a friction change needs --plant mujoco")

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload to the body from now on (see the module docstring)."""
        self.params = payload_params(self.params, mass, height)
        self.set_slope(*self._slope)

    def _generalized_accel_at(self, th: float, psi: float, f_heading: float) -> tuple[float, float]:
        """(ẍ, θ̈) [m/s², rad/s²] of the extra generalized forces of a push / slope (mass matrix of
        eq. 5) at pitch th, heading psi [rad], heading force f_heading [N], on the precomputed groups."""
        g_sin, direction, M2m, M, l, Ml, a, c, a_c = self._k_push
        a_t = g_sin * math.cos(psi - direction)  # along-floor gravity
        q_x = f_heading + M2m * a_t
        q_th = (f_heading + M * a_t) * l * math.cos(th)
        b = Ml * math.cos(th)
        det = a_c - b * b
        return (c * q_x - b * q_th) / det, (a * q_th - b * q_x) / det

    def reset(self, x0: Vector) -> None:
        """Place the robot at x0 on the plant as built (level floor, no payload)."""
        self.params = self._params0
        self.set_slope(0.0, 0.0)
        self.failure_reason = ""
        x = np.array(x0, dtype=float)
        psi = float(x0[S.PSI])
        xy = float(x0[S.X]) * np.array([math.cos(psi), math.sin(psi)])
        self._y = x.tolist() + xy.tolist()

    def __getstate__(self) -> dict[str, object]:
        """For pickle and deepcopy: everything but the cached d(t) sampler (a closure of
        `disturbances.pair_sampler`), rebuilt from its disturbance on the next advance()."""
        state = self.__dict__.copy()
        state["_d_src"], state["_d_pair"] = None, no_disturbance
        return state

    def sense(self) -> Vector:
        return np.array(self._y[:NX])

    def position_xy(self) -> Vector:
        return np.array(self._y[NX:])

    def _sampler(self, disturbance: DisturbanceFn) -> tuple[Callable[[float], tuple[float, float]], bool]:
        """(t → (d_L, d_R) as floats, whether it goes through numpy), built once per disturbance object."""
        if disturbance is not self._d_src:
            self._d_pair = pair_sampler(disturbance)
            self._d_numpy = not _samples_without_numpy(disturbance)
            self._d_src = disturbance
        return self._d_pair, self._d_numpy

    def advance(
        self,
        u: Vector,
        disturbance: DisturbanceFn,
        t0: float,
        duration: float,
        push: PushFn | None = None,
        inputs: tuple[list[list[list[float]]], list[list[list[float]]] | None] | None = None,
    ) -> None:
        """Classical RK4 over [t0, t0 + duration] in `substeps` steps, on plain floats.

        The stage states are formed only for the components the right-hand side reads (θ, ψ, ẋ,
        θ̇, ψ̇), d(t) (and the push) is sampled once per distinct stage time (k2 and k3 share
        t + h/2), and eq. (5)'s `model.accelerations` is written out on local floats (`stage`) in
        the same floating-point operations and order, so the same bits as calling it.

        inputs: None (d(t) and the push called at the stage times), or (d, push) of this period
        at the stage times of `plant.analytic_batch.stage_times` as Python floats, [substeps][3][2]
        (push None where there is none): the values the calls give, bit for bit."""
        if self.failure_reason:
            return
        extra = push is not None or self._slope[0] != 0.0
        if inputs is not None:
            d_rows, p_rows = inputs
            if extra:
                with np.errstate(all="ignore"):
                    self._advance(u, None, t0, duration, push, extra, d_rows, p_rows)
            else:
                self._advance(u, None, t0, duration, push, extra, d_rows, p_rows)
            return
        d_at, uses_numpy = self._sampler(disturbance)
        if uses_numpy or extra:
            with np.errstate(all="ignore"):
                self._advance(u, d_at, t0, duration, push, extra)
        else:
            self._advance(u, d_at, t0, duration, push, extra)

    def _advance(
        self,
        u: Vector,
        d_at: Callable[[float], tuple[float, float]] | None,
        t0: float,
        duration: float,
        push: PushFn | None,
        extra: bool,
        d_rows: list[list[list[float]]] | None = None,
        p_rows: list[list[list[float]]] | None = None,
    ) -> None:
        n = self.substeps
        h = duration / n
        h2 = h / 2
        h6 = h / 6
        X, th, ps, dx, dth, dps, xw, yw = self._y
        u_l, u_r = u.tolist() if type(u) is np.ndarray and u.shape == (2,) else (float(u[0]), float(u[1]))
        r, two_C, Ml, Mgl, k_i, k_yaw, a, c_, i_psi0, d, two_r, C_d2, two_r2, a_c, two_k_i = self._k
        gen = self._generalized_accel_at
        sin, cos = math.sin, math.cos

        def stage(th: float, ps: float, v: float, q: float, p: float, ts: float, td: float, f: Vector) -> tuple[float, ...]:
            """(ẍ, θ̈, ψ̈, ẋ_w, ẏ_w) at pitch th, heading ps, speeds v, q = θ̇, p = ψ̇, with the wheel
            torques' sum ts and difference td (R − L) [N·m] and the push f: eq. (5) as
            model.accelerations writes it, plus the push / slope and the floor path."""
            s, c = sin(th), cos(th)
            slip = v / r - q
            f_x = ts / r - two_C * slip / r + Ml * s * (q * q + p * p)
            f_th = -ts + two_C * slip + Mgl * s + k_i * s * c * (p * p)
            b = Ml * c
            det = a_c - b * b
            acc = (c_ * f_x - b * f_th) / det
            alpha = (a * f_th - b * f_x) / det
            i_psi = i_psi0 + k_yaw * s * s
            cor = (Ml * v + two_k_i * q * c) * p * s
            w = (td * d / two_r - cor - C_d2 * p / two_r2) / i_psi
            if extra:
                ex, eth = gen(th, ps, float(f[0] * cos(ps) + f[1] * sin(ps)))
                acc += ex
                alpha += eth
            return acc, alpha, w, v * cos(ps), v * sin(ps)

        f1 = fm = f4 = _ZERO2
        t = t0
        try:
            for j in range(n):
                t = t0 + j * h
                # Inputs act on the half-open [t, t + h), as MuJoCo samples them at the start of
                # each physics step: the last stage takes their value just before the step's end
                # (by 1e-9 h, far above the rounding of t0 + (j + 1) h, far below any input's
                # time scale), so a step switching at a control instant acts from that instant.
                t_mid = t + h / 2
                t_end = t0 + (j + 1) * h - 1e-9 * h
                if d_rows is not None:  # the tables at these stage times
                    (d1l, d1r), (dml, dmr), (d4l, d4r) = d_rows[j]
                else:
                    d1l, d1r = d_at(t)  # type: ignore[misc]
                    dml, dmr = d_at(t_mid)  # type: ignore[misc]
                    d4l, d4r = d_at(t_end)  # type: ignore[misc]
                if extra:
                    if p_rows is not None:
                        f1, fm, f4 = p_rows[j]
                    else:
                        f1 = push(t) if push is not None else _ZERO2
                        fm = push(t_mid) if push is not None else _ZERO2
                        f4 = push(t_end) if push is not None else _ZERO2

                # the four stages; k3 holds the inputs of k2 (the same instant t + h/2)
                tl, tr = u_l + d1l, u_r + d1r
                a1, al1, w1, vx1, vy1 = stage(th, ps, dx, dth, dps, tl + tr, tr - tl, f1)
                th2, ps2, v2, q2, p2 = th + h2 * dth, ps + h2 * dps, dx + h2 * a1, dth + h2 * al1, dps + h2 * w1
                tl, tr = u_l + dml, u_r + dmr
                a2, al2, w2, vx2, vy2 = stage(th2, ps2, v2, q2, p2, tl + tr, tr - tl, fm)
                th3, ps3, v3, q3, p3 = th + h2 * q2, ps + h2 * p2, dx + h2 * a2, dth + h2 * al2, dps + h2 * w2
                a3, al3, w3, vx3, vy3 = stage(th3, ps3, v3, q3, p3, tl + tr, tr - tl, fm)
                th4, ps4, v4, q4, p4 = th + h * q3, ps + h * p3, dx + h * a3, dth + h * al3, dps + h * w3
                tl, tr = u_l + d4l, u_r + d4r
                a4, al4, w4, vx4, vy4 = stage(th4, ps4, v4, q4, p4, tl + tr, tr - tl, f4)

                X = X + h6 * (dx + 2 * v2 + 2 * v3 + v4)
                th = th + h6 * (dth + 2 * q2 + 2 * q3 + q4)
                ps = ps + h6 * (dps + 2 * p2 + 2 * p3 + p4)
                dx = dx + h6 * (a1 + 2 * a2 + 2 * a3 + a4)
                dth = dth + h6 * (al1 + 2 * al2 + 2 * al3 + al4)
                dps = dps + h6 * (w1 + 2 * w2 + 2 * w3 + w4)
                xw = xw + h6 * (vx1 + 2 * vx2 + 2 * vx3 + vx4)
                yw = yw + h6 * (vy1 + 2 * vy2 + 2 * vy3 + vy4)
            y = [X, th, ps, dx, dth, dps, xw, yw]
        except (ValueError, OverflowError, ZeroDivisionError) as exc:  # math.cos(inf): a state it cannot take
            self.failure_reason = f"analytic model: state out of range at t = {t:.4f} s ({exc})"
            y = [math.nan] * (NX + 2)
        else:
            fin = math.isfinite
            if not (fin(X) and fin(th) and fin(ps) and fin(dx) and fin(dth) and fin(dps) and fin(xw) and fin(yw)):
                self.failure_reason = f"analytic model: state not finite at t = {t0 + duration:.4f} s"
        self._y = y
