"""Observer (eq. 16, 24) on a linear plant, LQR design against closed forms, the eq. (45) finding."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from twir_mj.controllers.paper import (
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
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER
from twir_mj.signals.references import Circle
from twir_mj.model.state import S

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


# Eq. (43)–(44) as printed (rows ẍ, θ̈, ψ̈ of A and B), typed here: an expectation independent of
# the observer's own A_d, B_d. Printed entries are within one unit of their last digit of the
# closed forms (tests/test_model.py), so a d̂ computed on them differs from one on the closed forms
# by |pinv(B)| (|ΔA| |x| + |ΔB| |u|) < 1e-5 N·m at the states used here.
PRINTED_A = np.zeros((6, 6))
PRINTED_A[0, 3] = PRINTED_A[1, 4] = PRINTED_A[2, 5] = 1.0
PRINTED_A[3] = [0, -14.50, 0, -32.47, 1.07, 0]
PRINTED_A[4] = [0, 162.07, 0, 242.88, -8.01, 0]
PRINTED_A[5] = [0, 0, 0, 0, 0, -5.66]
PRINTED_B = np.zeros((6, 2))
PRINTED_B[3:] = [[107.159, 107.159], [-801.536, -801.536], [-191.648, 191.648]]


def euler_step(x: np.ndarray, torque: np.ndarray, Ts: float) -> np.ndarray:
    """x_{k+1} = (I + T_s A) x_k + T_s B (u_k + d_k) (eq. 15) on the printed A, B."""
    return x + Ts * (PRINTED_A @ x + PRINTED_B @ torque)


def test_observer_initialisation_follows_the_algorithm() -> None:
    """Step (1): d̂_0 = 0, z_0 = x_0; one step of the Euler model of eq. (15) with input u + d
    gives back d from eq. (16), (24)."""
    Ts = 1e-3
    obs = CompoundDisturbanceObserver(A, B, Ts)
    x0 = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    obs.reset(x0)
    np.testing.assert_array_equal(obs.d_hat, 0.0)  # d̂_0 = 0
    d = np.array([0.2, -0.1])
    u = np.array([0.05, 0.05])
    x1 = euler_step(x0, u + d, Ts)
    np.testing.assert_allclose(obs.update(x1, u), d, rtol=0, atol=1e-4)
    # the estimate is d, not u + d, nor the state difference: a second step without d gives 0
    x2 = euler_step(x1, u, Ts)
    np.testing.assert_allclose(obs.update(x2, u), 0.0, rtol=0, atol=1e-4)


def test_observer_sees_a_disturbance_in_the_instant_after_the_period_it_acts_in() -> None:
    """Closed loop on the printed Euler model: d = (0.2, −0.1) N·m held over [t_3, t_4) only.
    At t_k the controller reads x_k and updates the observer with the torque of [t_{k−1}, t_k):
    d̂_0 … d̂_3 = 0, d̂_4 = d, d̂_5 = 0; and u_k = −K x_k − d̂_k with d̂ of the same instant."""
    Ts = 1e-3
    ctrl = WithObserver(StateFeedbackLaw(PAPER_K), CompoundDisturbanceObserver(A, B, Ts), name="lqr_dob")
    x = np.array([0.0, 0.1, 0.0, 0.2, 0.0, 0.0])
    ctrl.reset(x)
    ref = RefSample(np.zeros(6), np.zeros(6))
    d = np.array([0.2, -0.1])
    d_hat = []
    for k in range(7):
        u = ctrl.step(k * Ts, x, ref)
        d_hat.append(ctrl.d_hat.copy())
        np.testing.assert_allclose(u, -PAPER_K @ x - ctrl.d_hat, rtol=0, atol=1e-15)
        x = euler_step(x, u + (d if k == 3 else 0.0), Ts)
    expected = np.zeros((7, 2))
    expected[4] = d
    np.testing.assert_allclose(np.array(d_hat), expected, rtol=0, atol=1e-4)


def test_observer_integrates_the_torque_it_is_told_was_applied() -> None:
    """The motors hold a clipped torque (±0.1 N·m) while the law asks for more (0.37 N·m at t_0):
    told the applied torque (note_applied), d̂ is the disturbance d = (0.05, 0.05); had it
    integrated the command, it would be off by the clipped share (0.27 N·m at t_1)."""
    Ts = 1e-3
    ctrl = WithObserver(StateFeedbackLaw(PAPER_K), CompoundDisturbanceObserver(A, B, Ts), name="lqr_dob")
    x = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    ctrl.reset(x)
    ref = RefSample(np.zeros(6), np.zeros(6))
    d = np.array([0.05, 0.05])
    clipped = []
    for k in range(4):
        u = ctrl.step(k * Ts, x, ref)
        if k:
            np.testing.assert_allclose(ctrl.d_hat, d, rtol=0, atol=1e-4)
        applied = np.clip(u, -0.1, 0.1)
        clipped.append(np.abs(u - applied).max())
        ctrl.note_applied(applied)
        x = euler_step(x, applied + d, Ts)
    assert min(clipped[:3]) > 0.05  # the periods before d̂_1, d̂_2, d̂_3 were all clipped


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


def test_tracking_feedforward_on_the_case4_circle_is_the_wheel_friction() -> None:
    """On a circle at constant speed on level ground, upright, the only torque needed is the one
    that balances each wheel's viscous friction C × (wheel speed relative to the body): τ_L,R =
    C (v ∓ ω d/2) / r (§4: C = 0.005, d = 0.195, r = 0.033), here 0.16676 and 0.17415 N·m for the
    paper's v = 1.125 m/s, ω = 0.25 rad/s. The feedforward of eq. (33) must be that torque."""
    law = TrackingLaw(PAPER_K, A, B)
    ref = Circle(speed=1.125, yaw_rate=0.25, psi0=math.pi / 2)(2.0)
    C, d, r = 0.005, 0.195, 0.033
    expected = [C * (1.125 - 0.25 * d / 2) / r, C * (1.125 + 0.25 * d / 2) / r]
    np.testing.assert_allclose(law.command(2.0, ref.x, ref), expected, rtol=1e-9)
    np.testing.assert_allclose(expected, [0.16676, 0.17415], atol=1e-5)
