"""Section 2: A, B of MuJoCo beside the closed forms of eq. (13) and the printed eq. (43)–(44).

Also the eigenvalues of A and of A − BK with the printed K of eq. (45), each with the band that
LIN_REL_TOL errors in the entries propagate to.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import linear_sum_assignment

from twir_mj.controllers.paper import PAPER_K
from twir_mj.plants.linearize import mujoco_linearization
from twir_mj.plants.mjcf import NAMES, build_model
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER, Params
from twir_mj.model.state import NU, NX, S, U
from twir_mj.studies.validation.checks import CAUSES, EIG_ABS_FLOOR, LIN_REL_TOL, Check, Matrix, Vector

__all__ = [
    "PRINTED_A2",
    "PRINTED_B2",
    "PRINTED_A_DIGIT",
    "PRINTED_B_DIGIT",
    "A_ENTRIES",
    "B_ENTRIES",
    "EntryComparison",
    "EigenComparison",
    "Linearisation",
    "mujoco_ab",
    "eig_tolerance",
    "compare_linearization",
]

PRINTED_A2: Matrix = np.array(
    [[0, -14.50, 0, -32.47, 1.07, 0], [0, 162.07, 0, 242.88, -8.01, 0], [0, 0, 0, 0, 0, -5.66]]
)
"""Rows 4–6 of A as printed in eq. (43)."""
PRINTED_B2: Matrix = np.array([[107.159, 107.159], [-801.536, -801.536], [-191.648, 191.648]])
"""Rows 4–6 of B as printed in eq. (44)."""
PRINTED_A_DIGIT = 0.01
"""Last printed digit of eq. (43): entries are truncated or rounded to it (162.07 for 162.078)."""
PRINTED_B_DIGIT = 0.001
"""Last printed digit of eq. (44)."""

A_ENTRIES: dict[str, tuple[int, int]] = {
    "a42": (S.DX, S.THETA),
    "a44": (S.DX, S.DX),
    "a45": (S.DX, S.DTHETA),
    "a52": (S.DTHETA, S.THETA),
    "a54": (S.DTHETA, S.DX),
    "a55": (S.DTHETA, S.DTHETA),
    "a66": (S.DPSI, S.DPSI),
}
"""The non-zero entries of A2 (eq. 13) by the paper's names → (row, column) of A."""
B_ENTRIES: dict[str, tuple[int, int]] = {
    "b4": (S.DX, U.LEFT),
    "b5": (S.DTHETA, U.LEFT),
    "b6": (S.DPSI, U.LEFT),
    "b4 (τ_R)": (S.DX, U.RIGHT),
    "b5 (τ_R)": (S.DTHETA, U.RIGHT),
    "−b6 (τ_R)": (S.DPSI, U.RIGHT),
}
"""The entries of B2 (eq. 13): (b4, b5, b6) for τ_L and (b4, b5, −b6) for τ_R."""
_DAMPING_ENTRIES = frozenset({"a44", "a45", "a54", "a55", "a66"})
"""The entries of eq. (13) proportional to the axle damping C."""


@dataclass(frozen=True)
class EntryComparison:
    """One a_ij or b_i: MuJoCo, its contact term (C = 0), the closed form (13), the printed (43)–(44).

    Units: 1/s² (position columns of A), 1/s (velocity columns), 1/(kg·m²)-like for B (per N·m).
    """

    entry: str
    row: int  # 1-based, as in the paper
    col: int  # 1-based
    mujoco: float
    contact_term: float  # the same entry linearised with C = 0 (zero for non-damping entries)
    closed_form: float
    abs_diff: float  # mujoco − closed_form
    rel_diff: float
    rel_diff_damping_part: float  # (mujoco − contact_term − closed_form) / closed_form
    printed: float | None = None  # eq. (43)–(44), nominal set only
    abs_diff_printed: float | None = None
    rel_diff_printed: float | None = None


@dataclass(frozen=True)
class EigenComparison:
    """Eigenvalues [1/s] of one matrix, matched pole by pole to the closed form's."""

    closed_form: Vector  # complex
    mujoco: Vector  # complex, reordered to match closed_form
    tol: Vector  # band of each pole [1/s] (eig_tolerance)
    printed: Vector | None = None  # from eq. (43)–(45), nominal set only


