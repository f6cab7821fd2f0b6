"""The paper's controllers: compound disturbance observer (§3.2), state feedback (31), tracking (39).

A controller is a *law* (the torque a feedback rule asks for: `StateFeedbackLaw` of eq. 31,
`TrackingLaw` of eq. 33/39, the baselines of `twir_mj.baselines`) composed with the disturbance
compensation: `WithObserver(law, observer)` subtracts the compound observer's estimate d̂ (§3.2)
in one place, `WithoutObserver(law)` applies the law as it is. Both have `reset(x0)`,
`step(t, x, ref) -> u` and `note_applied(u)`. A controller sees only the sensed state, the
reference and the *nominal* linear model (A, B) it was built with, never the plant's (possibly
perturbed) parameters. This module does not import MuJoCo.

Timing convention (one control period T_s, zero-order hold): at t_k the controller reads x_k,
updates the observer with the torque it actually applied over [t_{k−1}, t_k), and returns the
torque held over [t_k, t_{k+1}). The paper's eq. (26) writes the compensation applied over
[kT_s, (k+1)T_s) as d̂_{k−1}; with eq. (15)–(17)'s indexing (u_k acts over [t_{k−1}, t_k)) that is
the estimate computed at the start of the period, d̂_k here: the newest causal estimate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from twir_mj.state import NU, NX

__all__ = [
    "PAPER_K",
    "PAPER_QC",
    "PAPER_RC",
    "lqr_gain",
    "RefSample",
    "CompoundDisturbanceObserver",
    "Law",
    "Controller",
    "WithoutObserver",
    "WithObserver",
    "StateFeedbackLaw",
    "TrackingLaw",
    "WithRobustObserver",
    "traction_torque",
]

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

PAPER_K: Matrix = np.array(
    [
        [-0.866, -3.676, -0.707, -1.696, -0.597, -0.489],
        [-0.866, -3.676, 0.707, -1.696, -0.597, 0.489],
    ]
)
"""The printed LQR gain of eq. (45), u = −K x."""

PAPER_QC: Matrix = np.diag([4.0, 3.0, 20.0, 3.5, 0.001, 0.9])
"""The state weight Q_c stated in §4 (it does *not* give eq. 45; see docs/paper_notes.md)."""

PAPER_RC: Matrix = np.eye(NU)
"""The input weight R_c stated in §4."""


def lqr_gain(A: Matrix, B: Matrix, Q: Matrix, R: Matrix) -> Matrix:
    """LQR gain K (2×6) of eq. (41)–(42), minimising F = ½∫(xᵀQx + uᵀRu) dt with u = −Kx.

    K = R⁻¹BᵀP, with P the stabilising solution of PBR⁻¹BᵀP − PA − AᵀP = Q (python-control,
    imported here: it loads scipy.signal and scipy.stats, ~1 s that a run with a given gain skips).
    """
    import control as ct

    K, _, _ = ct.lqr(A, B, Q, R)
    return np.asarray(K, dtype=float)


@dataclass(frozen=True, slots=True)
class RefSample:
    """The reference at one instant: desired state x_d (6,) and its time derivative ẋ_d (6,)."""

    x: Vector
    dx: Vector


class CompoundDisturbanceObserver:
    """Compound input disturbance observer of §3.2 (eq. 16 with z_{k−1} = x_{k−1}, eq. 24).

    With the Euler model A_d = I + T_s A, B_d = T_s B (eq. 15), at each instant t_k:
        z_k = A_d x_{k−1} + B_d u_{k−1}^applied                       (eq. 16, z_{k−1} = x_{k−1})
        d̂_k = (B_dᵀ B_d)⁻¹ B_dᵀ (x_k − z_k)                           (eq. 24)
    where u^applied is the total torque the controller applied over [t_{k−1}, t_k), its
    compensation −d̂_{k−1} included (eq. 16 writes it as u_k − d̂_{k−1}). Initialisation (step 1
    of the paper's algorithm): d̂_0 = 0, z_0 = x_0. The estimation error is O(T_s) per eq. (25):
    δ_k = O(T_s²) divided by B_d = T_s B.
    """

    def __init__(self, A: Matrix, B: Matrix, Ts: float) -> None:
        if Ts <= 0:
            raise ValueError("Ts must be positive")
        self.Ad = np.eye(NX) + Ts * A
        self.Bd = Ts * B
        self._pinv = np.linalg.solve(self.Bd.T @ self.Bd, self.Bd.T)  # (B_dᵀB_d)⁻¹B_dᵀ, 2×6
        self._x_prev: Vector | None = None
        self.d_hat = np.zeros(NU)

    def reset(self, x0: Vector) -> None:
        """Step (1): d̂_0 = 0, z_0 = x_0."""
        self._x_prev = np.array(x0, dtype=float)
        self.d_hat = np.zeros(NU)

    def update(self, x: Vector, u_applied: Vector) -> Vector:
        """Steps (2a)–(2c): measure x_k, compute z_k and d̂_k, keep z_k = x_k. Returns d̂_k (2,)."""
        if self._x_prev is None:
            raise RuntimeError("observer used before reset(x0)")
        z = self.Ad @ self._x_prev + self.Bd @ u_applied
        self.d_hat = self._pinv @ (x - z)
        self._x_prev = np.array(x, dtype=float)
        return self.d_hat


class Law(Protocol):
    """A feedback rule: the torque it asks for, before any disturbance compensation."""

    def reset(self, x0: Vector) -> None:
        """Forget the past (called at t_0 with the first sensed state x0 (6,))."""

    def command(self, t: float, x: Vector, ref: RefSample) -> Vector:
        """Torque [τ_L, τ_R] [N·m], shape (2,), from sensed state x (6,) at time t [s]."""
        ...


class Controller(Protocol):
    """Interface of every controller in the testbed (what the closed loop calls)."""

    name: str
    d_hat: Vector  # the observer's current estimate [N·m] (2,), zeros without an observer

    def reset(self, x0: Vector) -> None:
        """Forget the past; x0 (6,) is the first sensed state."""

    def step(self, t: float, x: Vector, ref: RefSample) -> Vector:
        """Torque [τ_L, τ_R] [N·m] to hold over the next period, from sensed state x (6,)."""
        ...

    def note_applied(self, u_applied: Vector) -> None:
        """The torque the motors actually hold over the coming period (after latency, limits)."""


class WithoutObserver:
    """A law applied as it is: u = law(t, x, ref); d̂ stays zero."""

    def __init__(self, law: Law, name: str) -> None:
        self.law = law
        self.name = name
        self.observer: CompoundDisturbanceObserver | None = None
        self.d_hat = np.zeros(NU)

    def reset(self, x0: Vector) -> None:
        self.law.reset(x0)

    def step(self, t: float, x: Vector, ref: RefSample) -> Vector:
        return self.law.command(t, x, ref)

    def note_applied(self, u_applied: Vector) -> None:
        """Nothing to integrate without an observer."""


class WithObserver:
    """A law with the compound disturbance observer's compensation: u = law(t, x, ref) − d̂ (eq. 31, 39).

    At t_k (k ≥ 1) the observer is updated with the sensed x_k and the torque applied over
    [t_{k−1}, t_k) (the command, or what `note_applied` reported the motors held), giving d̂_k;
    at t_0, d̂_0 = 0 (step 1 of the paper's algorithm).
    """

    def __init__(self, law: Law, observer: CompoundDisturbanceObserver, name: str) -> None:
        self.law = law
        self.observer = observer
        self.name = name
        self.d_hat = np.zeros(NU)
        self._u = np.zeros(NU)  # torque applied over the last period [N·m]
        self._first = True

    def reset(self, x0: Vector) -> None:
        """Forget the past: no torque applied yet, observer at d̂_0 = 0, z_0 = x0."""
        self.law.reset(x0)
        self._u = np.zeros(NU)
        self._first = True
        self.d_hat = np.zeros(NU)
        self.observer.reset(x0)

    def note_applied(self, u_applied: Vector) -> None:
        """The torque actually held over the coming period: what the observer must integrate."""
        self._u = np.array(u_applied, dtype=float)

    def step(self, t: float, x: Vector, ref: RefSample) -> Vector:
        if not self._first:
            self.d_hat = self.observer.update(x, self._u)
        self._first = False
        self._u = self.law.command(t, x, ref) - self.d_hat
        return self._u


class StateFeedbackLaw:
    """u = −K (x − x_d) (eq. 31 without d̂; with a setpoint x_d, eq. 31 in shifted coordinates).

    For x_d in the equilibrium set [*, 0, *, 0, 0, 0] this is the LQR law; on a moving reference
    it is the paper's "state feedback law" that case 4 compares with the tracking law.
    """

    def __init__(self, K: Matrix) -> None:
        self.K = np.asarray(K, dtype=float)
        self._neg_k_of: Matrix | None = None  # the K that _neg_k negates
        self._neg_k: Matrix = -self.K

    def reset(self, x0: Vector) -> None:
        """Stateless."""

    def _minus_k(self) -> Matrix:
        """−K (negation is exact: (−K) @ e is −K @ e bit for bit), built once per K."""
        if getattr(self, "_neg_k_of", None) is not self.K:
            self._neg_k = -self.K
            self._neg_k_of = self.K
        return self._neg_k

    def command(self, t: float, x: Vector, ref: RefSample) -> Vector:
        return self._minus_k() @ (x - ref.x)


class TrackingLaw(StateFeedbackLaw):
    """Tracking law (33): u = −K e − (BᵀB)⁻¹Bᵀ(A x_d − ẋ_d), e = x − x_d; with d̂ it is eq. (39).

    A, B are the nominal model the feedforward is built on.
    """

    def __init__(self, K: Matrix, A: Matrix, B: Matrix) -> None:
        super().__init__(K)
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        self._pinv_b = np.linalg.solve(self.B.T @ self.B, self.B.T)  # (BᵀB)⁻¹Bᵀ, 2×6

    def feedforward(self, ref: RefSample) -> Vector:
        """(BᵀB)⁻¹Bᵀ(A x_d − ẋ_d) [N·m], subtracted from the feedback."""
        return self._pinv_b @ (self.A @ ref.x - ref.dx)

    def command(self, t: float, x: Vector, ref: RefSample) -> Vector:
        return self._minus_k() @ (x - ref.x) - self.feedforward(ref)


def _clip(v: Vector, limit: float) -> Vector:
    """v clipped to ±limit (np.minimum/np.maximum: a few times cheaper than np.clip on 2 values)."""
    return np.minimum(np.maximum(v, -limit), limit)


def traction_torque(nominal_total_mass: float, g: float, r: float, mu: float) -> float:
    """The torque [N·m] one wheel can pass to the floor on a level floor at rest: μ (M + 2m) g r / 2,
    half the robot's weight on each wheel (`nominal_total_mass` = M + 2m [kg], radius r [m])."""
    return mu * nominal_total_mass * g * r / 2


class WithRobustObserver(WithObserver):
    """The paper's compensation made fit for slip and saturation: u = sat_m(sat_f(law) − Q[d̂]).

    - Q-filter: the compound observer's estimate d̂_k (eq. 24, unchanged) is passed through a
      first-order low-pass of bandwidth `q_bandwidth` [rad/s] (discretised exactly at T_s:
      d̄_k = d̄_{k−1} + α (d̂_k − d̄_{k−1}), α = 1 − exp(−ω_q T_s)), so that the estimate no
      longer differentiates a slip at 1/(T_s b) gain; then bounded to ±`estimate_limit` [N·m]
      (what a motor can deliver: a larger estimate cannot be compensated anyway).
    - traction: the floor carries the net wheel torque u + d ≈ u + d̄ = law, so the law's torque
      is kept inside ±`traction_limit` [N·m] per wheel (normal load × μ estimated on board, see
      `traction_torque`) before the compensation is subtracted.
    - motors: the total command is clipped to ±`torque_limit` [N·m].
    - reference governor: the law sees the setpoint moved to within ±`position_error_limit` [m]
      and ±`heading_error_limit` [rad] of the state, so that a far setpoint asks for a torque the
      floor can carry instead of saturating the traction limit (the paper's 1.5 m error alone
      asks 1.3 N·m, ten times what the nominal robot's tyres pass on μ = 0.8).
    - anti-windup: the observer integrates the torque actually applied (`note_applied`: after
      these limits, the actuator's latency and the motors' torque–speed line), so a saturated
      period is not read as a disturbance and the estimate recovers when the limit releases.

    With every option None this is
    `WithObserver`, torque for torque.
    """

    def __init__(
        self,
        law: Law,
        observer: CompoundDisturbanceObserver,
        name: str,
        Ts: float,
        *,
        q_bandwidth: float | None = None,
        estimate_limit: float | None = None,
        traction_limit: float | None = None,
        torque_limit: float | None = None,
        position_error_limit: float | None = None,
        heading_error_limit: float | None = None,
    ) -> None:
        super().__init__(law, observer, name)
        self.position_error_limit = position_error_limit
        self.heading_error_limit = heading_error_limit
        self.alpha = None if q_bandwidth is None else float(1.0 - np.exp(-q_bandwidth * Ts))
        self.estimate_limit = estimate_limit
        self.traction_limit = traction_limit
        self.torque_limit = torque_limit
        self.d_raw = np.zeros(NU)  # the paper's estimate d̂_k before the Q-filter [N·m]

    def reset(self, x0: Vector) -> None:
        super().reset(x0)
        self.d_raw = np.zeros(NU)

    def _governed(self, x: Vector, ref: RefSample) -> RefSample:
        """The reference moved to within ±position_error_limit [m] of x and ±heading_error_limit
        [rad] of ψ (a reference governor: the law sees a reachable setpoint). x and ψ do not enter
        A (eq. 13), so the tracking law's feedforward A x_d − ẋ_d is unchanged."""
        if self.position_error_limit is None and self.heading_error_limit is None:
            return ref
        xd = ref.x.copy()
        for i, lim in ((0, self.position_error_limit), (2, self.heading_error_limit)):
            if lim is not None:
                e = float(x[i] - xd[i])
                xd[i] = x[i] - (lim if e > lim else -lim if e < -lim else e)
        return RefSample(xd, ref.dx)

    def step(self, t: float, x: Vector, ref: RefSample) -> Vector:
        if not self._first:
            self.d_raw = self.observer.update(x, self._u)
            d = self.d_raw if self.alpha is None else self.d_hat + self.alpha * (self.d_raw - self.d_hat)
            if self.estimate_limit is not None:
                d = _clip(d, self.estimate_limit)
            self.d_hat = d
        self._first = False
        v = self.law.command(t, x, self._governed(x, ref))
        if self.traction_limit is not None:
            v = _clip(v, self.traction_limit)
        u = v - self.d_hat
        if self.torque_limit is not None:
            u = _clip(u, self.torque_limit)
        self._u = u
        return u
