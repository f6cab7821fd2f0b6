"""The baseline laws (twir_mj/controllers/baselines.py) at unit level: no closed-loop run.

Expected values come from the definitions worked out here (the PD cascade's law and its
equivalent gain written term by term from docs/baselines.md), the H∞ Riccati theory (the game
Riccati residual, the LQR limit), and docs/baselines.md's printed defaults and gain at x_e = 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.controllers.baselines import (
    DEFAULT_GAMMA,
    DEFAULT_HINF_Q,
    DEFAULT_HINF_R,
    HinfRelin,
    PDCascade,
    PDGains,
    hinf_gain,
)
from twir_mj.controllers.paper import RefSample
from twir_mj.model.equations import linear_ab, numeric_jacobian
from twir_mj.model.params import PAPER, Params
from twir_mj.model.state import NX, S

A, B = linear_ab(PAPER)
Q = np.diag([1.5, 3.0, 1.0, 2.0, 0.1, 0.2])


def riccati_by_hamiltonian(S_: np.ndarray) -> np.ndarray:
    """P of AᵀP + PA − P S P + Q = 0 from the stable invariant subspace [X1; X2] of the
    Hamiltonian [[A, −S], [−Q, −Aᵀ]]: P = X2 X1⁻¹ (written here, not scipy's ARE solver)."""
    w, V = np.linalg.eig(np.block([[A, -S_], [-Q, -A.T]]))
    st = V[:, w.real < 0]
    P = np.real(st[NX:] @ np.linalg.inv(st[:NX]))
    assert np.abs(A.T @ P + P @ A - P @ S_ @ P + Q).max() < 1e-8 * np.abs(P).max()
    return P


def game_P(R: np.ndarray, gamma: float) -> np.ndarray:
    """The game's P: S = B R⁻¹ Bᵀ − γ⁻² B Bᵀ (B_w = B)."""
    return riccati_by_hamiltonian(B @ np.linalg.inv(R) @ B.T - B @ B.T / gamma**2)


# hinf_gain --------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["equivalent", "game"])
@pytest.mark.parametrize("R", [np.eye(2), np.diag([2.0, 0.5])], ids=["I", "diag(2, 0.5)"])
def test_hinf_gain_is_R_inv_Bt_P_of_the_game_riccati_solution(method: str, R: np.ndarray) -> None:
    """P from the Hamiltonian's stable subspace (written here, not scipy's ARE solver)."""
    gamma = 3.0
    P = game_P(R, gamma)
    np.testing.assert_allclose(hinf_gain(A, B, Q, R, gamma, method=method), np.linalg.solve(R, B.T @ P), atol=1e-6)


def test_hinf_gain_default_method_is_the_equivalent_one() -> None:
    R = np.diag([2.0, 0.5])
    K = hinf_gain(A, B, Q, R, 3.0)
    P = game_P(R, 3.0)
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ P), atol=1e-6)


def test_hinf_gain_at_infinite_gamma_is_the_lqr_gain_for_any_R() -> None:
    """γ = ∞: S = B R⁻¹ Bᵀ, the LQR Riccati equation; P again from the Hamiltonian."""
    R = np.diag([2.0, 0.5])
    P = riccati_by_hamiltonian(B @ np.linalg.inv(R) @ B.T)
    np.testing.assert_allclose(hinf_gain(A, B, Q, R, math.inf), np.linalg.solve(R, B.T @ P), atol=1e-6)
    np.testing.assert_allclose(hinf_gain(A, B, Q, [[2.0, 0.0], [0.0, 0.5]], math.inf), np.linalg.solve(R, B.T @ P), atol=1e-6)


def test_gamma_must_exceed_the_root_of_the_largest_eigenvalue_of_R() -> None:
    R = np.diag([4.0, 1.0])  # λ_max = 4: γ must exceed 2
    with pytest.raises(ValueError, match=r"^gamma must exceed sqrt\(max eigenvalue of R\) = 2 \(got 1\.9\)$"):
        hinf_gain(A, B, Q, R, 1.9)
    with pytest.raises(ValueError, match=r"got 2\.0\)$"):
        hinf_gain(A, B, Q, R, 2.0)  # γ² = λ_max: no stabilising solution, refused
    assert np.all(np.isfinite(hinf_gain(A, B, Q, R, 2.1)))  # just above: solved
    assert np.all(np.isfinite(hinf_gain(A, B, Q, R, 2.1, method="game")))


def test_unknown_method_is_refused() -> None:
    with pytest.raises(ValueError, match=r"^unknown method 'bogus'; expected 'equivalent' or 'game'$"):
        hinf_gain(A, B, Q, np.eye(2), 3.0, method="bogus")


