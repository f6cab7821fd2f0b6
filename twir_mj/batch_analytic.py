"""The analytic plant for n robots at once: eq. (5) integrated with classical RK4 on (n,) arrays.

`AnalyticBatch` holds robot i's state y_i = [paper state (6), x_w, y_w] and its own parameter
set, and advances a subset of the robots by one control period with the arithmetic of
`twir_mj.analytic_plant.AnalyticPlant.advance` (level floor, no payload) and
`twir_mj.model.accelerations`, operation for operation on arrays: the same sums and products in
the same order, sin and cos equal to math's (`batch_signals.sin`), parameter groups computed on
Python floats per robot. Each robot's state is therefore its single run's bit for bit. The inputs
d(t) and pushes come as tables sampled at the RK4 stages' times (`stage_times`).

A robot whose state stops being finite is flagged (`advance` returns it); the caller re-runs it
alone, where the scalar plant says why (the reason of summary.json). This module imports no MuJoCo.
"""

from __future__ import annotations


import numpy as np
from numpy.typing import NDArray

from twir_mj.batch_signals import cos, sin
from twir_mj.model import coefficients
from twir_mj.params import Params
from twir_mj.state import NX, S

__all__ = ["AnalyticBatch", "stage_times", "NY", "XW", "YW"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]

XW, YW = NX, NX + 1
"""Rows of the floor path (x_w, y_w) [m] in the batch's state."""
NY = NX + 2

STAGES = 3
"""Distinct input times per RK4 step: its start (k1), its midpoint (k2, k3), just before its end (k4)."""


def stage_times(t0: Array, duration: float, substeps: int) -> Array:
    """The input times of `AnalyticPlant.advance` over [t0, t0 + duration] for each t0 (m,):
    (m, substeps, STAGES) [s] — t = t0 + j h, t + h/2, t0 + (j + 1) h − 10⁻⁹ h, h = duration/substeps."""
    h = duration / substeps
    out = np.empty((len(t0), substeps, STAGES))
    for j in range(substeps):
        t = t0 + j * h
        out[:, j, 0] = t
        out[:, j, 1] = t + h / 2
        out[:, j, 2] = t0 + (j + 1) * h - 1e-9 * h
    return out


class _Coef:
    """Eq. (5)'s parameter groups (`model.Coefficients`) and the push's mass-matrix terms, one per robot."""

    NAMES = ("r", "Ml", "two_C", "Mgl", "k_i", "k_yaw", "a", "c_", "i_psi0", "d", "two_r", "C_d2", "two_r2")

    def __init__(self, params: list[Params]) -> None:
        cs = [coefficients(p) for p in params]
        for name in self.NAMES:
            setattr(self, name, np.array([getattr(c, name) for c in cs]))
        # AnalyticPlant._generalized_accel's groups, on Python floats as there
        self.g = np.array([p.g for p in params])
        self.M = np.array([p.M for p in params])
        self.l = np.array([p.l for p in params])
        self.M2m = np.array([p.M + 2 * p.m for p in params])
        self.Ml_push = np.array([p.M * p.l for p in params])
        self.a_push = np.array([p.M + 2 * p.m + 2 * p.J / p.r**2 for p in params])
        self.c_push = np.array([p.M * p.l**2 + p.I2 for p in params])

    def take(self, rows: Rows) -> _Coef:
        sub = object.__new__(_Coef)
        for name, value in vars(self).items():
            setattr(sub, name, value[rows])
        return sub