@dataclass(frozen=True)
class Linearisation:
    """compare_linearization's result: the matrices, the entry table, eigenvalues and Checks."""

    case: str
    A_mujoco: Matrix  # (6, 6)
    B_mujoco: Matrix  # (6, 2)
    A_mujoco_C0: Matrix  # (6, 6), wheel damping C = 0
    A_closed_form: Matrix
    B_closed_form: Matrix
    entries: tuple[EntryComparison, ...]
    eigenvalues: dict[str, EigenComparison]  # "A", "A-BK"
    checks: tuple[Check, ...]


def mujoco_ab(p: Params, model: mujoco.MjModel | None = None) -> tuple[Matrix, Matrix]:
    """A (6×6), B (6×2) of the MuJoCo robot (default: build_model(p)) at the upright equilibrium."""
    return mujoco_linearization(p, model=model)


def _sorted_eig(M: Matrix) -> Vector:
    ev = np.linalg.eigvals(M).astype(complex)
    return ev[np.lexsort((ev.imag, np.round(ev.real, 9)))]


def _match(ref: Vector, got: Vector) -> Vector:
    """`got` reordered so that got[i] is the eigenvalue nearest ref[i] (optimal assignment)."""
    _, cols = linear_sum_assignment(np.abs(ref[:, None] - got[None, :]))
    return got[cols]


