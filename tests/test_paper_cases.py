"""The paper's four cases (§4) on both plants, asserting what the paper claims."""

from __future__ import annotations

import numpy as np
import pytest

from twir_mj.metrics import summarize
from twir_mj.state import S

PLANTS = ["mujoco", "analytic"]
SETPOINT = {S.X: 1.5, S.THETA: 0.0, S.PSI: 0.4}
CONVERGED = {S.X: 0.005, S.THETA: 0.002, S.PSI: 0.005}
"""Final-second mean |error| that counts as converged [m, rad]: 0.3 % of the 1.5 m move."""


def tail(r, seconds: float = 1.0) -> slice:
    return r.t >= r.t[-1] - seconds


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("case", ["paper_case1", "paper_case2", "paper_case3"])
def test_observer_cases_converge_to_the_setpoint(run_case, case: str, plant: str) -> None:
    r = run_case(case, plant)
    assert r.status == "completed" and r.t_end == pytest.approx(20.0)
    last = tail(r)
    for i, target in SETPOINT.items():
        assert np.abs(r.x[last, i] - target).mean() < CONVERGED[i], S(i).name


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("case", ["paper_case2", "paper_case3"])
def test_disturbance_estimate_converges(run_case, case: str, plant: str) -> None:
    """Figs. 2–3: d̂ follows eq. (46). In case 3 the compound disturbance also holds the model
    error, which vanishes at rest (the applied torque then cancels d exactly), so d̂ → d too."""
    r = run_case(case, plant)
    late = r.t > 5.0
    assert np.abs(r.d_hat[late] - r.d_true[late]).max() < 0.02  # N·m, 5 % of the 0.4 amplitude


@pytest.mark.parametrize("plant", PLANTS)
def test_case3_estimate_converges_in_about_two_seconds(run_case, plant: str) -> None:
    """The paper: "about 2 seconds for convergence with a small error". Here the estimate comes
    within 0.05 N·m (12 % of the 0.4 N·m amplitude) of eq. (46) in a few hundred milliseconds and
    within 0.02 N·m (5 %) after about 2.25 s, on both plants."""
    r = run_case("paper_case3", plant)
    err = np.abs(r.d_hat - r.d_true).max(axis=1)

    def settled(band: float) -> float:
        return float(r.t[np.nonzero(err > band)[0][-1] + 1])

    assert settled(0.05) < 0.5
    assert 1.5 < settled(0.02) < 3.0


@pytest.mark.parametrize("plant", PLANTS)
def test_observer_keeps_cases_2_and_3_at_case1_performance(run_case, plant: str) -> None:
    base = summarize(run_case("paper_case1", plant))["rms_error"]
    for case in ("paper_case2", "paper_case3"):
        rms = summarize(run_case(case, plant))["rms_error"]
        for k in ("x", "theta", "psi"):
            assert rms[k] == pytest.approx(base[k], rel=0.2), (case, k)


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("case", ["paper_case2_lqr_only", "paper_case3_lqr_only"])
def test_plain_lqr_oscillates_and_misses_the_heading(run_case, case: str, plant: str) -> None:
    r = run_case(case, plant)
    assert r.status == "completed"
    late = r.t > 10.0
    heading_error = r.x[late, S.PSI] - SETPOINT[S.PSI]
    assert np.abs(heading_error.mean()) > 0.1  # a standing heading offset of eq. (46)'s d_R − d_L
    assert np.ptp(r.x[late, S.X]) > 0.02 and np.ptp(r.x[late, S.THETA]) > 0.005  # keeps oscillating
    with_observer = run_case(case.removesuffix("_lqr_only"), plant)
    assert summarize(r)["rms_error"]["psi"] > 3 * summarize(with_observer)["rms_error"]["psi"]


@pytest.mark.parametrize("plant", PLANTS)
def test_case4_tracking_converges_and_beats_state_feedback(run_case, plant: str) -> None:
    tr = run_case("paper_case4_tracking", plant)
    sf = run_case("paper_case4_state_feedback", plant)
    assert tr.status == sf.status == "completed"
    e = tr.x - tr.x_ref
    last = tail(tr)
    assert np.abs(e[last][:, [S.X, S.THETA, S.PSI, S.DX, S.DTHETA, S.DPSI]]).max() < 0.005
    s_tr, s_sf = summarize(tr), summarize(sf)
    assert s_tr["rms_error"]["x"] < 0.2 * s_sf["rms_error"]["x"]
    assert s_tr["final_error"]["x"] < 0.05 * s_sf["final_error"]["x"]
    # Smooth control: after the first 0.5 s no torque step exceeds 5 mN·m per period.
    late = tr.t > 0.5
    assert np.abs(np.diff(tr.u[late], axis=0)).max() < 5e-3