def test_the_documented_defaults_give_the_documented_gain() -> None:
    """docs/baselines.md: Q = diag(1.5, 3, 1, 2, 0.1, 0.2), R = I, γ = 5 give at x_e = 0
    K_x = −0.88, K_θ = −3.22, K_ψ = ∓0.72 (printed to two decimals)."""
    assert DEFAULT_HINF_Q == (1.5, 3.0, 1.0, 2.0, 0.1, 0.2) and DEFAULT_HINF_R == (1.0, 1.0) and DEFAULT_GAMMA == 5.0
    K = HinfRelin(np.diag(DEFAULT_HINF_Q), np.diag(DEFAULT_HINF_R), DEFAULT_GAMMA).K0
    np.testing.assert_allclose(K[:, S.X], [-0.88, -0.88], atol=0.005)
    np.testing.assert_allclose(K[:, S.THETA], [-3.22, -3.22], atol=0.005)
    np.testing.assert_allclose(K[:, S.PSI], [-0.72, 0.72], atol=0.005)


# HinfRelin ----------------------------------------------------------------------------------------
def test_hinf_relin_stores_its_options_and_its_gain_at_the_upright_equilibrium() -> None:
    Qi = np.diag([2, 3, 1, 2, 1, 1])  # integers, as a YAML file may give them
    ctrl = HinfRelin(Qi.tolist(), [[1, 0], [0, 1]], 4)  # lists and an int: stored as float arrays
    assert ctrl.gamma == 4.0 and isinstance(ctrl.gamma, float)
    assert ctrl.Q.dtype == np.float64 and ctrl.R.dtype == np.float64
    assert ctrl.nominal is PAPER and ctrl.relinearize_every == 1 and ctrl.riccati_failures == 0
    # K0 at x_e = 0 is the gain of the closed-form A, B of eq. (13) (Jacobian error ~1e-9).
    np.testing.assert_allclose(ctrl.K0, hinf_gain(A, B, Qi.astype(float), np.eye(2), 4.0), atol=1e-6)
    np.testing.assert_array_equal(ctrl.K, ctrl.K0)
    assert ctrl.K is not ctrl.K0


def test_hinf_relin_uses_its_nominal_parameters() -> None:
    p = Params(M=1.2, l=0.15)
    ctrl = HinfRelin(Q, np.eye(2), 5.0, p)
    np.testing.assert_allclose(ctrl.K0, hinf_gain(*linear_ab(p), Q, np.eye(2), 5.0), atol=1e-6)
    x = np.array([0.0, 0.3, 0.0, 0.0, 0.5, 0.0])
    ctrl.command(0.0, x, RefSample(np.zeros(NX), np.zeros(NX)))
    np.testing.assert_allclose(ctrl.K, hinf_gain(*numeric_jacobian(p, x), Q, np.eye(2), 5.0), atol=1e-6)


def test_relinearize_every_must_be_at_least_one() -> None:
    with pytest.raises(ValueError, match="^relinearize_every must be ≥ 1$"):
        HinfRelin(Q, np.eye(2), 5.0, relinearize_every=0)
    assert HinfRelin(Q, np.eye(2), 5.0, relinearize_every=1).relinearize_every == 1  # the smallest allowed


