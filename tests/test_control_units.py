"""twir_mj/controllers/paper.py at unit level: the observer's bookkeeping, the controller compositions, the
tracking law, and the robust observer (WithRobustObserver, traction_torque).

Expected values are worked out here: a stub law whose torque is a known function of its inputs,
the Q-filter's exact first-order recursion written out with its α = 1 − e^{−ω T_s}, the clips by
hand, the traction torque μ (M + 2m) g r / 2 from the paper's parameters, and, for the limit
"all options off", the plain `WithObserver` (the paper's lqr_dob), torque for torque.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.controllers.paper import (
    PAPER_K,
    CompoundDisturbanceObserver,
    RefSample,
    StateFeedbackLaw,
    TrackingLaw,
    WithObserver,
    WithoutObserver,
    WithRobustObserver,
    lqr_gain,
    traction_torque,
)
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER
from twir_mj.model.state import NX, S

A, B = linear_ab(PAPER)
TS = 1e-3
ZERO_REF = RefSample(np.zeros(NX), np.zeros(NX))


class StubLaw:
    """u = (10 x[0] + t, −x[1]) + (x_d[0], x_d[2]): a torque that shows what it was given."""

    def __init__(self) -> None:
        self.resets: list[np.ndarray] = []
        self.refs: list[RefSample] = []

    def reset(self, x0: np.ndarray) -> None:
        self.resets.append(np.array(x0))

    def command(self, t: float, x: np.ndarray, ref: RefSample) -> np.ndarray:
        self.refs.append(ref)
        return np.array([10 * x[0] + t + ref.x[0], -x[1] + ref.x[2]])


# lqr_gain -----------------------------------------------------------------------------------------
def test_lqr_gain_of_a_double_integrator_is_its_closed_form() -> None:
    """ẍ = u, Q = diag(q1, q2), R = r: K = (√(q1/r), √(q2/r + 2√(q1/r)))."""
    q1, q2, r = 4.0, 1.0, 0.5
    K = lqr_gain(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.diag([q1, q2]), np.array([[r]]))
    k1 = math.sqrt(q1 / r)
    np.testing.assert_allclose(K, [[k1, math.sqrt(q2 / r + 2 * k1)]], rtol=1e-9)
    assert K.dtype == np.float64 and isinstance(K, np.ndarray)


# the observer's bookkeeping ---------------------------------------------------------------------
def test_observer_needs_a_positive_period_and_a_reset() -> None:
    with pytest.raises(ValueError, match="^Ts must be positive$"):
        CompoundDisturbanceObserver(A, B, 0.0)
    with pytest.raises(ValueError, match="^Ts must be positive$"):
        CompoundDisturbanceObserver(A, B, -1e-3)
    obs = CompoundDisturbanceObserver(A, B, 1e-9)  # any positive period
    np.testing.assert_array_equal(obs.d_hat, [0.0, 0.0])
    with pytest.raises(RuntimeError, match=r"^observer used before reset\(x0\)$"):
        obs.update(np.zeros(NX), np.zeros(2))


def test_observer_euler_model_and_pseudo_inverse() -> None:
    """A_d = I + T_s A, B_d = T_s B (eq. 15), and (B_dᵀB_d)⁻¹B_dᵀ is B_d's left inverse."""
    obs = CompoundDisturbanceObserver(A, B, 2e-3)
    np.testing.assert_allclose(obs.Ad, np.eye(NX) + 2e-3 * A, rtol=1e-15)
    np.testing.assert_allclose(obs.Bd, 2e-3 * B, rtol=1e-15)
    np.testing.assert_allclose(obs._pinv @ obs.Bd, np.eye(2), atol=1e-12)


