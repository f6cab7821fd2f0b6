"""Baseline controllers: H∞ re-linearised (ref. [20]) and PD cascade, with and without observer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.controllers.baselines import HinfRelin, PDCascade, PDGains, hinf_gain
from twir_mj.controllers.paper import RefSample, lqr_gain
from twir_mj.model.equations import linear_ab, numeric_jacobian
from twir_mj.model.params import PAPER
from twir_mj.controllers.registry import controller_spec
from twir_mj.scenario.schema import ScenarioError, build_controller, parse_scenario
from twir_mj.sim.loop import simulate
from twir_mj.model.state import NX, S

A, B = linear_ab(PAPER)
Q = np.diag([1.5, 3.0, 1.0, 2.0, 0.1, 0.2])
R = np.eye(2)

# Riccati solutions agree to solver precision; the gain is O(1), so 1e-6 absolute is generous.
RICCATI_TOL = 1e-6

CASE1 = {
    "duration": 8.0,
    "initial_state": {"theta": 0.3},
    "reference": {"kind": "setpoint", "x": 1.5, "psi": 0.4},
}
# After 8 s the paper's gain leaves about 6 mm of the 1.5 m step (slowest pole −0.70 s⁻¹).
SETPOINT_TOL = {"x": 0.03, "psi": 0.01}


def test_hinf_tends_to_lqr_as_gamma_grows() -> None:
    K_lqr = lqr_gain(A, B, Q, R)
    errors = [np.max(np.abs(hinf_gain(A, B, Q, R, g) - K_lqr)) for g in (2.0, 10.0, 100.0, 1e4)]
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-6  # O(γ⁻²) = 1e-8 times the gain scale
    assert np.allclose(hinf_gain(A, B, Q, R, math.inf), K_lqr, atol=RICCATI_TOL)


def test_game_riccati_equals_its_lqr_equivalent_and_gain_grows_as_gamma_shrinks() -> None:
    K_game = hinf_gain(A, B, Q, R, 3.0, method="game")
    K_eq = hinf_gain(A, B, Q, R, 3.0)
    assert np.allclose(K_game, K_eq, atol=RICCATI_TOL)
    # Same P as LQR with weight R_γ = (R⁻¹ − γ⁻²I)⁻¹ = 9/8 I; K = R⁻¹BᵀP = R⁻¹R_γ K_LQR(R_γ).
    R_gamma = R / (1 - 1 / 9)
    assert np.allclose(K_eq, R_gamma @ lqr_gain(A, B, Q, R_gamma), atol=RICCATI_TOL)
    assert np.linalg.norm(hinf_gain(A, B, Q, R, 1.5)) > np.linalg.norm(K_eq)
    with pytest.raises(ValueError, match="gamma"):
        hinf_gain(A, B, Q, R, 1.0)


def test_hinf_relin_relinearises_at_the_sensed_state() -> None:
    ctrl = HinfRelin(Q, R, 5.0, PAPER)
    x = np.zeros(NX)
    x[S.THETA], x[S.DTHETA] = 0.4, 1.0
    ctrl.reset(x)
    ref = RefSample(np.zeros(NX), np.zeros(NX))
    u = ctrl.command(0.0, x, ref)
    A_x, B_x = numeric_jacobian(PAPER, x)
    assert np.allclose(ctrl.K, hinf_gain(A_x, B_x, Q, R, 5.0), atol=RICCATI_TOL)
    assert not np.allclose(ctrl.K, ctrl.K0, atol=1e-3)  # the operating point matters
    assert np.allclose(u, -ctrl.K @ x)


def test_pd_cascade_equivalent_gain_stabilises_the_nominal_model_and_matches_its_law() -> None:
    pd = PDCascade(PDGains())
    K = pd.equivalent_gain()
    assert np.max(np.linalg.eigvals(A - B @ K).real) < 0
    pd.reset(np.zeros(NX))
    x = np.array([0.01, 0.02, -0.03, 0.1, -0.2, 0.05])  # small: pitch setpoint not limited
    xd = np.array([0.05, 0.0, 0.01, 0.0, 0.0, 0.0])
    assert np.allclose(pd.command(0.0, x, RefSample(xd, np.zeros(NX))), -K @ (x - xd))


def test_pd_cascade_limits_the_pitch_setpoint() -> None:
    gains = PDGains(theta_ref_limit=0.1)
    pd = PDCascade(gains)
    pd.reset(np.zeros(NX))
    far = RefSample(np.array([100.0, 0, 0, 0, 0, 0]), np.zeros(NX))
    u = pd.command(0.0, np.zeros(NX), far)
    assert np.allclose(u, -gains.kp_theta * 0.1)


@pytest.mark.parametrize("kind", ["pd_cascade", "pd_cascade_dob", "lqr_dob"])
def test_controller_balances_the_nominal_robot_and_reaches_the_paper_setpoint(kind: str) -> None:
    sc = parse_scenario(CASE1 | {"controller": {"kind": kind}})
    result = simulate(sc, "mujoco")
    assert result.status == "completed"
    err = result.x[-1] - result.x_ref[-1]
    assert abs(err[S.X]) < SETPOINT_TOL["x"]
    assert abs(err[S.PSI]) < SETPOINT_TOL["psi"]
    assert abs(err[S.THETA]) < 0.01


def test_hinf_relin_balances_the_nominal_robot_on_mujoco() -> None:
    sc = parse_scenario(CASE1 | {"duration": 1.5, "controller": {"kind": "hinf_relin", "gamma": 5.0}})
    result = simulate(sc, "mujoco")
    assert result.status == "completed"
    # From θ = 0.3 rad the pitch stays below 0.4 rad, is within 0.1 rad at 1.5 s (while the robot
    # still accelerates towards x = 1.5 m), and x heads for the setpoint.
    assert np.max(np.abs(result.x[:, S.THETA])) < 0.4
    assert abs(result.x[-1, S.THETA]) < 0.1
    assert result.x[-1, S.X] > 0.3


def test_controller_options_are_validated_per_kind() -> None:
    base = {"duration": 1.0, "reference": {"kind": "setpoint"}}
    with pytest.raises(ScenarioError, match="gamma: not an option of controller kind 'lqr'"):
        parse_scenario(base | {"controller": {"kind": "lqr", "gamma": 3.0}}, "f.yaml")
    with pytest.raises(ScenarioError, match="kp_x: not an option"):
        parse_scenario(base | {"controller": {"kind": "hinf_relin", "kp_x": 1.0}}, "f.yaml")
    with pytest.raises(ScenarioError, match="gamma"):
        parse_scenario(base | {"controller": {"kind": "hinf_relin", "gamma": 0.9}}, "f.yaml")
    with pytest.raises(ScenarioError, match="controller.bogus: unknown key"):
        parse_scenario(base | {"controller": {"kind": "pd_cascade", "bogus": 1}}, "f.yaml")


def test_build_controller_passes_the_yaml_options() -> None:
    hinf = build_controller(controller_spec(kind="hinf_relin", gamma=7.0, Q=(1, 1, 1, 1, 0.1, 0.1)), 1e-3)
    assert isinstance(hinf.law, HinfRelin) and hinf.law.gamma == 7.0 and hinf.law.Q[S.DTHETA, S.DTHETA] == 0.1
    assert hinf.observer is None
    pd = build_controller(controller_spec(kind="pd_cascade_dob", kp_theta=5.0), 1e-3)
    assert isinstance(pd.law, PDCascade) and pd.law.gains.kp_theta == 5.0 and pd.observer is not None
    assert pd.law.gains.kd_theta == PDGains().kd_theta