@pytest.mark.parametrize("every", [2, 3])
@pytest.mark.parametrize("reset", [True, False], ids=["reset", "fresh"])
def test_relinearize_every_n_periods(every: int, reset: bool) -> None:
    """Every n-th period (k = 0, n, 2n, …) the gain is the one at the state of that period,
    from the first command on (with or without a reset first)."""
    ctrl = HinfRelin(Q, np.eye(2), 5.0, relinearize_every=every)
    ref = RefSample(np.zeros(NX), np.zeros(NX))
    states = [np.array([0.0, 0.05 * (k + 1), 0.0, 0.0, 0.1 * k, 0.0]) for k in range(7)]
    if reset:
        ctrl.reset(states[0])
    gains = []
    for x in states:
        u = ctrl.command(0.0, x, ref)
        np.testing.assert_allclose(u, -ctrl.K @ x, rtol=1e-15)
        gains.append(ctrl.K.copy())
    for k, K in enumerate(gains):
        at = states[every * (k // every)]
        np.testing.assert_allclose(K, hinf_gain(*numeric_jacobian(PAPER, at), Q, np.eye(2), 5.0), atol=1e-6, err_msg=str(k))
    assert not np.allclose(gains[every - 1], gains[every], atol=1e-4)  # the state matters
    assert ctrl.riccati_failures == 0


def test_hinf_relin_feeds_back_the_error_to_the_reference() -> None:
    ctrl = HinfRelin(Q, np.eye(2), 5.0)
    x = np.array([0.2, 0.01, 0.1, 0.05, 0.0, 0.02])
    xd = np.array([1.0, 0.0, 0.4, 0.3, 0.0, 0.0])
    u = ctrl.command(0.0, x, RefSample(xd, np.ones(NX)))
    np.testing.assert_allclose(u, -ctrl.K @ (x - xd), rtol=1e-14)


def test_a_riccati_failure_keeps_the_previous_gain_and_is_counted_until_reset() -> None:
    """A non-finite state has no Jacobian (scipy refuses NaN: ValueError): the gain is kept."""
    ctrl = HinfRelin(Q, np.eye(2), 5.0)
    ref = RefSample(np.zeros(NX), np.zeros(NX))
    x1 = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    ctrl.command(0.0, x1, ref)
    K1 = ctrl.K.copy()
    bad = np.full(NX, np.nan)
    u = ctrl.command(0.001, bad, ref)
    assert ctrl.riccati_failures == 1 and np.all(np.isnan(u))
    np.testing.assert_array_equal(ctrl.K, K1)
    ctrl.command(0.002, bad, ref)
    assert ctrl.riccati_failures == 2
    ctrl.reset(np.zeros(NX))
    assert ctrl.riccati_failures == 0
    np.testing.assert_array_equal(ctrl.K, ctrl.K0)


def test_reset_restarts_the_relinearisation_count() -> None:
    ctrl = HinfRelin(Q, np.eye(2), 5.0, relinearize_every=2)
    ref = RefSample(np.zeros(NX), np.zeros(NX))
    x = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    ctrl.command(0.0, x, ref)  # k = 0: relinearised at x
    ctrl.reset(np.zeros(NX))
    ctrl.command(0.0, x, ref)  # k = 0 again after the reset: relinearised at x (not kept at K0)
    assert not np.allclose(ctrl.K, ctrl.K0, atol=1e-3)
    ctrl2 = HinfRelin(Q, np.eye(2), 5.0)  # reset copies K0: changing K in place leaves K0
    ctrl2.reset(x)
    ctrl2.K[:] = 0.0
    assert np.abs(ctrl2.K0).max() > 0.1


# PDCascade ----------------------------------------------------------------------------------------
def test_pd_defaults_are_the_documented_ones() -> None:
    """docs/baselines.md: kp_θ 4.0, kd_θ 0.6, kp_x 0.22, kd_x 0.42, kp_ψ 0.7, kd_ψ 0.5, limit 0.25 rad."""
    assert PDGains() == PDGains(4.0, 0.6, 0.22, 0.42, 0.7, 0.5, 0.25)
    assert PDCascade().gains == PDGains()


GAINS = PDGains(kp_theta=3.0, kd_theta=0.5, kp_x=0.2, kd_x=0.4, kp_psi=0.8, kd_psi=0.3, theta_ref_limit=0.1)


def pd_by_hand(x: np.ndarray, xd: np.ndarray, g: PDGains = GAINS) -> np.ndarray:
    """docs/baselines.md's law, term by term."""
    th_ref = min(max(g.kp_x * (xd[0] - x[0]) + g.kd_x * (xd[3] - x[3]), -g.theta_ref_limit), g.theta_ref_limit)
    common = g.kp_theta * (x[1] - th_ref) + g.kd_theta * x[4]
    diff = g.kp_psi * (xd[2] - x[2]) + g.kd_psi * (xd[5] - x[5])
    return np.array([common - diff, common + diff])


@pytest.mark.parametrize(
    "x, xd",
    [
        ([0.01, 0.02, -0.03, 0.1, -0.2, 0.05], [0.05, 0.0, 0.01, 0.02, 0.0, 0.04]),  # inside the limit
        ([0.0, 0.05, 0.3, 0.0, 0.1, -0.2], [5.0, 0.0, -0.1, 0.0, 0.0, 0.1]),  # setpoint ahead: +limit
        ([0.0, -0.05, 0.0, 0.5, 0.0, 0.0], [-5.0, 0.0, 0.2, -1.0, 0.0, 0.0]),  # behind: −limit
    ],
    ids=["linear", "ahead", "behind"],
)
def test_pd_cascade_is_the_documented_law(x, xd) -> None:
    pd = PDCascade(GAINS)
    pd.reset(np.zeros(NX))
    x, xd = np.array(x), np.array(xd)
    u = pd.command(0.0, x, RefSample(xd, np.zeros(NX)))
    np.testing.assert_allclose(u, pd_by_hand(x, xd), rtol=1e-14, atol=1e-16)


def test_pd_theta_setpoint_saturates_at_plus_and_minus_the_limit() -> None:
    """Far ahead: θ_ref = +0.1, common = kp_θ (0 − 0.1) = −0.3; far behind: +0.3 (no heading error)."""
    pd = PDCascade(GAINS)
    for xd0, want in ((100.0, -0.3), (-100.0, 0.3)):
        u = pd.command(0.0, np.zeros(NX), RefSample(np.array([xd0, 0, 0, 0, 0, 0]), np.zeros(NX)))
        np.testing.assert_allclose(u, [want, want], rtol=1e-14)


def test_pd_equivalent_gain_entry_by_entry() -> None:
    """u = −K(x − x_d) unsaturated: K_x = −kp_θ kp_x, K_θ = −kp_θ, K_ẋ = −kp_θ kd_x, K_θ̇ = −kd_θ on
    both wheels; K_ψ = ∓kp_ψ, K_ψ̇ = ∓kd_ψ (left −, right +)."""
    g = GAINS
    want = np.array(
        [
            [-3.0 * 0.2, -3.0, -0.8, -3.0 * 0.4, -0.5, -0.3],
            [-3.0 * 0.2, -3.0, 0.8, -3.0 * 0.4, -0.5, 0.3],
        ]
    )
    np.testing.assert_allclose(PDCascade(g).equivalent_gain(), want, rtol=1e-15)
