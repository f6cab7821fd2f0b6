"""The analytic plant integrates eq. (5) accurately; both plants report falls and divergence."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from twir_mj.disturbances import PAPER_EQ46
from twir_mj.model import dynamics
from twir_mj.params import PAPER
from twir_mj.plants import AnalyticPlant
from twir_mj.scenario import parse_scenario
from twir_mj.sim import simulate
from twir_mj.state import S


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
