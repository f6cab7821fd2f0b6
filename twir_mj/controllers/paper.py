"""The paper's controllers: compound disturbance observer (§3.2), state feedback (31), tracking (39).

A controller is a *law* (the torque a feedback rule asks for: `StateFeedbackLaw` of eq. 31,
`TrackingLaw` of eq. 33/39, the baselines of `twir_mj.controllers.baselines`) composed with the disturbance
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

import math
from typing import Callable, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from twir_mj.controllers.blas import kernel as _kernel  # the C kernel of the observer and laws (_linear.c)
from twir_mj.model.state import NU, NX, S

__all__ = [
    "PAPER_K",
    "PAPER_QC",
    "PAPER_RC",
    "lqr_gain",
    "CLOSED_LOOP_MARGIN",
    "DesignError",
    "check_design",
    "designed_gain",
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
    "Tyre",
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


CLOSED_LOOP_MARGIN = 1e-3
"""A designed gain must put every eigenvalue of the nominal closed loop A − BK at Re λ < −1e-3
[1/s] (time constants under 1000 s). Two reasons: (a) it is far above the rounding of computed
eigenvalues at the modes a design leaves where they are (x and ψ sit at λ = 0 in eq. 13; with
Q = 0 some LAPACK builds return a gain leaving them at |Re λ| ~ 1e-14, others raise), so a mode
the design does not move can never pass as stable, whatever the solver does; (b) a mode slower
than that keeps more than 1 % of its error after the longest run allowed (scenario.MAX_DURATION
= 3600 s: e^(−3.6) ≈ 2.7 %), so no run could show the setpoint reached. The designs in use are far
inside: eq. (45) at −0.70, §4's Q_c, R_c at −1.07, hinf_relin's default at −0.86 [1/s]."""


class DesignError(ValueError):
    """A gain design from weights that does not give what the design means; `why` names the
    property that failed (one line)."""

    def __init__(self, why: str) -> None:
        self.why = why
        super().__init__(why)


def _mode_name(v: NDArray[np.complex128]) -> str:
    """The state component a mode's vector v (n,) mostly lies along (x, θ, …), for an error line."""
    if len(v) != NX:
        return f"component {int(np.argmax(np.abs(v)))}"
    return ("x", "θ", "ψ", "ẋ", "θ̇", "ψ̇")[int(np.argmax(np.abs(v)))]


def _eig_text(lam: complex) -> str:
    return f"{lam.real:.3g}" if abs(lam.imag) < 1e-12 else f"{lam.real:.3g}{lam.imag:+.3g}j"


def _lost_mode(M: NDArray[np.complex128]) -> NDArray[np.complex128] | None:
    """A vector of the numerical null space of M (by SVD, numpy's matrix_rank tolerance), or None."""
    _, sv, vh = np.linalg.svd(M)
    tol = sv[0] * max(M.shape) * np.finfo(float).eps if sv.size else 0.0
    return None if sv[-1] > tol else vh[-1].conj()


