"""The paper's analytic model: nonlinear dynamics (eq. 5–6) and closed-form A, B (eq. 8, 13).

The printed equations (1)–(3) and (6) contain typos. The model here is the Lagrangian model of
the paper's ref. [28] (Kim, Kim & Kwak) written in mass-matrix form, with these corrections,
each checked by the fact that it linearises at x_e = 0 to the printed eq. (43)–(44) and to the
closed forms a_ij, b_i under eq. (8):

1. Eq. (1): the friction term "2/C (ẋ/r − θ̇)" is 2C/r (ẋ/r − θ̇) (a force from two axle torques).
2. Eq. (2): signs. With θ > 0 tilting forward, the pitch equation is
   Ml cosθ ẍ + (Ml² + I2) θ̈ − (Ml² + I1 − I3) ψ̇² sinθ cosθ − Mgl sinθ − 2C(ẋ/r − θ̇) = −(τ_L + τ_R);
   the printed "−(Ml² + I2) θ̈" and the sign of the friction term are typos (eq. 6's Ω3 agrees with
   the version here).
3. Eq. (6), Ω2 and Ω3: the friction term "2C((x5 − x4/r)/r)" is 2C(x5 − x4/r): the pitch equation's
   friction is a torque, not a force; only this reproduces a44, a45, a54, a55 of eq. (8).
4. Eq. (3): the Coriolis term "[Mlẋ − 2(I3 − I1 − Ml²)] ψ̇ sinθ" misses θ̇ cosθ on its second part;
   eq. (6)'s Ω5 has it right: [Mlẋ + 2(Ml² + I1 − I3) θ̇ cosθ] ψ̇ sinθ. This form conserves energy
   together with the −Ml ψ̇² sinθ term of eq. (1) (checked in the tests).
5. Under eq. (8), a52 is printed "Mlg(2J + Mr² + 2mr²)/Λ" with Λ's "MI²" meaning Ml²; b6's
   denominator is Jd² + (2I3 + 4K + d²m) r² (the bracket is misplaced in print).

The paper prints eq. (43)–(44) truncated in some entries (162.07 for 162.078, −8.01 for −8.0154)
and rounded in others; the tests accept either, to the printed digit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.params import Params
from twir_mj.model.state import INPUT_NAMES, NU, NX, STATE_NAMES, S, U

__all__ = [
    "dynamics", "accelerations", "coefficients", "Coefficients", "linear_ab", "numeric_jacobian", "energy", "Lambda",
    "state_space", "linear_summary",
]

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def Lambda(p: Params) -> float:
    """Λ = 2 I2 J + 2 J M l² + I2 M r² + 2 I2 m r² + 2 M l² m r² (under eq. 8) [kg²·m⁴]."""
    return (
        2 * p.I2 * p.J
        + 2 * p.J * p.M * p.l**2
        + p.I2 * p.M * p.r**2
        + 2 * p.I2 * p.m * p.r**2
        + 2 * p.M * p.l**2 * p.m * p.r**2
    )


def _yaw_denominator(p: Params) -> float:
    """J d² + (2 I3 + 4 K + d² m) r²: twice r² times the yaw inertia at θ = 0 [kg·m⁴]."""
    return p.J * p.d**2 + (2 * p.I3 + 4 * p.K + p.d**2 * p.m) * p.r**2


def dynamics(x: Vector, u: Vector, p: Params) -> Vector:
    """ẋ = f(x, u) of eq. (5) with the corrections listed in the module docstring.

    Args:
        x: paper state [x, θ, ψ, ẋ, θ̇, ψ̇], shape (6,), SI units.
        u: wheel torques [τ_L, τ_R] [N·m], shape (2,) — including any input disturbance.
        p: physical parameters.

    Returns:
        ẋ, shape (6,).
    """
    return np.array(accelerations(coefficients(p), float(x[S.THETA]), float(x[S.DX]), float(x[S.DTHETA]),
                                  float(x[S.DPSI]), float(u[U.LEFT]), float(u[U.RIGHT])))


@dataclass(frozen=True, slots=True)
class Coefficients:
    """The parameter groups of eq. (5)'s right-hand side, computed once per parameter set."""

    r: float
    Ml: float  # M l [kg·m]
    two_C: float  # 2 C [N·m·s/rad]
    Mgl: float  # M g l [N·m]
    k_i: float  # M l² + I1 − I3 [kg·m²]
    k_yaw: float  # I1 − I3 + M l² (the same sum, in the order eq. 3's yaw inertia adds it) [kg·m²]
    a: float  # M + 2m + 2J/r² [kg]
    c_: float  # M l² + I2 [kg·m²]
    i_psi0: float  # I3 + 2K + m d²/2 + J d²/(2r²) [kg·m²]
    d: float
    two_r: float
    C_d2: float  # C d²
    two_r2: float  # 2 r²


