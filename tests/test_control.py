"""Observer (eq. 16, 24) on a linear plant, LQR design against closed forms, the eq. (45) finding."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from twir_mj.control import (
    PAPER_K,
    PAPER_QC,
    PAPER_RC,
    CompoundDisturbanceObserver,
    RefSample,
    StateFeedbackLaw,
    TrackingLaw,
    WithObserver,
    WithoutObserver,
    lqr_gain,
)
from twir_mj.model import linear_ab
from twir_mj.params import PAPER
from twir_mj.references import Circle
from twir_mj.state import S

A, B = linear_ab(PAPER)


def run_linear_plant(Ts: float, disturbance, duration: float = 4.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of ẋ = Ax + B(u + d) with d sampled finely; controller (31)."""
    sub = 20  # d(t) varies within a period: integrate it on a finer grid
    h = Ts / sub
    Phi = scipy.linalg.expm(A * h)
    Gam = _gamma(h)
    ctrl = WithObserver(StateFeedbackLaw(PAPER_K), CompoundDisturbanceObserver(A, B, Ts), name="lqr_dob")
    x = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    ctrl.reset(x)
    ref = RefSample(np.zeros(6), np.zeros(6))
    n = round(duration / Ts)
    t = np.arange(n) * Ts
    d_true = np.zeros((n, 2))
    d_hat = np.zeros((n, 2))
    for k in range(n):
        u = ctrl.step(t[k], x, ref)
        d_true[k], d_hat[k] = disturbance(t[k]), ctrl.d_hat
        for i in range(sub):
            x = Phi @ x + Gam @ (u + disturbance(t[k] + (i + 0.5) * h))
    return t, d_true, d_hat


def _gamma(h: float) -> np.ndarray:
    """∫₀ʰ e^{Aτ} dτ B, from the block exponential of [[A, B], [0, 0]] h."""
    block = np.zeros((8, 8))
    block[:6, :6], block[:6, 6:] = A * h, B * h
    return scipy.linalg.expm(block)[:6, 6:]


def constant(t: float) -> np.ndarray:
    return np.array([0.3, -0.2])


def sinusoid(t: float) -> np.ndarray:
    return np.array([0.3 * math.sin(t + math.pi / 6) + 0.2, 0.4 * math.sin(2 * t + math.pi / 4) - 0.2])


@pytest.mark.parametrize("disturbance", [constant, sinusoid], ids=["constant", "sinusoid"])
def test_observer_recovers_input_disturbance_with_error_of_order_Ts(disturbance) -> None:
    """Eq. (25): the residual δ_k is O(T_s²) and is divided by B_d = T_s B, so the estimate's
    error is O(T_s): halving T_s halves it (ratio 2 ± 15 %), and at 1 ms it is below 1 % of d."""
    errors = {}
    for Ts in (2e-3, 1e-3, 5e-4):
        t, d, dh = run_linear_plant(Ts, disturbance)
        late = t > 1.0
        errors[Ts] = np.abs(dh[late] - d[late]).max()
    assert errors[1e-3] < 0.01 * 0.5
    assert errors[2e-3] / errors[1e-3] == pytest.approx(2.0, rel=0.15)
    assert errors[1e-3] / errors[5e-4] == pytest.approx(2.0, rel=0.15)


def test_observer_initialisation_follows_the_algorithm() -> None:
    obs = CompoundDisturbanceObserver(A, B, 1e-3)
    x0 = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    obs.reset(x0)
    np.testing.assert_array_equal(obs.d_hat, 0.0)  # d̂_0 = 0
    # With z_0 = x_0 and the exact Euler step, the estimate is exactly the injected input.
    d = np.array([0.2, -0.1])
    u = np.array([0.05, 0.05])
    x1 = obs.Ad @ x0 + obs.Bd @ (u + d)
    np.testing.assert_allclose(obs.update(x1, u), d, atol=1e-12)


def test_scalar_lqr_matches_closed_form() -> None:
    """ẋ = u, cost ∫ q x² + r u²: K = sqrt(q / r)."""
    K = lqr_gain(np.zeros((1, 1)), np.ones((1, 1)), np.array([[4.0]]), np.array([[0.25]]))
    assert K[0, 0] == pytest.approx(4.0)


def test_stated_weights_do_not_give_printed_eq45_but_nearby_ones_do() -> None:
    """Finding: Q_c = diag(4, 3, 20, 3.5, 0.001, 0.9), R_c = I of §4 give a different gain than
    eq. (45) (position gain −1.414 = −√(4/2), heading ±3.162 = √(20/2)); the printed K is the
    LQR gain of Q ≈ diag(1.5, 0.535, 1, 3, 0.249, 0.5) (fitted; see docs/paper_notes.md §2)."""
    K_stated = lqr_gain(A, B, PAPER_QC, PAPER_RC)
    assert K_stated[0, S.X] == pytest.approx(-math.sqrt(2.0), abs=1e-3)
    assert K_stated[1, S.PSI] == pytest.approx(math.sqrt(10.0), abs=1e-3)
    assert np.abs(K_stated - PAPER_K).max() > 0.5
    K_fit = lqr_gain(A, B, np.diag([1.49991, 0.53468, 0.999698, 2.99705, 0.249138, 0.499759]), PAPER_RC)
    np.testing.assert_allclose(K_fit, PAPER_K, atol=5e-4)  # the printed 3 decimals


def test_printed_gain_stabilises_the_nominal_model() -> None:
    assert np.linalg.eigvals(A - B @ PAPER_K).real.max() < 0


def test_tracking_feedforward_makes_the_circle_an_exact_solution_of_the_linear_model() -> None:
    """Eq. (33): with e = 0 and no disturbance, ẋ = A x_d + B u equals ẋ_d on the circle."""
    ctrl = WithoutObserver(TrackingLaw(PAPER_K, A, B), name="tracking")
    ref = Circle()(3.0)
    ctrl.reset(ref.x)
    u = ctrl.step(3.0, ref.x, ref)
    np.testing.assert_allclose(A @ ref.x + B @ u, ref.dx, atol=1e-9)