def test_observer_keeps_its_own_copy_of_the_previous_state_and_resets_d_hat() -> None:
    obs = CompoundDisturbanceObserver(A, B, TS)
    x0 = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    obs.reset(x0)
    x0[S.THETA] = 5.0  # the caller's array changes afterwards: the observer's z_0 does not
    d = np.array([0.2, -0.1])
    x_start = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    x1 = x_start + TS * (A @ x_start + B @ d)  # eq. (15) with u = 0: d̂_1 = d exactly
    np.testing.assert_allclose(obs.update(x1, np.zeros(2)), d, atol=1e-10)
    x1[S.THETA] = 7.0  # again: z_1 is the observer's copy
    x2 = np.array(x_start + TS * (A @ x_start + B @ d))
    x2 = x2 + TS * (A @ x2)
    np.testing.assert_allclose(obs.update(x2, np.zeros(2)), [0, 0], atol=1e-10)
    obs.reset(np.array([0, 0, 0, 0, 0, 0]))  # integers: z_0 as floats
    np.testing.assert_array_equal(obs.d_hat, [0.0, 0.0])
    x = TS * (B @ np.array([0.3, 0.1]))
    np.testing.assert_allclose(obs.update(x, np.zeros(2)), [0.3, 0.1], atol=1e-10)


# WithoutObserver, WithObserver --------------------------------------------------------------------
def test_without_observer_is_the_law_as_it_is() -> None:
    law = StubLaw()
    c = WithoutObserver(law, name="plain")
    assert c.name == "plain" and c.observer is None
    np.testing.assert_array_equal(c.d_hat, [0.0, 0.0])
    x = np.array([0.1, 0.2, 0, 0, 0, 0])
    c.reset(x)
    assert len(law.resets) == 1 and np.array_equal(law.resets[0], x)
    np.testing.assert_allclose(c.step(0.5, x, ZERO_REF), [1.5, -0.2])
    c.note_applied(np.array([9.0, 9.0]))  # nothing to integrate
    np.testing.assert_allclose(c.step(0.5, x, ZERO_REF), [1.5, -0.2])
    np.testing.assert_array_equal(c.d_hat, [0.0, 0.0])


def test_with_observer_resets_everything_and_starts_at_d_hat_zero() -> None:
    law = StubLaw()
    obs = CompoundDisturbanceObserver(A, B, TS)
    c = WithObserver(law, obs, name="dob")
    assert c.name == "dob" and c.observer is obs
    np.testing.assert_array_equal(c.d_hat, [0.0, 0.0])
    x0 = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    c.reset(x0)
    np.testing.assert_allclose(c.step(0.0, x0, ZERO_REF), [0.0, -0.1])  # d̂_0 = 0: the law's torque
    d = np.array([0.2, -0.1])
    c.note_applied(np.zeros(2))
    x1 = x0 + TS * (A @ x0 + B @ d)
    u1 = c.step(TS, x1, ZERO_REF)
    np.testing.assert_allclose(c.d_hat, d, atol=1e-10)
    np.testing.assert_allclose(u1, [10 * x1[0] + TS, -x1[1]] - d, atol=1e-10)
    # A second run: reset forgets d̂, the held torque, and the first-step flag.
    c.reset(x0)
    np.testing.assert_array_equal(c.d_hat, [0.0, 0.0])
    np.testing.assert_allclose(c.step(0.0, x0, ZERO_REF), [0.0, -0.1])
    assert len(law.resets) == 2 and all(np.array_equal(r, x0) for r in law.resets)  # the law is reset at x0


def test_with_observer_integrates_its_own_command_unless_told_otherwise() -> None:
    """Without note_applied, the torque integrated over [t_0, t_1) is u_0 = law − d̂_0 = law."""
    c = WithObserver(StateFeedbackLaw(PAPER_K), CompoundDisturbanceObserver(A, B, TS), name="dob")
    x0 = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    c.reset(x0)
    u0 = c.step(0.0, x0, ZERO_REF)
    x1 = x0 + TS * (A @ x0 + B @ u0)  # the plant held u_0, no disturbance
    c.step(TS, x1, ZERO_REF)
    np.testing.assert_allclose(c.d_hat, [0, 0], atol=1e-10)
    c.note_applied([0, 0])  # a list of integers is taken as floats
    assert c._u.dtype == np.float64


# StateFeedbackLaw, TrackingLaw -----------------------------------------------------------------------
def test_state_feedback_is_minus_K_times_the_error() -> None:
    assert StateFeedbackLaw([[0, 0, 0, 1, 0, 0], [0, 0, 0, 1, 0, 0]]).K.dtype == np.float64  # a YAML gain of integers
    law = StateFeedbackLaw(PAPER_K.tolist())
    law.reset(np.zeros(NX))
    x = np.array([0.2, 0.01, 0.1, 0.05, 0.0, 0.02])
    xd = np.array([1.0, 0.0, 0.4, 0.3, 0.0, 0.0])
    np.testing.assert_allclose(law.command(0.0, x, RefSample(xd, np.ones(NX))), -PAPER_K @ (x - xd), rtol=1e-15)