@lru_cache(maxsize=64)
def coefficients(p: Params) -> Coefficients:
    """Coefficients of `accelerations` for parameter set `p` (cached: Params is immutable)."""
    M, m, l, d, r, C, g = p.M, p.m, p.l, p.d, p.r, p.C, p.g
    I1, I2, I3, J, K = p.I1, p.I2, p.I3, p.J, p.K
    return Coefficients(
        r=r,
        Ml=M * l,
        two_C=2 * C,
        Mgl=M * g * l,
        k_i=M * l**2 + I1 - I3,
        k_yaw=I1 - I3 + M * l**2,
        a=M + 2 * m + 2 * J / r**2,
        c_=M * l**2 + I2,
        i_psi0=I3 + 2 * K + m * d**2 / 2 + J * d**2 / (2 * r**2),
        d=d,
        two_r=2 * r,
        C_d2=C * d**2,
        two_r2=2 * r**2,
    )


def accelerations(
    k: Coefficients, th: float, dx: float, dth: float, dpsi: float, tau_l: float, tau_r: float
) -> tuple[float, float, float, float, float, float]:
    """ẋ = f(x, u) of eq. (5) on plain floats (θ, ẋ, θ̇, ψ̇ [SI], τ_L, τ_R [N·m]): the same
    arithmetic as `dynamics`, without arrays, for the integrators' inner loop."""
    tau_sum = tau_l + tau_r
    tau_diff = tau_r - tau_l
    s, c = math.sin(th), math.cos(th)
    slip = dx / k.r - dth  # wheel speed relative to the body, both wheels together [rad/s]
    # Generalised forces on x [N] and θ [N·m] (right-hand sides of eq. 1 and 2).
    f_x = tau_sum / k.r - k.two_C * slip / k.r + k.Ml * s * (dth * dth + dpsi * dpsi)
    f_th = -tau_sum + k.two_C * slip + k.Mgl * s + k.k_i * s * c * (dpsi * dpsi)
    # Mass matrix [[a, b cosθ], [b cosθ, c_]] of the (x, θ) subsystem.
    b = k.Ml * c
    det = k.a * k.c_ - b * b
    ddx = (k.c_ * f_x - b * f_th) / det
    ddth = (k.a * f_th - b * f_x) / det
    # Yaw (eq. 3 with Ω5, Ω6 of eq. 6).
    i_psi = k.i_psi0 + k.k_yaw * s * s
    coriolis = (k.Ml * dx + 2 * k.k_i * dth * c) * dpsi * s
    ddpsi = (tau_diff * k.d / k.two_r - coriolis - k.C_d2 * dpsi / k.two_r2) / i_psi
    return dx, dth, dpsi, ddx, ddth, ddpsi


def linear_ab(p: Params) -> tuple[Matrix, Matrix]:
    """Closed-form A (6×6) and B (6×2) of eq. (13) at x_e = 0, from the a_ij, b_i under eq. (8)."""
    M, m, l, d, r, C, g = p.M, p.m, p.l, p.d, p.r, p.C, p.g
    lam = Lambda(p)
    P = 2 * p.J + M * r**2 + 2 * m * r**2
    Q = M * l**2 + p.I2 + M * l * r
    yaw = _yaw_denominator(p)
    A = np.zeros((NX, NX))
    A[S.X, S.DX] = A[S.THETA, S.DTHETA] = A[S.PSI, S.DPSI] = 1.0  # A1 of eq. (7)
    A[S.DX, S.THETA] = -((M * r * l) ** 2) * g / lam  # a42
    A[S.DX, S.DX] = -2 * C * Q / lam  # a44
    A[S.DX, S.DTHETA] = 2 * C * r * Q / lam  # a45
    A[S.DTHETA, S.THETA] = M * l * g * P / lam  # a52
    A[S.DTHETA, S.DX] = (2 * C * M * l + 2 * C * P / r) / lam  # a54
    A[S.DTHETA, S.DTHETA] = -(2 * C * P + 2 * C * M * l * r) / lam  # a55
    A[S.DPSI, S.DPSI] = -C * d**2 / yaw  # a66
    b4 = r * Q / lam
    b5 = -(P + M * l * r) / lam
    b6 = -d * r / yaw
    B = np.zeros((NX, NU))
    B[S.DX] = (b4, b4)
    B[S.DTHETA] = (b5, b5)
    B[S.DPSI] = (b6, -b6)
    return A, B


