"""The analytic plant integrates eq. (5) accurately; both plants report falls and divergence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from twir_mj.signals.disturbances import PAPER_EQ46, Step
from twir_mj.model.equations import dynamics
from twir_mj.model.params import PAPER, Params
from twir_mj.plants import AnalyticPlant, make_plant, zero_disturbance
from twir_mj.scenario.schema import parse_scenario
from twir_mj.sim.loop import simulate
from twir_mj.model.state import S


def test_rk4_matches_an_adaptive_reference_solution() -> None:
    """RK4 at 0.5 ms on dynamics whose fastest open-loop mode is ~40 /s: error ~ (hλ)⁵ ≈ 1e-11."""
    x0 = np.array([0.0, 0.05, 0.0, 0.1, 0.0, 0.3])
    u = np.array([0.02, 0.03])
    plant = AnalyticPlant(PAPER)
    plant.reset(x0)
    for k in range(300):
        plant.advance(u, PAPER_EQ46, k * 1e-3, 1e-3)
    ref = solve_ivp(lambda t, x: dynamics(x, u + PAPER_EQ46(t), PAPER), (0, 0.3), x0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plant.sense(), ref.y[:, -1], rtol=1e-8, atol=1e-9)


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_a_fall_ends_the_run_and_is_reported(plant: str) -> None:
    scenario = parse_scenario(
        {
            "duration": 3.0,
            "initial_state": {"theta": 0.3},
            "reference": {"kind": "setpoint"},
            "controller": {"kind": "lqr", "gain": {"K": [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]}},
        }
    )
    r = simulate(scenario, plant)
    assert r.status == "fell" and r.fell
    assert 0.2 < r.t_end < 1.5  # a 0.1 m pendulum from 0.3 rad falls in a fraction of a second
    assert abs(r.x[-1, S.THETA]) > np.pi / 2
    assert len(r.t) == round(r.t_end / 1e-3) + 1


def test_mujoco_divergence_is_reported_with_its_reason_not_raised(tmp_path, monkeypatch) -> None:
    """An absurd gain makes MuJoCo's accelerations blow up: the run ends as 'diverged', says
    why (MuJoCo's own warning), and MuJoCo writes no MUJOCO_LOG.TXT into the working folder."""
    monkeypatch.chdir(tmp_path)
    scenario = parse_scenario(
        {
            "duration": 1.0,
            "initial_state": {"theta": 0.1},
            "reference": {"kind": "setpoint"},
            "controller": {"kind": "lqr", "gain": {"K": [[0, 0, 0, 1e9, 0, 0], [0, 0, 0, 1e9, 0, 0]]}},
        }
    )
    r = simulate(scenario, "mujoco")
    assert r.status == "diverged" and r.t_end < 1.0
    assert r.reason.startswith("MuJoCo:") and "unstable" in r.reason
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("plant, tol", [("analytic", 1e-12), ("mujoco", 0.01)])
def test_floor_path_of_a_coasting_turn_is_a_left_circle_of_radius_v_over_omega(plant: str, tol: float) -> None:
    """Upright (θ = 0, an equilibrium of eq. 5 at any speed and yaw rate), no wheel friction
    (C = 0) and no torque: the robot coasts at v = 0.6 m/s, ψ̇ = 0.8 rad/s on a circle of radius
    v/ψ̇ = 0.75 m, to the left (ψ̇ > 0): p(t) = p0 + (v/ω)(sin(ψ0 + ωt) − sin ψ0, cos ψ0 − cos(ψ0 + ωt))
    with p0 = x0 (cos ψ0, sin ψ0). Analytic: exactly; MuJoCo (whose unstable pitch drifts 0.02 rad
    in the 0.5 s) within 1 cm, where a right turn would be 12 cm off."""
    v, w, psi0, x0 = 0.6, 0.8, 0.3, 0.2
    p = make_plant(plant, Params(C=0.0))
    p.reset(np.array([x0, 0.0, psi0, v, 0.0, w]))
    xy = [p.position_xy()]
    for k in range(500):
        p.advance(np.zeros(2), zero_disturbance, k * 1e-3, 1e-3)
        xy.append(p.position_xy())
    t = np.arange(501) * 1e-3
    start = x0 * np.array([math.cos(psi0), math.sin(psi0)])
    turn = np.stack([np.sin(psi0 + w * t) - math.sin(psi0), math.cos(psi0) - np.cos(psi0 + w * t)], axis=1)
    circle = start + v / w * turn
    np.testing.assert_allclose(np.array(xy), circle, rtol=0, atol=tol)
    assert p.sense()[S.PSI] == pytest.approx(psi0 + w * 0.5, abs=tol)


@pytest.mark.parametrize(
    "plant", ["mujoco", "analytic"]
)
def test_a_step_that_switches_on_at_the_end_of_a_period_does_not_act_in_it(plant: str) -> None:
    """advance(u, d, t0 = 4 ms, 1 ms) with d = (0.1, −0.05) N·m from 5 ms on: over [4, 5) ms d is 0,
    so the state at 5 ms is that of d ≡ 0 (d is right-continuous, [t_on, t_off))."""
    x0 = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    after = {}
    for name, d in (("none", zero_disturbance), ("step", Step((0.1, -0.05), t_on=0.005))):
        p = make_plant(plant, PAPER)
        p.reset(x0)
        p.advance(np.zeros(2), d, 0.004, 0.001)
        after[name] = p.sense()
    np.testing.assert_array_equal(after["step"], after["none"])


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_a_step_that_switches_on_at_the_start_of_a_period_acts_over_all_of_it(plant: str) -> None:
    """d from t0 on is, over [t0, t0 + T_s), the constant d: the same state, bit for bit."""
    x0 = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    after = {}
    for name, d in (("const", lambda t: np.array([0.1, -0.05])), ("step", Step((0.1, -0.05), t_on=0.004))):
        p = make_plant(plant, PAPER)
        p.reset(x0)
        p.advance(np.zeros(2), d, 0.004, 0.001)
        after[name] = p.sense()
    np.testing.assert_array_equal(after["step"], after["const"])
    assert not np.array_equal(after["step"], x0)