def test_tracking_feedforward_is_the_least_squares_input_of_the_reference() -> None:
    """(BᵀB)⁻¹Bᵀ(A x_d − ẋ_d): for ẋ_d = A x_d + B v the feedforward is −v, exactly; the law
    subtracts it from −K e."""
    ints = TrackingLaw(PAPER_K, np.eye(NX, dtype=int), np.array([[1, 0], [0, 1], [0, 0], [1, 2], [0, 0], [0, 0]]))
    assert ints.A.dtype == np.float64 and ints.B.dtype == np.float64  # the nominal model as floats
    law = TrackingLaw(PAPER_K, A.tolist(), B.tolist())
    xd = np.array([0.5, 0.0, 0.3, 0.7, 0.0, 0.2])
    v = np.array([0.12, -0.04])
    ref = RefSample(xd, A @ xd + B @ v)
    np.testing.assert_allclose(law.feedforward(ref), -v, atol=1e-12)
    x = xd + np.array([0.01, 0.02, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(law.command(0.0, x, ref), -PAPER_K @ (x - xd) + v, atol=1e-12)


# traction_torque ---------------------------------------------------------------------------------------
def test_traction_torque_is_half_the_weight_times_mu_times_r() -> None:
    """μ = 0.8 on the paper's robot: 0.8 · 0.825 kg · 9.81 m/s² · 0.033 m / 2 = 0.10683 N·m."""
    assert traction_torque(0.825, 9.81, 0.033, 0.8) == pytest.approx(0.8 * 0.825 * 9.81 * 0.033 / 2, rel=1e-15)
    assert traction_torque(0.825, 9.81, 0.033, 0.8) == pytest.approx(0.10683, abs=1e-5)
    assert traction_torque(2.0, 10.0, 0.1, 0.5) == pytest.approx(0.5, rel=1e-15)


# WithRobustObserver --------------------------------------------------------------------------------
def euler_plant(x: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """x_{k+1} = x_k + T_s (A x_k + B τ) (eq. 15 as a plant): the observer then reads d exactly."""
    return x + TS * (A @ x + B @ torque)


def closed_loop(ctrl, d, n: int, clip: float | None = None, x0=None):
    """n periods on the Euler plant with disturbance d (2,); the actuator clips to ±clip and the
    controller is told what was applied. Returns the torques, d̂ and (for the robust one) d_raw."""
    x = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]) if x0 is None else x0
    ctrl.reset(x)
    us, dh, raw = [], [], []
    for k in range(n):
        u = ctrl.step(k * TS, x, ZERO_REF)
        us.append(u.copy())
        dh.append(ctrl.d_hat.copy())
        raw.append(getattr(ctrl, "d_raw", ctrl.d_hat).copy())
        applied = u if clip is None else np.clip(u, -clip, clip)
        ctrl.note_applied(applied)
        x = euler_plant(x, applied + d)
    return np.array(us), np.array(dh), np.array(raw)


def robust(**options) -> WithRobustObserver:
    return WithRobustObserver(StateFeedbackLaw(PAPER_K), CompoundDisturbanceObserver(A, B, TS), "robust", TS, **options)


def test_with_every_limit_off_it_is_the_papers_lqr_dob_torque_for_torque() -> None:
    d = np.array([0.05, -0.03])
    plain = WithObserver(StateFeedbackLaw(PAPER_K), CompoundDisturbanceObserver(A, B, TS), "lqr_dob")
    r = robust()
    assert r.alpha is None and r.estimate_limit is r.traction_limit is r.torque_limit is None
    assert r.position_error_limit is None and r.heading_error_limit is None and r.name == "robust"
    for clip in (None, 0.1):  # with an actuator limit too: both integrate what was applied
        u0, d0, _ = closed_loop(plain, d, 20, clip)
        u1, d1, raw = closed_loop(r, d, 20, clip)
        np.testing.assert_array_equal(u1, u0)
        np.testing.assert_array_equal(d1, d0)
        np.testing.assert_array_equal(raw, d1)  # no filter: d̂ is the paper's estimate
    np.testing.assert_allclose(d1[5:], np.tile(d, (15, 1)), atol=1e-9)  # and it is d


@pytest.mark.parametrize("omega", [50.0, 300.0])
def test_q_filter_is_the_exact_first_order_lag_of_the_estimate(omega: float) -> None:
    """A constant d seen exactly from k = 1 on: d̄_k = d (1 − (1 − α)^k), α = 1 − e^{−ω T_s};
    the raw estimate d_raw stays d."""
    d = np.array([0.08, -0.05])
    r = robust(q_bandwidth=omega)
    alpha = 1 - math.exp(-omega * TS)
    assert r.alpha == pytest.approx(alpha, rel=1e-12) and isinstance(r.alpha, float)
    _, dh, raw = closed_loop(r, d, 30)
    k = np.arange(30)[:, None]
    np.testing.assert_allclose(dh, d * (1 - (1 - alpha) ** k), atol=1e-9)
    np.testing.assert_allclose(raw[1:], np.tile(d, (29, 1)), atol=1e-9)
    np.testing.assert_array_equal(raw[0], [0, 0])  # d̂_0 = 0 before any update


def test_estimate_limit_bounds_the_compensation_not_the_raw_estimate() -> None:
    d = np.array([0.5, -0.3])
    r = robust(estimate_limit=0.2)
    _, dh, raw = closed_loop(r, d, 6)
    np.testing.assert_allclose(dh[1:], np.tile([0.2, -0.2], (5, 1)), atol=1e-12)
    np.testing.assert_allclose(raw[1:], np.tile(d, (5, 1)), atol=1e-9)


def test_the_filter_runs_on_the_bounded_estimate() -> None:
    """With both: d̄_k = clip(d̄_{k−1} + α (d − d̄_{k−1}), ±0.1), worked out step by step."""
    d = np.array([0.3, 0.05])
    omega = 400.0
    alpha = 1 - math.exp(-omega * TS)
    r = robust(q_bandwidth=omega, estimate_limit=0.1)
    _, dh, _ = closed_loop(r, d, 12)
    want = np.zeros(2)
    for k in range(1, 12):
        want = np.clip(want + alpha * (d - want), -0.1, 0.1)
        np.testing.assert_allclose(dh[k], want, atol=1e-9, err_msg=str(k))
    assert dh[-1][0] == pytest.approx(0.1) and dh[-1][1] < 0.05


class BigLaw(StubLaw):
    """A law that asks for (3, −2) N·m whatever it sees (and records what it saw)."""

    def command(self, t, x, ref):
        self.refs.append(ref)
        return np.array([3.0, -2.0])


def test_traction_limit_bounds_the_law_before_the_compensation_and_torque_limit_the_total() -> None:
    """u = sat_m(sat_f(law) − d̂): law (3, −2), d̂ = (0.2, −0.1): sat_f at 0.5 gives (0.3, −0.4);
    adding sat_m at 0.35 gives (0.3, −0.35)."""
    d = np.array([0.2, -0.1])
    for options, want in (
        ({"traction_limit": 0.5}, [0.5 - 0.2, -0.5 + 0.1]),
        ({"traction_limit": 0.5, "torque_limit": 0.35}, [0.3, -0.35]),
        ({"torque_limit": 1.0}, [1.0, -1.0]),
        ({}, [3.0 - 0.2, -2.0 + 0.1]),
    ):
        r = WithRobustObserver(BigLaw(), CompoundDisturbanceObserver(A, B, TS), "r", TS, **options)
        x = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
        r.reset(x)
        u0 = r.step(0.0, x, ZERO_REF)
        x = euler_plant(x, u0 + d)  # told nothing: it integrates its own (limited) command
        u1 = r.step(TS, x, ZERO_REF)
        np.testing.assert_allclose(r.d_hat, d, atol=1e-9, err_msg=str(options))
        np.testing.assert_allclose(u1, want, atol=1e-9, err_msg=str(options))


def test_torque_limit_is_what_the_observer_integrates_without_note_applied() -> None:
    """The held torque is the limited one: on a plant that held it, d̂ stays 0."""
    r = WithRobustObserver(BigLaw(), CompoundDisturbanceObserver(A, B, TS), "r", TS, torque_limit=0.4)
    x = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    r.reset(x)
    for k in range(4):
        u = r.step(k * TS, x, ZERO_REF)
        np.testing.assert_allclose(np.abs(u), [0.4, 0.4], atol=1e-9)
        np.testing.assert_allclose(r.d_hat, [0, 0], atol=1e-9)
        x = euler_plant(x, u)


@pytest.mark.parametrize(
    "pos_lim, head_lim, x_now, xd, seen",
    [
        (0.2, 0.1, [1.0, 0, 0.5, 0, 0, 0], [3.0, 0, 0.0, 0, 0, 0], [1.2, 0, 0.4, 0, 0, 0]),  # both beyond, both signs
        (0.2, 0.1, [1.0, 0, 0.5, 0, 0, 0], [-3.0, 0, 1.5, 0, 0, 0], [0.8, 0, 0.6, 0, 0, 0]),  # the other signs
        (0.2, 0.1, [1.0, 0, 0.5, 0, 0, 0], [1.1, 0, 0.45, 0, 0, 0], [1.1, 0, 0.45, 0, 0, 0]),  # within: unchanged
        (0.2, None, [1.0, 0, 0.5, 0, 0, 0], [3.0, 0, 2.0, 0, 0, 0], [1.2, 0, 2.0, 0, 0, 0]),  # position only
        (None, 0.1, [1.0, 0, 0.5, 0, 0, 0], [3.0, 0, 2.0, 0, 0, 0], [3.0, 0, 0.6, 0, 0, 0]),  # heading only
    ],
    ids=["beyond", "beyond-other-sign", "within", "position-only", "heading-only"],
)
def test_reference_governor_moves_the_setpoint_within_reach(pos_lim, head_lim, x_now, xd, seen) -> None:
    """The law sees x_d moved to x − clip(x − x_d, ±limit) in x and ψ only; the other components
    of x_d and the whole ẋ_d are passed as they are."""
    law = StubLaw()
    r = WithRobustObserver(law, CompoundDisturbanceObserver(A, B, TS), "r", TS,
                           position_error_limit=pos_lim, heading_error_limit=head_lim)
    x = np.array(x_now, float)
    xd = np.array(xd, float)
    xd[S.THETA], xd[S.DX], xd[S.DTHETA], xd[S.DPSI] = 0.01, 0.3, 0.02, 0.25  # passed through
    want = np.array(seen, float)
    want[S.THETA], want[S.DX], want[S.DTHETA], want[S.DPSI] = 0.01, 0.3, 0.02, 0.25
    dx = np.arange(6.0)
    r.reset(x)
    r.step(0.0, x, RefSample(xd.copy(), dx))
    got = law.refs[-1]
    np.testing.assert_allclose(got.x, want, atol=1e-15)
    np.testing.assert_array_equal(got.dx, dx)


def test_without_a_governor_the_law_gets_the_reference_itself() -> None:
    law = StubLaw()
    r = WithRobustObserver(law, CompoundDisturbanceObserver(A, B, TS), "r", TS, q_bandwidth=10.0)
    ref = RefSample(np.array([5.0, 0, 3.0, 0, 0, 0]), np.zeros(NX))
    r.reset(np.zeros(NX))
    r.step(0.0, np.zeros(NX), ref)
    assert law.refs[-1] is ref


def test_a_new_robust_controller_reports_zero_estimates() -> None:
    r = robust(q_bandwidth=100.0)
    np.testing.assert_array_equal(r.d_hat, [0.0, 0.0])
    np.testing.assert_array_equal(r.d_raw, [0.0, 0.0])


def test_robust_reset_forgets_the_filtered_and_the_raw_estimate() -> None:
    d = np.array([0.1, 0.1])
    r = robust(q_bandwidth=100.0)
    closed_loop(r, d, 5)
    assert np.all(r.d_hat != 0) and np.all(r.d_raw != 0)
    r.reset(np.zeros(NX))
    np.testing.assert_array_equal(r.d_hat, [0, 0])
    np.testing.assert_array_equal(r.d_raw, [0, 0])
    # and the first step after the reset does not update the observer (d̂_0 = 0 again)
    u = r.step(0.0, np.array([0.0, 0.1, 0, 0, 0, 0]), ZERO_REF)
    np.testing.assert_allclose(u, -PAPER_K @ np.array([0.0, 0.1, 0, 0, 0, 0]), rtol=1e-15)
    np.testing.assert_array_equal(r.d_raw, [0, 0])
