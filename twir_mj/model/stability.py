"""What the linear theory predicts for the paper's observer-based loop on a perturbed plant.

The controller is designed on the nominal model (A_n, B_n) and runs at T_s with the compound
observer of §3.2; the plant is the true model (A_t, B_t) linearised at upright, held by a
zero-order hold: x_{k+1} = Φ x_k + Γ u_k with Φ = e^{A_t T_s}, Γ = ∫₀^{T_s} e^{A_t s} ds B_t.
The controller (eq. 16, 24, 31) is
    d̂_k = P (x_k − A_d x_{k−1} − B_d u_{k−1}),   P = (B_dᵀB_d)⁻¹B_dᵀ,   A_d = I + T_s A_n, B_d = T_s B_n,
    u_k = −K x_k − d̂_k,
so ξ_k = (x_k, x_{k−1}, u_{k−1}) evolves linearly, ξ_{k+1} = F ξ_k; the loop is predicted stable
when the spectral radius of F is below 1. The estimate's own recursion goes as I − P Γ (with
Γ ≈ T_s B_t): a model error in B shows there first.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from twir_mj.model.equations import linear_ab
from twir_mj.model.params import Params
from twir_mj.model.state import NU, NX

__all__ = ["closed_loop_matrix", "spectral_radius"]

Matrix = NDArray[np.float64]


def closed_loop_matrix(true: Params, nominal: Params, K: Matrix, Ts: float, observer: bool = True) -> Matrix:
    """F (14×14 with the observer, 6×6 without) of the sampled loop described in the module docstring."""
    A_t, B_t = linear_ab(true)
    block = np.zeros((NX + NU, NX + NU))
    block[:NX, :NX], block[:NX, NX:] = A_t * Ts, B_t * Ts
    E = scipy.linalg.expm(block)
    Phi, Gam = E[:NX, :NX], E[:NX, NX:]
    K = np.asarray(K, dtype=float)
    if not observer:
        return Phi - Gam @ K
    A_n, B_n = linear_ab(nominal)
    Ad, Bd = np.eye(NX) + Ts * A_n, Ts * B_n
    P = np.linalg.solve(Bd.T @ Bd, Bd.T)
    # u_k = Ku_x x_k + Ku_p x_{k−1} + Ku_u u_{k−1}
    Ku_x, Ku_p, Ku_u = -K - P, P @ Ad, P @ Bd
    n = 2 * NX + NU
    F = np.zeros((n, n))
    F[:NX, :NX] = Phi + Gam @ Ku_x
    F[:NX, NX : 2 * NX] = Gam @ Ku_p
    F[:NX, 2 * NX :] = Gam @ Ku_u
    F[NX : 2 * NX, :NX] = np.eye(NX)
    F[2 * NX :, :NX], F[2 * NX :, NX : 2 * NX], F[2 * NX :, 2 * NX :] = Ku_x, Ku_p, Ku_u
    return F


def spectral_radius(true: Params, nominal: Params, K: Matrix, Ts: float, observer: bool = True) -> float:
    """max |λ(F)|: below 1, the linear theory predicts the loop converges."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(true, nominal, K, Ts, observer)))))