def check_design(A: Matrix, B: Matrix, Q: Matrix, K: Matrix | None, solver_error: BaseException | None = None) -> None:
    """What a gain designed from the weight Q on the model (A, B) must satisfy; raises
    `DesignError` naming the first property that fails, in this order:

    1. (A, B) stabilisable: no eigenvalue λ of A with Re λ ≥ −CLOSED_LOOP_MARGIN has
       rank [A − λI, B] < n (PBH test: the torques reach every mode the design must move);
    2. (A, Q^½) detectable: no such λ has rank [A − λI; Q^½] < n (the cost sees every mode the
       design must move; Q = 0, or Q without ψ, leaves modes at λ = 0 that no weight asks to move);
    3. a gain at all (`K` None: the solver failed, `solver_error` says how) and a finite one;
    4. the nominal closed loop A − BK has every eigenvalue at Re λ < −CLOSED_LOOP_MARGIN [1/s].

    Ranks are numerical (SVD, numpy's matrix_rank tolerance): a weight below ~1e-12 of the
    largest entry of [A − λI; Q^½] counts as none (Q = 1e-300 I is refused as undetectable; so
    would its design be, by 4, where a solver returns one). 1 and 2 hold or fail before any
    solver runs, so their outcome does not depend on whether a LAPACK build raises; 3–4 check what
    the solver returned, so a gain that does not stabilise is refused whether or not it raised.
    Costs about 1 ms for n = 6 (measured: 1.06 ms on a shared 2-core AMD EPYC).
    """
    A, B, Q = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, Q))
    n = A.shape[0]
    w, V = np.linalg.eigh(Q / 2 + Q.T / 2)  # halves first: Q + Qᵀ overflows for weights near 1.8e308
    q_half = (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T  # the symmetric square root of Q ≥ 0
    for lam in np.linalg.eigvals(A):
        if lam.real < -CLOSED_LOOP_MARGIN:
            continue  # already stable enough: the design need not move it
        shifted = A - lam * np.eye(n)
        lost = _lost_mode(np.hstack((shifted, B.astype(complex))).conj().T)  # a left vector wᴴ[A − λI, B] = 0
        if lost is not None:
            raise DesignError(f"(A, B) not stabilisable: the torques do not reach the mode at λ = {_eig_text(lam)} ({_mode_name(lost)})")
        lost = _lost_mode(np.vstack((shifted, q_half.astype(complex))))
        if lost is not None:
            raise DesignError(f"(A, Q^½) not detectable: Q puts no weight on the mode at λ = {_eig_text(lam)} ({_mode_name(lost)})")
    if K is None:
        cause = " ".join(str(solver_error).split()) if solver_error is not None else ""
        what = f"{type(solver_error).__name__}: {cause}" if cause else type(solver_error).__name__
        raise DesignError(f"no gain from the solver ({what})")
    K = np.asarray(K, dtype=float)
    if not np.all(np.isfinite(K)):
        raise DesignError("a non-finite gain")
    with np.errstate(all="ignore"):  # a huge gain may overflow A − BK: that is a failure below
        closed = A - B @ K
    worst = float(np.max(np.linalg.eigvals(closed).real)) if np.all(np.isfinite(closed)) else math.inf
    if not worst < -CLOSED_LOOP_MARGIN:
        raise DesignError(f"closed loop A − BK's slowest mode at Re λ = {worst:.3g} 1/s, not below −{CLOSED_LOOP_MARGIN:g}")


def designed_gain(A: Matrix, B: Matrix, Q: Matrix, solve: Callable[[], Matrix]) -> Matrix:
    """The gain `solve()` designs from the weight Q on (A, B), checked by `check_design` (every
    gain designed from weights goes through here). Any exception of the solver becomes the
    `DesignError` of the first property that fails (the solver's own message when all else holds).
    """
    try:
        with np.errstate(all="ignore"):  # a failing design says so in its error, not in warnings
            K, failure = np.asarray(solve(), dtype=float), None
    except Exception as exc:  # noqa: BLE001 - any failure of a solver is a failure of the design
        K, failure = None, exc
    check_design(A, B, Q, K, failure)
    return K  # type: ignore[return-value]  # check_design raised if K is None


def lqr_gain(A: Matrix, B: Matrix, Q: Matrix, R: Matrix) -> Matrix:
    """LQR gain K (2×6) of eq. (41)–(42), minimising F = ½∫(xᵀQx + uᵀRu) dt with u = −Kx.

    K = R⁻¹BᵀP, with P the stabilising solution of PBR⁻¹BᵀP − PA − AᵀP = Q (python-control,
    imported here: it loads scipy.signal and scipy.stats, ~1 s that a run with a given gain skips).

    Raises:
        DesignError: the design does not give a stabilising gain (`check_design`: which property).
    """
    import control as ct

    return designed_gain(A, B, Q, lambda: ct.lqr(A, B, Q, R)[0])


def _vector(v: object) -> Vector:
    """v as the kernel's vectors are: contiguous float64 (a copy only where it is not)."""
    return np.ascontiguousarray(v, dtype=float)


class RefSample(NamedTuple):
    """The reference at one instant: desired state x_d (6,) and its time derivative ẋ_d (6,)
    (immutable; a NamedTuple, made every control period: a third of a frozen dataclass's cost)."""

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
        """Steps (2a)–(2c): measure x_k, compute z_k and d̂_k, keep z_k = x_k. Returns d̂_k (2,).
        In C (`blas.kernel.observe`): z = A_d x_{k−1} + B_d u, d̂ = (B_dᵀB_d)⁻¹B_dᵀ (x − z), each
        product np.dot's BLAS call (its bits)."""
        if self._x_prev is None:
            raise RuntimeError("observer used before reset(x0)")
        d_hat = np.empty(NU)
        try:
            _kernel.observe(self.Ad, self.Bd, self._pinv, self._x_prev, u_applied, x, d_hat)
        except (TypeError, ValueError, BufferError):  # not contiguous float64 arrays (a list, a view): as arrays
            Ad, Bd, pinv = (np.ascontiguousarray(a, dtype=float) for a in (self.Ad, self.Bd, self._pinv))
            _kernel.observe(Ad, Bd, pinv, self._x_prev, _vector(u_applied), _vector(x), d_hat)
        self.d_hat = d_hat
        return d_hat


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
        """(−K)(x − x_d) in C (`blas.kernel.feedback`: np.dot's BLAS call, its bits)."""
        u = np.empty(len(self.K))
        try:
            _kernel.feedback(self._minus_k(), x, ref.x, u)
        except (TypeError, ValueError, BufferError):  # not contiguous float64 arrays: as arrays
            _kernel.feedback(np.ascontiguousarray(self._minus_k(), dtype=float), _vector(x), _vector(ref.x), u)
        return u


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
        """(BᵀB)⁻¹Bᵀ(A x_d − ẋ_d) [N·m], subtracted from the feedback: the kernel's products
        (`blas.kernel.product`, np.dot's bits), as `command` forms it."""
        a_xd = np.empty(len(self.A))
        _kernel.product(np.ascontiguousarray(self.A, dtype=float), _vector(ref.x), a_xd)
        ff = np.empty(len(self._pinv_b))
        _kernel.product(np.ascontiguousarray(self._pinv_b, dtype=float), a_xd - _vector(ref.dx), ff)
        return ff

    def command(self, t: float, x: Vector, ref: RefSample) -> Vector:
        """(−K)(x − x_d) − (BᵀB)⁻¹Bᵀ(A x_d − ẋ_d) in C (`blas.kernel.tracking`: np.dot's BLAS calls)."""
        u = np.empty(len(self.K))
        try:
            _kernel.tracking(self._minus_k(), self._pinv_b, self.A, x, ref.x, ref.dx, u)
        except (TypeError, ValueError, BufferError):  # not contiguous float64 arrays: as arrays
            K, P, A = (np.ascontiguousarray(a, dtype=float) for a in (self._minus_k(), self._pinv_b, self.A))
            _kernel.tracking(K, P, A, _vector(x), _vector(ref.x), _vector(ref.dx), u)
        return u


_ROBUST = ("WithRobustObserver", "traction_torque", "Tyre")
"""Names of `twir_mj.controllers.robust`, re-exported here (imported on first use: robust imports
this module)."""


def __getattr__(name: str) -> object:
    if name in _ROBUST:
        from twir_mj.controllers import robust

        return getattr(robust, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
