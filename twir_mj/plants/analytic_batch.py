"""The analytic plant for n robots at once: eq. (5) integrated with classical RK4 on (n,) arrays.

`AnalyticBatch` holds robot i's state y_i = [paper state (6), x_w, y_w] and its own parameter
set, and advances a subset of the robots by one control period with the arithmetic of
`twir_mj.plants.analytic.AnalyticPlant.advance` (level floor, no payload) and
`twir_mj.model.equations.accelerations`, operation for operation on arrays: the same sums and products in
the same order, sin and cos equal to math's (`batch_signals.sin`), parameter groups computed on
Python floats per robot. Each robot's state is therefore its single run's bit for bit. The inputs
d(t) and pushes come as tables sampled at the RK4 stages' times (`stage_times`), laid out
(substeps, STAGES, 2, robots) so that each stage reads contiguous rows. For speed the arithmetic
runs in place on preallocated (robots,) buffers (`out=`), shares what eq. (5) computes twice (2C·slip,
ψ̇², the inputs of the two midpoint stages), takes sin and cos of θ and ψ in one call each, and
precomputes the products of parameters alone (a·c, 2·k_i): the same operations in the same order,
so the same bits.

A robot whose state stops being finite is flagged (`advance` returns it); the caller re-runs it
alone, where the scalar plant says why (the reason of summary.json). This module imports no MuJoCo.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from twir_mj.signals.sampling import SIN_IS_MATH, cos, sin
from twir_mj.model.equations import coefficients
from twir_mj.model.params import Params
from twir_mj.model.state import NX, S, U

__all__ = ["NY", "XW", "YW", "AnalyticBatch", "stage_times"]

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
        # the push groups of AnalyticPlant._k_push (read by _rk4.c's generalized forces), on floats as there
        self.g = np.array([p.g for p in params])
        self.M = np.array([p.M for p in params])
        self.l = np.array([p.l for p in params])
        self.M2m = np.array([p.M + 2 * p.m for p in params])
        self.Ml_push = np.array([p.M * p.l for p in params])
        self.a_push = np.array([p.M + 2 * p.m + 2 * p.J / p.r**2 for p in params])
        self.c_push = np.array([p.M * p.l**2 + p.I2 for p in params])
        # products of parameters alone, as eq. (5) forms them: a·c of det, 2·k_i of the Coriolis term
        self.a_c = self.a * self.c_
        self.two_k_i = 2 * self.k_i
        self.c_and_a = np.stack([self.c_, self.a])  # (2, n): the numerators' factors of ẍ and θ̈

    def take(self, rows: Rows) -> _Coef:
        sub = object.__new__(_Coef)
        for name, value in vars(self).items():
            setattr(sub, name, value[..., rows])  # robots are the last axis
        return sub


_ANGLES = slice(S.THETA, S.PSI + 1)
"""θ and ψ, adjacent rows of the state: their sin and cos in one call each."""
_RATES = slice(S.DTHETA, S.DPSI + 1)
"""θ̇ and ψ̇, adjacent rows: squared in one call."""
_POSITIONS, _VELOCITIES = slice(S.X, S.PSI + 1), slice(S.DX, S.DPSI + 1)
"""d/dt of (x, θ, ψ) is (ẋ, θ̇, ψ̇), in the same order."""
_ACCELS = slice(S.DX, S.DTHETA + 1)
"""ẍ and θ̈, adjacent rows: computed together."""
_FX, _FTH = 0, 1  # rows of f_x and f_θ in the forces buffer (their order in _ACCELS: ẍ, θ̈)
_THETA_ROW, _PSI_ROW = S.THETA - S.THETA, S.PSI - S.THETA  # rows of θ and ψ in the (2, m) sin/cos buffers
assert (S.PSI - S.THETA, S.DPSI - S.DTHETA, S.DTHETA - S.DX, S.DX - S.X) == (1, 1, 1, 3)


def _sin_cos(x: Array, sin_out: Array, cos_out: Array) -> None:
    """sin and cos of x into the buffers, equal to math.sin and math.cos element by element."""
    if SIN_IS_MATH:
        np.sin(x, out=sin_out)
        np.cos(x, out=cos_out)
    else:
        sin_out[...] = sin(x)
        cos_out[...] = cos(x)


class _Work:
    """Preallocated buffers of one RK4 step of m robots."""

    def __init__(self, m: int) -> None:
        self.m = m
        self.sin, self.cos = np.empty((2, m)), np.empty((2, m))  # rows: θ, ψ
        self.sq = np.empty((2, m))  # θ̇², ψ̇²
        for name in ("slip", "two_c_slip", "b", "det", "i_psi", "t1", "t2"):
            setattr(self, name, np.empty(m))
        self.forces = np.empty((2, m))  # f_x, f_θ
        self.num, self.num2 = np.empty((2, m)), np.empty((2, m))
        self.k = [np.empty((NY, m)) for _ in range(4)]
        self.y_stage = np.empty((NY, m))
        self.acc = np.empty((NY, m))
        self.tmp = np.empty((NY, m))


class AnalyticBatch:
    """n analytic plants (module docstring); robot i has parameters params[i] and timestep
    duration / substeps per control period."""

    measures_contact = False
    """No contact forces: `contacts` writes NaN (`plants.api.BatchPlant`)."""

    def __init__(self, params: list[Params], substeps: int = 2, h: Array | None = None) -> None:
        self.n = len(params)
        self.substeps = substeps
        self.h = np.zeros(self.n) if h is None else h  # each robot's RK4 step [s] (control period / substeps)
        self.y = np.zeros((NY, self.n))  # component-major: y[S.THETA] is every robot's θ
        self._coef = _Coef(params)
        self._rows: Rows | None = None
        self._sub = self._coef
        self._work: _Work | None = None

    def set_state(self, i: int, x: Array, xy: Array) -> None:
        """Robot i's paper state x (6,) and floor position (x_w, y_w) (2,) [m]."""
        self.y[:NX, i] = x
        self.y[XW:, i] = xy

    @classmethod
    def from_plants(cls, plants: list[Any], substeps: int, h: Array) -> AnalyticBatch:
        """The batch of analytic plants `plants` (reset), each robot at its plant's sensed state
        and floor position, RK4 steps of h (n,) [s]."""
        batch = cls([p.params for p in plants], substeps, h)
        for i, p in enumerate(plants):
            batch.set_state(i, p.sense(), p.position_xy())
        return batch

    def sense(self, rows: Rows | slice, x_out: Array, xy_out: Array) -> None:
        """Paper states (m, 6) and floor positions (m, 2) [m] of robots `rows` into x_out, xy_out."""
        y = self.y
        x_out[...] = y[:NX, rows].T
        xy_out[...] = y[NX:, rows].T

    def contacts(self, rows: Rows | slice, out: Array) -> None:
        """None measured: NaN into out (m, 2, 3)."""
        out[...] = np.nan

    def close(self) -> None:
        """Nothing to stop."""

    def _rhs(
        self,
        k: _Coef,
        y: Array,
        tau_sum: Array,
        tau_diff: Array,
        push: Array | None,
        pushed: Array | None,
        out: Array,
        w: _Work,
    ) -> None:
        """d/dt of y (NY, m) into out (NY, m), with wheel torques τ_L + τ_R and τ_R − τ_L (m,)
        [N·m] and, if given, the pushes (2, m) [N], whose generalized forces act on the robots
        `pushed` (m,) bool only (the others' single runs have no push and skip those terms):
        eq. (5) plus the floor path. Each line's comment is the expression it evaluates."""
        mul, div, add, sub = np.multiply, np.divide, np.add, np.subtract
        dx, dth, dpsi = y[S.DX], y[S.DTHETA], y[S.DPSI]
        t1, t2 = w.t1, w.t2
        _sin_cos(y[_ANGLES], w.sin, w.cos)
        s, c = w.sin[_THETA_ROW], w.cos[_THETA_ROW]
        spsi, cpsi = w.sin[_PSI_ROW], w.cos[_PSI_ROW]
        slip = sub(div(dx, k.r, out=w.slip), dth, out=w.slip)  # ẋ / r − θ̇
        two_c_slip = mul(k.two_C, slip, out=w.two_c_slip)  # 2C · slip (f_x and f_θ)
        sq = mul(y[_RATES], y[_RATES], out=w.sq)  # θ̇ θ̇, ψ̇ ψ̇ (rows _THETA_ROW, _PSI_ROW)
        # f_x = τ_sum / r − 2C slip / r + M l s (θ̇θ̇ + ψ̇ψ̇)
        f_x, f_th = w.forces[_FX], w.forces[_FTH]
        div(tau_sum, k.r, out=f_x)
        sub(f_x, div(two_c_slip, k.r, out=t1), out=f_x)
        mul(mul(k.Ml, s, out=t2), add(sq[_THETA_ROW], sq[_PSI_ROW], out=t1), out=t2)
        add(f_x, t2, out=f_x)
        # f_θ = −τ_sum + 2C slip + M g l s + k_i s c (ψ̇ψ̇)
        add(np.negative(tau_sum, out=f_th), two_c_slip, out=f_th)
        add(f_th, mul(k.Mgl, s, out=t1), out=f_th)
        mul(mul(mul(k.k_i, s, out=t1), c, out=t1), sq[_PSI_ROW], out=t1)
        add(f_th, t1, out=f_th)
        b = mul(k.Ml, c, out=w.b)  # M l c
        det = sub(k.a_c, mul(b, b, out=w.det), out=w.det)  # a c − b b
        out[_POSITIONS] = y[_VELOCITIES]
        # ẍ = (c f_x − b f_θ) / det and θ̈ = (a f_θ − b f_x) / det, both rows at once
        num = mul(k.c_and_a, w.forces, out=w.num)  # c f_x, a f_θ
        sub(num, mul(b, w.forces[::-1], out=w.num2), out=num)  # − b f_θ, − b f_x
        div(num, det, out=out[_ACCELS])
        i_psi = add(k.i_psi0, mul(mul(k.k_yaw, s, out=t1), s, out=t1), out=w.i_psi)  # i_ψ0 + k_yaw s s
        # coriolis = (M l ẋ + 2 k_i θ̇ c) ψ̇ s, in t1
        add(mul(k.Ml, dx, out=t1), mul(mul(k.two_k_i, dth, out=t2), c, out=t2), out=t1)
        mul(mul(t1, dpsi, out=t1), s, out=t1)
        # ψ̈ = (τ_diff d / 2r − coriolis − C d² ψ̇ / 2r²) / i_ψ
        sub(div(mul(tau_diff, k.d, out=t2), k.two_r, out=t2), t1, out=t2)
        sub(t2, div(mul(k.C_d2, dpsi, out=t1), k.two_r2, out=t1), out=t2)
        div(t2, i_psi, out=out[S.DPSI])
        if push is not None:  # _rk4.c's generalized forces (AnalyticPlant) on a level floor (slope 0)
            psi = y[S.PSI]
            f_heading = push[0] * cpsi + push[1] * spsi
            a_t = -k.g * 0.0 * cos(psi - 0.0)  # -g sin(0) cos(ψ − 0): ±0, kept for its signed zeros
            q_x = f_heading + k.M2m * a_t
            q_th = (f_heading + k.M * a_t) * k.l * c
            bp = k.Ml_push * c
            detp = k.a_push * k.c_push - bp * bp
            out[S.DX] = np.where(pushed, out[S.DX] + (k.c_push * q_x - bp * q_th) / detp, out[S.DX])
            out[S.DTHETA] = np.where(pushed, out[S.DTHETA] + (k.a_push * q_th - bp * q_x) / detp, out[S.DTHETA])
        mul(dx, cpsi, out=out[XW])
        mul(dx, spsi, out=out[YW])

    def advance(self, rows: Rows, u: Array, d: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        """Hold torques u (m, 2) [N·m] on robots `rows` (m,; sorted) over one control period of
        `substeps` RK4 steps of `h` each.

        d: (substeps, STAGES, 2, n) every robot's input disturbance at the stage times
        (`stage_times`) [N·m]; push: None, or (substeps, STAGES, 2, n) pushes [N], acting on the
        robots `pushed` (n,) bool. Returns the robots (of `rows`) whose state is no longer finite."""
        every = len(rows) == self.n
        ix: slice | Rows = slice(None) if every else rows
        pushed = pushed[ix]
        with_push = push is not None and bool(pushed.any())
        d = d if every else d[..., rows]
        push = (push if every else push[..., rows]) if with_push else None  # type: ignore[index]
        h = self.h[ix]
        if every:
            k = self._coef
        else:
            if self._rows is None or len(self._rows) != len(rows) or not np.array_equal(self._rows, rows):
                self._rows, self._sub = rows.copy(), self._coef.take(rows)
            k = self._sub
        m = len(rows)
        if self._work is None or self._work.m != m:
            self._work = _Work(m)
        w = self._work
        y = self.y if every else self.y[:, rows]  # every: updated in place at the end of each step
        hh, h6 = h / 2, h / 6
        k1, k2, k3, k4 = w.k
        ys, acc, tmp = w.y_stage, w.acc, w.tmp
        mul, add = np.multiply, np.add
        with np.errstate(all="ignore"):
            # the wheel torques u + d at every stage's input time (as the scalar's per stage), then
            # τ_L + τ_R and τ_R − τ_L: (substeps, STAGES, m) each
            tau = add(u.T, d)
            tau_sum = add(tau[:, :, U.LEFT], tau[:, :, U.RIGHT])
            tau_diff = np.subtract(tau[:, :, U.RIGHT], tau[:, :, U.LEFT])
            for j in range(self.substeps):
                ts, td = tau_sum[j], tau_diff[j]
                p = [None] * STAGES if push is None else [push[j, i] for i in range(STAGES)]
                self._rhs(k, y, ts[0], td[0], p[0], pushed, k1, w)
                add(y, mul(hh, k1, out=ys), out=ys)  # y + h/2 k1
                self._rhs(k, ys, ts[1], td[1], p[1], pushed, k2, w)
                add(y, mul(hh, k2, out=ys), out=ys)  # y + h/2 k2
                self._rhs(k, ys, ts[1], td[1], p[1], pushed, k3, w)
                add(y, mul(h, k3, out=ys), out=ys)  # y + h k3
                self._rhs(k, ys, ts[2], td[2], p[2], pushed, k4, w)
                # y + h/6 (k1 + 2 k2 + 2 k3 + k4)
                add(add(add(k1, mul(2, k2, out=acc), out=acc), mul(2, k3, out=tmp), out=acc), k4, out=acc)
                add(y, mul(h6, acc, out=acc), out=y)
        if not every:
            self.y[:, ix] = y
        finite = np.isfinite(y).all(axis=0)
        return rows[~finite].tolist()