def _without_damping(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of `model` with the wheel joints' damping set to zero (C = 0)."""
    m = copy.copy(model)
    for w in (NAMES.left_wheel, NAMES.right_wheel):
        m.dof_damping[m.joint(w).dofadr[0]] = 0.0
    return m


def _entries() -> list[tuple[str, tuple[int, int]]]:
    return list(A_ENTRIES.items()) + list(B_ENTRIES.items())


def eig_tolerance(A: Matrix, B: Matrix, K: Matrix | None, extra: dict[str, float]) -> Vector:
    """First-order bound on each eigenvalue's shift when every a_ij, b_i errs by LIN_REL_TOL.

    For each entry e of A2, B2 the eigenvalues of A (or A − BK) are recomputed with the entry
    changed by δ_e = LIN_REL_TOL·|e| + extra[e] (extra: the measured contact terms), and the
    matched shifts are summed: tol_i = Σ_e |λ_i(e + δ_e) − λ_i|. Ill-conditioned (slow) poles
    get a wide band, well-conditioned ones a narrow one.
    """

    def eig(A_: Matrix, B_: Matrix) -> Vector:
        return _sorted_eig(A_ if K is None else A_ - B_ @ K)

    ref = eig(A, B)
    tol = np.zeros(len(ref))
    for name, (i, j) in _entries():
        is_a = name.startswith("a")
        M = (A if is_a else B).copy()
        delta = LIN_REL_TOL * abs(M[i, j]) + extra.get(name, 0.0)
        M[i, j] += delta
        got = eig(M, B) if is_a else eig(A, M)
        tol += np.abs(_match(ref, got) - ref)
    return np.maximum(tol, EIG_ABS_FLOOR)


def compare_linearization(
    p: Params, *, model: mujoco.MjModel | None = None, case: str = "", printed: bool | None = None
) -> Linearisation:
    """A, B of MuJoCo against eq. (13)'s closed forms (and the printed eq. 43–44 for the nominal set).

    The damping entries (a44, a45, a54, a55, a66) of eq. (13) are proportional to C. MuJoCo's soft
    wheel–floor contact adds a velocity coupling of its own, present with C = 0 (a44 ≈ +0.28 /s,
    a54 ≈ +0.18 /s nominal): so they are compared as the part the damping contributes,
    a_ij(C) − a_ij(C = 0), the C = 0 remainder being reported as the contact term. Every other
    entry is compared as it is. Eigenvalues of A and A − BK (K = PAPER_K, eq. 45) get the
    tolerance bands of eig_tolerance.
    """
    base_model = build_model(p) if model is None else model
    A_mj, B_mj = mujoco_ab(p, base_model)
    A_c0, _ = mujoco_ab(p, _without_damping(base_model))
    A_cf, B_cf = linear_ab(p)
    if printed is None:
        printed = p == PAPER
    checks: list[Check] = []
    rows: list[EntryComparison] = []
    contact_terms: dict[str, float] = {}
    for name, (i, j) in _entries():
        is_a = name.startswith("a")
        mj = float((A_mj if is_a else B_mj)[i, j])
        cf = float((A_cf if is_a else B_cf)[i, j])
        damping = name in _DAMPING_ENTRIES
        contact = float(A_c0[i, j]) if damping else 0.0
        contact_terms[name] = abs(contact)
        compared = mj - contact
        cause = CAUSES["lin_damping"] if damping else CAUSES["lin_contact"]
        label = f"{name} MuJoCo{' − contact term' if damping else ''} vs closed form"
        checks.append(Check("linearisation", label, cf, compared, LIN_REL_TOL, "rel", "", cause, case))
        pr: float | None = None
        if printed:
            pr = float((PRINTED_A2 if is_a else PRINTED_B2)[i - S.DX, j])
            digit = PRINTED_A_DIGIT if is_a else PRINTED_B_DIGIT
            tol = LIN_REL_TOL + digit / abs(pr)
            checks.append(
                Check("linearisation", label.replace("closed form", "printed"), pr, compared, tol, "rel", "",
                      cause + "; " + CAUSES["lin_printed"], case)
            )
            checks.append(
                Check("linearisation", f"{name} closed form vs printed", pr, cf, digit / abs(pr), "rel", "",
                      CAUSES["lin_printed"], case)
            )
        rows.append(
            EntryComparison(
                entry=name, row=int(i) + 1, col=int(j) + 1, mujoco=mj, contact_term=contact, closed_form=cf,
                abs_diff=mj - cf, rel_diff=(mj - cf) / cf, rel_diff_damping_part=(compared - cf) / cf,
                printed=pr,
                abs_diff_printed=None if pr is None else mj - pr,
                rel_diff_printed=None if pr is None else (mj - pr) / pr,
            )
        )
    # Structural zeros of eq. (13): each row's other entries, against the row's scale.
    zero_worst = 0.0
    for M_mj, M_cf in ((A_mj, A_cf), (B_mj, B_cf)):
        for i in range(S.DX, NX):
            scale = float(np.max(np.abs(M_cf[i]))) or 1.0
            mask = M_cf[i] == 0
            if mask.any():
                zero_worst = max(zero_worst, float(np.max(np.abs(M_mj[i][mask]))) / scale)
    checks.append(Check("linearisation", "structural zeros (max |a_ij| / row scale)", 0.0, zero_worst, LIN_REL_TOL,
                        "abs", "", CAUSES["lin_zero"], case))
    kin = float(np.max(np.abs(A_mj[: S.DX] - _kinematic_rows())))
    checks.append(Check("linearisation", "kinematic rows A1 = [0 I]", 0.0, kin, LIN_REL_TOL, "abs", "",
                        CAUSES["lin_zero"], case))

    eig: dict[str, EigenComparison] = {}
    for key, K in (("A", None), ("A-BK", PAPER_K)):
        ref = _sorted_eig(A_cf if K is None else A_cf - B_cf @ K)
        got = _match(ref, _sorted_eig(A_mj if K is None else A_mj - B_mj @ K))
        tol = eig_tolerance(A_cf, B_cf, K, contact_terms)
        ev_printed = None
        if printed:
            A_pr, B_pr = _printed_ab()
            ev_printed = _match(ref, _sorted_eig(A_pr if K is None else A_pr - B_pr @ K))
        eig[key] = EigenComparison(closed_form=ref, mujoco=got, tol=tol, printed=ev_printed)
        for n_, (a, b, t_) in enumerate(zip(ref, got, tol)):
            label = f"{key} λ{n_ + 1} = {a.real:.3f}{a.imag:+.3f}j"
            checks.append(Check("eigenvalues", label + " |Δλ|", 0.0, float(abs(b - a)), float(t_), "max", "1/s",
                                CAUSES["eig"], case))
    return Linearisation(
        case=case,
        A_mujoco=A_mj,
        B_mujoco=B_mj,
        A_mujoco_C0=A_c0,
        A_closed_form=A_cf,
        B_closed_form=B_cf,
        entries=tuple(rows),
        eigenvalues=eig,
        checks=tuple(checks),
    )


def _kinematic_rows() -> Matrix:
    """A1 = [0 I] (eq. 13): the first three rows of A, the rates of x, θ, ψ."""
    A1 = np.zeros((S.DX, NX))
    A1[:, S.DX :] = np.eye(NX - S.DX)
    return A1


def _printed_ab() -> tuple[Matrix, Matrix]:
    """A, B of eq. (43)–(44) as printed, completed with the kinematic rows."""
    A = np.zeros((NX, NX))
    A[: S.DX, S.DX :] = np.eye(NX - S.DX)
    A[S.DX :] = PRINTED_A2
    B = np.zeros((NX, NU))
    B[S.DX :] = PRINTED_B2
    return A, B