def state_space(A: Matrix, B: Matrix, *, name: str = "twir"):
    """ẋ = A x + B u as a python-control StateSpace with the paper's state and input names
    (STATE_NAMES, INPUT_NAMES; the outputs are the states, C = I, D = 0)."""
    import control as ct

    return ct.ss(A, B, np.eye(NX), np.zeros((NX, NU)), name=name, states=list(STATE_NAMES), inputs=list(INPUT_NAMES),
                 outputs=list(STATE_NAMES))


def _eigenvalues(M: Matrix) -> list[complex]:
    """M's eigenvalues, sorted by real part, then imaginary part (so that output is stable)."""
    return sorted((complex(v) for v in np.linalg.eigvals(M)), key=lambda v: (round(v.real, 12), round(v.imag, 12)))


def linear_summary(A: Matrix, B: Matrix, K: Matrix | None = None) -> dict[str, object]:
    """What a control engineer reads off a linearisation: the named A (6×6) and B (6×2), the
    eigenvalues of A (open loop) and of A − BK (closed loop, when a gain K (2×6) is given), and the
    rank of the controllability matrix [B, AB, …, A⁵B] (full = 6: every mode can be moved).

    Returns a mapping of plain Python values (lists of floats; eigenvalues as complex numbers)."""
    ctrb = np.hstack([np.linalg.matrix_power(A, i) @ B for i in range(NX)])
    out: dict[str, object] = {
        "states": list(STATE_NAMES),
        "inputs": list(INPUT_NAMES),
        "A": np.asarray(A, dtype=float).tolist(),
        "B": np.asarray(B, dtype=float).tolist(),
        "eig_A": _eigenvalues(A),
        "controllability_rank": int(np.linalg.matrix_rank(ctrb)),
    }
    if K is not None:
        out["K"] = np.asarray(K, dtype=float).tolist()
        out["eig_closed_loop"] = _eigenvalues(A - B @ K)
    return out


def numeric_jacobian(
    p: Params, x0: Vector | None = None, u0: Vector | None = None, eps: float = 1e-6
) -> tuple[Matrix, Matrix]:
    """∂f/∂x and ∂f/∂u at (x0, u0) by central differences (default: the upright equilibrium)."""
    x0 = np.zeros(NX) if x0 is None else np.asarray(x0, float)
    u0 = np.zeros(NU) if u0 is None else np.asarray(u0, float)
    A = np.empty((NX, NX))
    B = np.empty((NX, NU))
    for i in range(NX):
        e = np.zeros(NX)
        e[i] = eps
        A[:, i] = (dynamics(x0 + e, u0, p) - dynamics(x0 - e, u0, p)) / (2 * eps)
    for j in range(NU):
        e = np.zeros(NU)
        e[j] = eps
        B[:, j] = (dynamics(x0, u0 + e, p) - dynamics(x0, u0 - e, p)) / (2 * eps)
    return A, B


def energy(x: Vector, p: Params) -> float:
    """Total mechanical energy [J] of the model (kinetic + gravity), zero at rest upright at θ=π/2.

    Used to check that the corrected equations conserve energy when C = 0 and u = 0.
    """
    th, dx, dth, dpsi = x[S.THETA], x[S.DX], x[S.DTHETA], x[S.DPSI]
    s, c = math.sin(th), math.cos(th)
    M, m, l, d, r = p.M, p.m, p.l, p.d, p.r
    a = M + 2 * m + 2 * p.J / r**2
    kin_long = 0.5 * a * dx**2 + M * l * c * dx * dth + 0.5 * (M * l**2 + p.I2) * dth**2
    i_psi = p.I3 + 2 * p.K + m * d**2 / 2 + p.J * d**2 / (2 * r**2) + (p.I1 - p.I3 + M * l**2) * s * s
    return kin_long + 0.5 * i_psi * dpsi**2 + M * p.g * l * c