class AnalyticBatch:
    """n analytic plants (module docstring); robot i has parameters params[i] and timestep
    duration / substeps per control period."""

    def __init__(self, params: list[Params], substeps: int = 2) -> None:
        self.n = len(params)
        self.substeps = substeps
        self.y = np.zeros((NY, self.n))  # component-major: y[S.THETA] is every robot's θ
        self._coef = _Coef(params)
        self._rows: Rows | None = None
        self._sub = self._coef

    def set_state(self, i: int, x: Array, xy: Array) -> None:
        """Robot i's paper state x (6,) and floor position (x_w, y_w) (2,) [m]."""
        self.y[:NX, i] = x
        self.y[XW:, i] = xy

    def _rhs(
        self, k: _Coef, y: Array, tau_l: Array, tau_r: Array, push: Array | None, pushed: Array | None
    ) -> Array:
        """d/dt of y (NY, m) with wheel torques τ_L, τ_R (m,) [N·m] and, if given, the pushes
        (2, m) [N], whose generalized forces act on the robots `pushed` (m,) bool only (the others'
        single runs have no push and skip those terms): eq. (5) plus the floor path."""
        th, psi, dx, dth, dpsi = y[S.THETA], y[S.PSI], y[S.DX], y[S.DTHETA], y[S.DPSI]
        tau_sum = tau_l + tau_r
        tau_diff = tau_r - tau_l
        s, c = sin(th), cos(th)
        slip = dx / k.r - dth
        f_x = tau_sum / k.r - k.two_C * slip / k.r + k.Ml * s * (dth * dth + dpsi * dpsi)
        f_th = -tau_sum + k.two_C * slip + k.Mgl * s + k.k_i * s * c * (dpsi * dpsi)
        b = k.Ml * c
        det = k.a * k.c_ - b * b
        out = np.empty_like(y)
        out[S.X], out[S.THETA], out[S.PSI] = dx, dth, dpsi
        out[S.DX] = (k.c_ * f_x - b * f_th) / det
        out[S.DTHETA] = (k.a * f_th - b * f_x) / det
        i_psi = k.i_psi0 + k.k_yaw * s * s
        coriolis = (k.Ml * dx + 2 * k.k_i * dth * c) * dpsi * s
        out[S.DPSI] = (tau_diff * k.d / k.two_r - coriolis - k.C_d2 * dpsi / k.two_r2) / i_psi
        cpsi, spsi = cos(psi), sin(psi)
        if push is not None:  # AnalyticPlant._generalized_accel on a level floor (slope 0)
            f_heading = push[0] * cpsi + push[1] * spsi
            a_t = -k.g * 0.0 * cos(psi - 0.0)  # -g sin(0) cos(ψ − 0): ±0, kept for its signed zeros
            q_x = f_heading + k.M2m * a_t
            q_th = (f_heading + k.M * a_t) * k.l * c
            bp = k.Ml_push * c
            detp = k.a_push * k.c_push - bp * bp
            out[S.DX] = np.where(pushed, out[S.DX] + (k.c_push * q_x - bp * q_th) / detp, out[S.DX])
            out[S.DTHETA] = np.where(pushed, out[S.DTHETA] + (k.a_push * q_th - bp * q_x) / detp, out[S.DTHETA])
        out[XW] = dx * cpsi
        out[YW] = dx * spsi
        return out

    def advance(
        self, rows: Rows, every: bool, u: Array, d: Array, push: Array | None, pushed: Array | None, h: Array
    ) -> Rows:
        """Hold torques u (m, 2) [N·m] on robots `rows` (m,; `every`: all of them, in order) over
        one control period of `substeps` RK4 steps of h (m,) [s] each.

        d: (m, substeps, STAGES, 2) input disturbance at the stage times (`stage_times`) [N·m];
        push: None, or (m, substeps, STAGES, 2) pushes [N], acting on the robots `pushed` (m,)
        bool. Returns the robots (of `rows`) whose state is no longer finite."""
        ix: slice | Rows = slice(None) if every else rows
        if every:
            k = self._coef
        else:
            if self._rows is None or len(self._rows) != len(rows) or not np.array_equal(self._rows, rows):
                self._rows, self._sub = rows.copy(), self._coef.take(rows)
            k = self._sub
        y = self.y[:, ix]
        u_l, u_r = u[:, 0], u[:, 1]
        hh, h6 = h / 2, h / 6
        with np.errstate(all="ignore"):
            for j in range(self.substeps):
                dj = d[:, j]
                p = [None] * STAGES if push is None else [push[:, j, i].T for i in range(STAGES)]
                k1 = self._rhs(k, y, u_l + dj[:, 0, 0], u_r + dj[:, 0, 1], p[0], pushed)
                k2 = self._rhs(k, y + hh * k1, u_l + dj[:, 1, 0], u_r + dj[:, 1, 1], p[1], pushed)
                k3 = self._rhs(k, y + hh * k2, u_l + dj[:, 1, 0], u_r + dj[:, 1, 1], p[1], pushed)
                k4 = self._rhs(k, y + h * k3, u_l + dj[:, 2, 0], u_r + dj[:, 2, 1], p[2], pushed)
                y = y + h6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.y[:, ix] = y
        finite = np.isfinite(y).all(axis=0)
        return rows[~finite]
