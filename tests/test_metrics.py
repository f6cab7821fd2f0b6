"""summarize() on hand-built logs whose figures are known by hand.

The log is 4 s at T_s = 0.01 s (rows t_k = k/100, k = 0 … 400), with errors chosen so that each
figure of summary.json has a closed-form value: a constant, a step at a known row, an exponential
with a known crossing time, torque ramps of known rate, an observer error that changes at 2 s.
Boundary rows (t = t_end − 1 s, t = 2 s) carry their own values, so that a window one row too
short or too long changes the answer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.output.metrics import estimate_error, estimate_settling_time, max_rate, settling_time, summarize
from twir_mj.scenario.schema import parse_scenario
from twir_mj.sim.loop import SimResult
from twir_mj.model.state import S

TS = 0.01
N = 401  # rows t_0 … t_400
T = np.arange(N) * TS


def scenario():
    return parse_scenario(
        {
            "description": "metrics on known logs",
            "duration": 4.0,
            "control_period": TS,
            "seed": 3,
            "plant": {"perturbation": "case3"},
            "reference": {"kind": "setpoint", "x": 1.0, "psi": 0.5},
            "controller": {"kind": "lqr_dob"},
        },
        "test_metrics",
        default_name="metrics_case",
    )


def result(x=None, x_ref=None, u=None, d_true=None, d_hat=None, t=T, status="completed", reason="") -> SimResult:
    n = len(t)
    zeros6, zeros2 = np.zeros((n, 6)), np.zeros((n, 2))
    return SimResult(
        scenario=scenario(),
        plant="analytic",
        t=t,
        x=zeros6 if x is None else x,
        x_ref=zeros6 if x_ref is None else x_ref,
        dx_ref=zeros6,
        u=zeros2 if u is None else u,
        d_true=zeros2 if d_true is None else d_true,
        d_hat=zeros2 if d_hat is None else d_hat,
        pos_xy=zeros2,
        status=status,
        reason=reason,
        t_end=float(t[-1]),
        wall_time=1.5,
        extras={"compute_per_step_mean_s": 2e-6},
    )


def known_errors() -> tuple[np.ndarray, np.ndarray]:
    """x, x_ref with: e_x = 0.5 e^{−t}; e_θ = 0.02 for t < 1 s, 0.005 after; e_ψ = 0.2 at t = 0,
    0.15 until 2.99 s, 0.101 at t = 3 s (row 300), 0.009 after. Reference (1, 0, 0.5): x = x_ref + e."""
    x_ref = np.zeros((N, 6))
    x_ref[:, S.X], x_ref[:, S.PSI] = 1.0, 0.5
    e = np.zeros((N, 6))
    e[:, S.X] = 0.5 * np.exp(-T)
    e[:, S.THETA] = np.where(np.arange(N) < 100, 0.02, 0.005)
    e[0, S.PSI], e[1:300, S.PSI], e[300, S.PSI], e[301:, S.PSI] = 0.2, 0.15, 0.101, 0.009
    return x_ref + e, x_ref


RMS_PSI = math.sqrt((0.2**2 + 299 * 0.15**2 + 0.101**2 + 100 * 0.009**2) / N)
"""RMS of e_ψ of known_errors(): 401 rows."""


def test_the_rows_are_the_grid() -> None:
    assert T[100] == 1.0 and T[200] == 2.0 and T[300] == 3.0 and T[-1] == 4.0


def test_tracking_errors_rms_max_and_final_second() -> None:
    x, x_ref = known_errors()
    s = summarize(result(x, x_ref))
    ex = [0.5 * math.exp(-k * TS) for k in range(N)]
    # RMS over all 401 rows
    assert s["rms_error"]["x"] == pytest.approx(math.sqrt(sum(v * v for v in ex) / N), rel=1e-9)
    assert s["rms_error"]["theta"] == pytest.approx(math.sqrt((100 * 0.02**2 + 301 * 0.005**2) / N), rel=1e-9)
    assert s["rms_error"]["psi"] == pytest.approx(RMS_PSI, rel=1e-9)
    assert s["max_abs_error"] == pytest.approx({"x": 0.5, "theta": 0.02, "psi": 0.2}, rel=1e-12)
    # final: mean |e| over t ≥ t_end − 1 s = rows 300 … 400 (101 rows, both ends included)
    assert s["final_error"]["x"] == pytest.approx(sum(ex[300:]) / 101, rel=1e-9)
    assert s["final_error"]["theta"] == pytest.approx(0.005, rel=1e-9)
    assert s["final_error"]["psi"] == pytest.approx((0.101 + 100 * 0.009) / 101, rel=1e-9)  # row 300 counts


def test_errors_are_signed_differences_x_minus_reference() -> None:
    """|e| figures do not care about the sign, but they do about which arrays are subtracted:
    x = x_ref everywhere gives zero error, whatever x_ref is."""
    x, x_ref = known_errors()
    s = summarize(result(x_ref.copy(), x_ref))
    assert s["rms_error"] == {"x": 0.0, "theta": 0.0, "psi": 0.0}
    s = summarize(result(2 * x_ref - x, x_ref))  # e → −e
    assert s["rms_error"]["psi"] == pytest.approx(RMS_PSI, rel=1e-9)


def test_settling_times_of_known_errors() -> None:
    """5 % bands: x of 5 % of |e_x(0)| = 0.025: 0.5 e^{−t} ≤ 0.025 from t = ln 20 = 2.9957 s, so
    from the row t = 3.00 s on (t = 2.99 s still reads 0.02526); θ's band is 0.01 rad, left for
    good after row 99 (0.02), so 1.00 s; ψ's is 5 % of |e_ψ(0)| = 0.2 (not of |e_ψ(1)| = 0.15,
    whose band 0.0075 the final 0.009 would never enter), last outside at row 300 (0.101), so 3.01 s."""
    x, x_ref = known_errors()
    assert 0.5 * math.exp(-2.99) > 0.025 > 0.5 * math.exp(-3.0)
    s = summarize(result(x, x_ref))
    assert s["settling_time_5pct"] == pytest.approx({"x": 3.0, "theta": 1.0, "psi": 3.01}, abs=1e-12)


def test_settling_time_none_when_still_outside_at_the_end_and_t0_when_never_outside() -> None:
    x, x_ref = known_errors()
    x[-1, S.THETA] = 0.5  # θ leaves its 0.01 band in the last row
    x[:, S.PSI] = x_ref[:, S.PSI] + 1e-6 * np.cos(T)  # e_ψ(0) = 1e-6: band 5 % of max(|e_ψ(0)|, 1e-3) = 5e-5
    s = summarize(result(x, x_ref))
    assert s["settling_time_5pct"]["theta"] is None
    assert s["settling_time_5pct"]["psi"] == 0.0  # never outside: settled from t_0
    x[200, S.PSI] = x_ref[200, S.PSI] + 1e-4  # outside the 5e-5 band at t = 2 s
    assert summarize(result(x, x_ref))["settling_time_5pct"]["psi"] == pytest.approx(2.01, abs=1e-12)
    # |err| = band is inside: "within the band" includes its edge
    assert settling_time(np.array([0.0, 0.5, 1.0]), np.array([1.0, 0.1, -0.1]), 0.1) == 0.5
    assert settling_time(np.array([0.0, 0.5, 1.0]), np.array([1.0, -0.2, 0.1]), 0.15) == 1.0
    assert settling_time(np.array([0.0, 0.5, 1.0]), np.array([1.0, -0.2, 0.1]), 0.05) is None
    assert settling_time(np.array([0.0, 0.5, 1.0]), np.array([-1.0, 0.2, 0.1]), 0.5) == 0.5


def test_torque_figures() -> None:
    """u_L = t, u_R = −2 t [N·m]: max |u| = 8 N·m at t = 4 s; Δu/T_s = (1, −2) N·m/s in every
    period, so the RMS torque rate over both wheels is √((1 + 4)/2) = √2.5 N·m/s."""
    u = np.stack([T, -2 * T], axis=1)
    s = summarize(result(u=u))
    assert s["max_abs_torque"] == pytest.approx(8.0, rel=1e-12)
    assert s["rms_torque_rate"] == pytest.approx(math.sqrt(2.5), rel=1e-9)


def test_observer_error_counts_rows_from_2_s_on_over_both_wheels() -> None:
    """d̂ − d = 5 for t < 2 s, (1.3, −1.4) at t = 2 s (row 200), (0.3, −0.4) after (200 rows):
    RMS over rows 200 … 400 and both wheels = √((1.3² + 1.4² + 200 (0.3² + 0.4²)) / 402)."""
    d_true = np.stack([np.sin(T), np.cos(T)], axis=1)  # the error is what matters, not d
    err = np.zeros((N, 2))
    err[:200] = 5.0
    err[200] = (1.3, -1.4)
    err[201:] = (0.3, -0.4)
    s = summarize(result(d_true=d_true, d_hat=d_true + err))
    expected = math.sqrt((1.3**2 + 1.4**2 + 200 * (0.3**2 + 0.4**2)) / 402)
    assert s["d_hat_rms_error_after_2s"] == pytest.approx(expected, rel=1e-9)


def test_torque_rate_of_one_and_two_row_logs() -> None:
    """One row: no period, the rate is 0; two rows: one period, Δu/T_s = (0.1, −0.2) N·m/s."""
    assert summarize(result(t=np.zeros(1), status="fell"))["rms_torque_rate"] == 0.0
    u = np.array([[0.0, 0.0], [0.001, -0.002]])
    s = summarize(result(t=np.arange(2) * TS, u=u, status="fell"))
    assert s["rms_torque_rate"] == pytest.approx(math.sqrt((0.1**2 + 0.2**2) / 2), rel=1e-9)


def test_observer_error_series_and_rates() -> None:
    """estimate_error: max over wheels of |d̂ − d| per row; estimate_settling_time: when that stays
    within a band; max_rate: max over columns of |Δv| / period per step."""
    err = np.zeros((N, 2))
    err[:, 0] = np.where(T < 1.5, 0.3, 0.01)
    err[:, 1] = np.where(T < 2.5, -0.05, 0.002)
    d_true = np.stack([np.sin(T), np.cos(T)], axis=1)
    r = result(d_true=d_true, d_hat=d_true + err)
    expected = np.where(T < 1.5, 0.3, np.where(T < 2.5, 0.05, 0.01))
    np.testing.assert_allclose(estimate_error(r), expected, rtol=0, atol=1e-12)
    assert estimate_settling_time(r, 0.1) == pytest.approx(1.5, abs=1e-12)
    assert estimate_settling_time(r, 0.02) == pytest.approx(2.5, abs=1e-12)
    assert estimate_settling_time(r, 0.005) is None
    v = np.array([[0.0, 0.0], [0.01, -0.03], [0.03, -0.04]])  # steps (0.01, −0.03), (0.02, −0.01)
    rate = max_rate(v, TS)
    assert rate.shape == (2,)
    np.testing.assert_allclose(rate, [3.0, 2.0], rtol=1e-12)


def test_traction_figures_from_the_plants_extras_and_the_slip_from_the_log() -> None:
    """No contact figures (the analytic plant): all null. Given (MuJoCo), they are copied, NaN as
    null; odometry_drift = |odometry distance − axle path along the heading| at the end: an
    axle that moved 0.1 m less than the wheels rolled, along ψ = 0.3, drifted 0.1 m."""
    assert summarize(result())["max_traction_ratio"] is None
    assert summarize(result())["odometry_drift"] is None
    x = np.zeros((N, 6))
    x[:, S.X], x[:, S.PSI] = 0.5 * T, 0.3  # rolled 2 m along ψ = 0.3
    r = result(x=x)
    r.pos_xy = (0.5 * T - 0.025 * T)[:, None] * np.array([math.cos(0.3), math.sin(0.3)])  # moved 1.9 m
    r.logs = {"x_true": x}
    r.extras |= {"max_traction_ratio": 0.8, "max_traction_ratio_after_50ms": 0.25, "wheel_lift_time": math.nan}
    s = summarize(r)
    assert (s["max_traction_ratio"], s["max_traction_ratio_after_50ms"], s["wheel_lift_time"]) == (0.8, 0.25, None)
    assert s["odometry_drift"] == pytest.approx(0.1, abs=1e-12)
    # a diverged run (NaN state or position) has no drift figure, nor one without x_true
    x_nan = x.copy()
    x_nan[-1] = np.nan
    r.logs = {"x_true": x_nan}
    assert summarize(r)["odometry_drift"] is None
    r.logs = {"x_true": x}
    r.pos_xy[-1] = np.nan
    assert summarize(r)["odometry_drift"] is None
    r.logs = {}
    assert summarize(r)["odometry_drift"] is None


def test_observer_error_is_null_for_a_run_shorter_than_2_s() -> None:
    t = np.arange(150) * TS  # ends at 1.49 s
    assert summarize(result(t=t, status="fell"))["d_hat_rms_error_after_2s"] is None


def test_non_finite_figures_are_null_and_the_rest_stay() -> None:
    """A diverged run's last row is NaN: its error figures become null (JSON null), not NaN."""
    x, x_ref = known_errors()
    x[-1, S.X] = np.nan
    u = np.zeros((N, 2))
    u[-1, 0] = np.inf
    s = summarize(result(x, x_ref, u=u, status="diverged", reason="the state is not finite"))
    assert s["rms_error"]["x"] is None and s["max_abs_error"]["x"] is None and s["final_error"]["x"] is None
    assert s["rms_error"]["theta"] == pytest.approx(math.sqrt((100 * 0.02**2 + 301 * 0.005**2) / N), rel=1e-9)
    assert s["max_abs_torque"] is None and s["rms_torque_rate"] is None
    assert s["status"] == "diverged" and s["fell"] is False and s["reason"] == "the state is not finite"


def test_identity_fields_of_the_summary() -> None:
    x, x_ref = known_errors()
    s = summarize(result(x, x_ref))
    keys = ("scenario", "description", "plant", "controller", "perturbation", "status", "reason", "fell", "seed")
    assert {k: s[k] for k in keys} == {
        "scenario": "metrics_case",
        "description": "metrics on known logs",
        "reason": "",
        "plant": "analytic",
        "controller": "lqr_dob",
        "perturbation": "case3",
        "status": "completed",
        "fell": False,
        "seed": 3,
    }
    assert s["t_end"] == 4.0 and s["duration"] == 4.0 and s["control_period"] == TS and s["steps"] == 401
    assert s["wall_time_s"] == 1.5 and s["compute_per_step_mean_s"] == 2e-6
