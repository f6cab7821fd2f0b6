"""Timing inside a control period, pinned to the row.

The convention (README, "Conventions"; twir_mj.sim.environment, twir_mj.sim.loop): row k of every logged array is
the control instant t_k = k T_s. At t_k the events due (payload, friction change) are applied,
the plant is sensed (x_true, x), the controller reads x_k, updates its observer with the torque
applied over [t_{k−1}, t_k), and returns u_k; the actuator turns u_k into u_applied_k (latency,
limit), which the plant holds over [t_k, t_{k+1}) together with d(t) and the pushes, sampled at
every physics step (MuJoCo, 0.5 ms: t_k, t_k + 0.5 ms) or RK4 stage (analytic). d_true_k and
f_push_k are d(t_k) and the push at t_k (both are on over half-open intervals [t_on, t_off)).

So, by hand, for an input (step torque or push) that switches on at t_on:
- it is logged from the first row k with t_k ≥ t_on;
- on the grid (t_on = t_5), the plant first feels it over [t_5, t_6): x_true departs from the run
  without it at row 6, not 5, and so do d̂ (which sees x_6) and u;
- mid-period (t_on = 4.3 T_s), the plant feels it over [4.3 T_s, t_5): everything departs at row 5.

Each test compares a run with the event against the same run without it: the rows before the
event must be bit-for-bit equal (both plants are deterministic), the row of the event must not.
The expected rows are written out as numbers, not computed with the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.sim.environment import Environment
from twir_mj.model.params import PAPER
from twir_mj.scenario.schema import Scenario, parse_scenario
from twir_mj.sim.loop import SimResult, run_loop, simulate
from twir_mj.model.state import S

TS = 0.001  # [s] the control period of every scenario here
PLANTS = ["mujoco", "analytic"]

# Eq. (45) as printed, typed here (not imported): u = −K x.
K45 = np.array(
    [
        [-0.866, -3.676, -0.707, -1.696, -0.597, -0.489],
        [-0.866, -3.676, 0.707, -1.696, -0.597, 0.489],
    ]
)

def scenario(**changes) -> Scenario:
    """A 12 ms run from a small tilt, LQR (45) + observer, with top-level keys replaced (a dict, so
    a misspelt key is a ScenarioError, never a silently ignored edit)."""
    base = {
        "duration": 0.012,
        "control_period": TS,
        "initial_state": {"theta": 0.05},
        "reference": {"kind": "setpoint"},
        "controller": {"kind": "lqr_dob", "gain": "paper_eq45"},
    }
    return parse_scenario(base | changes, "test_timing")


def first_row_that_differs(a: SimResult, b: SimResult, key: str) -> int | None:
    """The first row where b's logged array `key` is not bit-for-bit a's."""
    A, B = a.arrays()[key], b.arrays()[key]
    assert A.shape == B.shape
    differs = np.nonzero(np.any(A.reshape(len(A), -1) != B.reshape(len(B), -1), axis=1))[0]
    return int(differs[0]) if differs.size else None


def test_the_grid_is_exact() -> None:
    """The instants used below: t_k = k T_s, as doubles (5 T_s is 0.005 exactly, 7.3 T_s > 7 T_s)."""
    assert 5 * TS == 0.005 and 4.3 * TS < 5 * TS and 5.2 * TS > 5 * TS and 0.005 + 0.003 == 8 * TS
    r = simulate(scenario(), "analytic")
    np.testing.assert_array_equal(r.t, [k * TS for k in range(13)])
    assert r.t_end == 0.012


# Input events: logged rows ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "t_on, t_off, rows",
    [(5 * TS, 8 * TS, [5, 6, 7]), (4.3 * TS, 7.3 * TS, [5, 6, 7]), (5.7 * TS, 6.2 * TS, [6])],
    ids=["on-grid", "mid-period", "short"],
)
def test_step_torque_is_logged_on_the_rows_of_its_half_open_interval(t_on: float, t_off: float, rows: list) -> None:
    value = [0.1, -0.05]
    r = simulate(scenario(disturbances=[{"kind": "step", "value": value, "t_on": t_on, "t_off": t_off}]), "analytic")
    expected = np.zeros((13, 2))
    expected[rows] = value
    np.testing.assert_array_equal(r.d_true, expected)
    assert not r.logs["f_push"].any()  # a torque, not a push


@pytest.mark.parametrize(
    "t_on, duration, rows",
    [(5 * TS, 3 * TS, [5, 6, 7]), (4.3 * TS, 3 * TS, [5, 6, 7]), (5.5 * TS, 0.4 * TS, [])],
    ids=["on-grid", "mid-period", "between-instants"],
)
def test_push_is_logged_on_the_rows_of_its_half_open_interval(t_on: float, duration: float, rows: list) -> None:
    force = [5.0, 1.0]
    push = {"kind": "push", "force": force, "t_on": t_on, "duration": duration}
    r = simulate(scenario(disturbances=[push]), "analytic")
    expected = np.zeros((13, 2))
    expected[rows] = force
    np.testing.assert_array_equal(r.logs["f_push"], expected)
    assert not r.d_true.any()  # a push, not an input torque


def test_ramp_torque_is_logged_at_its_closed_form() -> None:
    """d(t_k) = value · min(1, (t_k − t_on)/rise) from the first t_k ≥ t_on, here t_on = 3 T_s,
    rise 4 T_s: rows 3 … 7 are 0, ¼, ½, ¾, 1 of the value."""
    value = np.array([0.2, -0.1])
    ramp = {"kind": "ramp", "value": list(value), "t_on": 3 * TS, "rise_time": 4 * TS}
    r = simulate(scenario(disturbances=[ramp]), "analytic")
    frac = np.array([0, 0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1, 1, 1, 1])
    np.testing.assert_allclose(r.d_true, frac[:, None] * value, rtol=0, atol=1e-15)


# Input events: the plant's response ------------------------------------------------------------
def _event(kind: str, t_on: float, length: float) -> dict:
    if kind == "step":
        return {"kind": "step", "value": [0.1, -0.05], "t_on": t_on, "t_off": t_on + length}
    return {"kind": "push", "force": [5.0, 1.0], "t_on": t_on, "duration": length}


def _response_rows(plant: str, kind: str, t_on: float) -> dict[str, int | None]:
    """First differing row of x_true, x, u, d̂ between a run with the event and one without."""
    base = simulate(scenario(), plant)
    hit = simulate(scenario(disturbances=[_event(kind, t_on, 3 * TS)]), plant)
    return {key: first_row_that_differs(base, hit, key) for key in ("x_true", "x", "u", "d_hat", "u_applied")}


@pytest.mark.parametrize("kind", ["step", "push"])
@pytest.mark.parametrize("plant", PLANTS)
def test_an_input_switched_on_mid_period_acts_within_that_period(plant: str, kind: str) -> None:
    """t_on = 4.3 T_s: the plant feels it over [4.3 T_s, t_5) (MuJoCo's physics step at 4.5 ms,
    the analytic plant's RK4 stages after 4.3 ms), so x_5 departs, and with it u_5 and d̂_5."""
    rows = _response_rows(plant, kind, 4.3 * TS)
    assert rows == {"x_true": 5, "x": 5, "u": 5, "d_hat": 5, "u_applied": 5}


@pytest.mark.parametrize("kind", ["step", "push"])
@pytest.mark.parametrize(
    "plant", ["mujoco", "analytic"]
)
def test_an_input_switched_on_at_a_control_instant_acts_from_that_instant(plant: str, kind: str) -> None:
    """t_on = t_5: nothing of it acts over [t_4, t_5), so x_5 is untouched; x_6 departs."""
    rows = _response_rows(plant, kind, 5 * TS)
    assert rows == {"x_true": 6, "x": 6, "u": 6, "d_hat": 6, "u_applied": 6}


@pytest.mark.parametrize("plant", PLANTS)
def test_an_input_switched_off_at_a_control_instant_acts_until_that_instant(plant: str) -> None:
    """A step over [t_5, t_8) against one over [t_5, t_9): identical up to x_8, x_9 departs."""
    a = simulate(scenario(disturbances=[_event("step", 5 * TS, 3 * TS)]), plant)
    b = simulate(scenario(disturbances=[_event("step", 5 * TS, 4 * TS)]), plant)
    assert first_row_that_differs(a, b, "x_true") == 9


@pytest.mark.parametrize("plant", PLANTS)
def test_observer_estimate_reacts_to_a_step_in_the_row_after_it_acts(plant: str) -> None:
    """d̂_k sees x_k and the torque held over [t_{k−1}, t_k). A step of d = (0.1, −0.05) N·m from
    4.3 T_s acts over 0.7 of [t_4, t_5) and all of [t_5, t_6): so d̂ is unchanged up to row 4,
    rises by a share of d at row 5 (the plant's samples: MuJoCo 1 of 2 physics steps, RK4 ≈ 7/12)
    and by d itself, to O(T_s), at row 6 (eq. 25: here 2 % of d)."""
    d = np.array([0.1, -0.05])
    base = simulate(scenario(), plant)
    hit = simulate(scenario(disturbances=[{"kind": "step", "value": list(d), "t_on": 4.3 * TS}]), plant)
    delta = hit.d_hat - base.d_hat
    np.testing.assert_array_equal(delta[:5], 0.0)
    share = delta[5] / d
    assert np.all((0.25 < share) & (share < 0.75)), share
    np.testing.assert_allclose(delta[6], d, rtol=0.03)
    # and the controller subtracts it in the same row (eq. 31): u_k = −K(x_k − x_d) − d̂_k
    np.testing.assert_allclose(hit.u, -(hit.x - hit.x_ref) @ K45.T - hit.d_hat, rtol=0, atol=1e-12)


# Reference timing ------------------------------------------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
def test_a_speed_ramp_reference_is_logged_at_t_k_and_acted_on_in_the_same_row(plant: str) -> None:
    """A speed profile leaving at t_start = 5 T_s with a = 0.5 m/s²: x_ref_k = (½ a τ², 0, 0, a τ,
    0, 0), ẋ_ref_k = (a τ, 0, 0, a, 0, 0) with τ = t_k − t_start > 0, zero before (row 5 included).
    The tracking law reads the reference of its own row, so u departs from the setpoint run at
    row 6, and the plant, holding u_6 over [t_6, t_7), at row 7."""
    a = 0.5
    ref = {"kind": "speed_profile", "distance": 2.0, "max_speed": 0.5, "max_accel": a, "t_start": 5 * TS}
    base = simulate(scenario(controller={"kind": "tracking_dob"}, initial_state={}), plant)
    ramp = simulate(scenario(controller={"kind": "tracking_dob"}, initial_state={}, reference=ref), plant)
    tau = np.maximum(np.arange(13) * TS - 5 * TS, 0.0)
    on = (tau > 0).astype(float)
    expected_x = np.zeros((13, 6))
    expected_x[:, S.X], expected_x[:, S.DX] = 0.5 * a * tau**2, a * tau
    expected_dx = np.zeros((13, 6))
    expected_dx[:, S.X], expected_dx[:, S.DX] = a * tau, a * on
    np.testing.assert_allclose(ramp.x_ref, expected_x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ramp.dx_ref, expected_dx, rtol=0, atol=1e-15)
    assert first_row_that_differs(base, ramp, "x_ref") == 6
    assert first_row_that_differs(base, ramp, "u") == 6
    assert first_row_that_differs(base, ramp, "x_true") == 7


# The controller's row --------------------------------------------------------------------------
def test_the_command_of_row_k_is_computed_from_the_state_and_reference_of_row_k() -> None:
    """Plain LQR (45): u_k = −K (x_k − x_d(t_k)) in every row, to rounding, on a moving state."""
    sc = scenario(controller={"kind": "lqr"}, duration=0.05, initial_state={"theta": 0.1, "dx": 0.2})
    r = simulate(sc, "analytic")
    np.testing.assert_allclose(r.u, -(r.x - r.x_ref) @ K45.T, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r.d_hat, 0.0)
    # Row 0 by hand: θ = 0.1, ẋ = 0.2 → u = 3.676·0.1 + 1.696·0.2 per wheel.
    np.testing.assert_allclose(r.u[0], [0.7068, 0.7068], rtol=0, atol=1e-12)


# Actuator --------------------------------------------------------------------------------------
def _replay(r: SimResult) -> np.ndarray:
    """x_true re-integrated open loop on a fresh analytic plant from the logged u_applied and the
    scenario's d(t): what the plant must have received if u_applied is what it held."""
    plant = AnalyticPlant(PAPER)
    plant.reset(r.scenario.initial_state.vector())
    d = r.scenario.disturbance()
    out = [plant.sense()]
    for k in range(len(r.t) - 1):
        plant.advance(r.logs["u_applied"][k], d, k * TS, TS)
        out.append(plant.sense())
    return np.array(out)


@pytest.mark.parametrize("latency", [1, 2])
def test_latency_holds_the_command_whole_periods_and_the_plant_and_observer_get_what_is_held(latency: int) -> None:
    """With L periods of latency u_applied_k = u_{k−L} exactly, zeros in the first L rows; the
    plant integrates u_applied (an open-loop replay reproduces x_true bit for bit); the observer
    is told u_applied, so with no disturbance d̂ stays at the model and Euler error (eq. 25: O(T_s)
    times the jump of the held torque, 13 mN·m here) although the command is 0.37 N·m: told the
    command instead, d̂ would be about −u_0 = −0.37 N·m in row 1."""
    r = simulate(
        scenario(controller={"kind": "lqr_dob"}, initial_state={"theta": 0.1}, actuator={"latency_periods": latency}),
        "analytic",
    )
    u, ua = r.u, r.logs["u_applied"]
    np.testing.assert_array_equal(ua[:latency], 0.0)
    np.testing.assert_array_equal(ua[latency:], u[:-latency])
    np.testing.assert_allclose(u[0], [0.3676, 0.3676], rtol=0, atol=1e-12)  # 3.676 · 0.1, eq. (45)
    np.testing.assert_array_equal(_replay(r), r.logs["x_true"])
    assert np.abs(r.d_hat).max() < 0.03


def test_torque_limit_clips_what_the_plant_holds_not_what_is_logged_as_commanded() -> None:
    """Limit 0.2 N·m, command 0.3676 N·m at t_0 (3.676 · 0.1): u keeps the command, u_applied is
    the clipped torque, the plant holds u_applied, and the observer, told u_applied, does not
    mistake the clipped share for a disturbance: in rows 1 and 2, right after the periods clipped
    by 0.168 and 0.067 N·m, |d̂| stays at the Euler error of eq. (25) (7 mN·m here) below 20 mN·m;
    told the command, d̂ would be short by the clipped share."""
    r = simulate(scenario(initial_state={"theta": 0.1}, actuator={"torque_limit": 0.2}), "analytic")
    u, ua = r.u, r.logs["u_applied"]
    np.testing.assert_allclose(u[0], [0.3676, 0.3676], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ua[0], [0.2, 0.2])
    np.testing.assert_array_equal(ua, np.clip(u, -0.2, 0.2))
    saturated = np.abs(u[:, 0]) > 0.2
    assert saturated[:2].all()  # rows 0 and 1 (0.3676, 0.267 N·m) are clipped
    np.testing.assert_array_equal(_replay(r), r.logs["x_true"])
    assert np.abs(r.d_hat[1:3]).max() < 0.02  # the rows right after the clipped periods


# Timed events ----------------------------------------------------------------------------------
@pytest.mark.parametrize("t_event, row", [(4.3 * TS, 6), (5 * TS, 6), (5.2 * TS, 7)], ids=["4.3Ts", "5Ts", "5.2Ts"])
@pytest.mark.parametrize("plant", PLANTS)
def test_payload_acts_from_the_first_control_instant_at_or_after_its_time(plant: str, t_event: float, row: int) -> None:
    """Applied at the first t_k ≥ t (t_5 for 4.3 T_s and 5 T_s, t_6 for 5.2 T_s), before sensing
    x_k (which a mass change cannot alter), so the first period with the payload is [t_k, t_{k+1})
    and x_true departs at row k + 1."""
    payload = {"t": t_event, "mass": 0.3, "height": 0.15}
    base = simulate(scenario(initial_state={"theta": 0.1}), plant)
    loaded = simulate(scenario(initial_state={"theta": 0.1}, environment={"payload": payload}), plant)
    assert first_row_that_differs(base, loaded, "x_true") == row


def test_payload_leaves_the_plant_with_the_summed_body() -> None:
    """0.3 kg at 0.15 m on the paper's body (0.765 kg, CoM 0.1 m): 1.065 kg, CoM 0.0766/1.065 m."""
    env = Environment(scenario(environment={"payload": {"t": 5 * TS, "mass": 0.3, "height": 0.15}}), "analytic")
    controller = env.scenario.controller.build(TS)
    run_loop(env, controller)
    assert env.plant.params.M == pytest.approx(1.065, abs=1e-12)
    assert env.plant.params.l == pytest.approx((0.765 * 0.1 + 0.3 * 0.15) / 1.065, abs=1e-12)


def test_friction_change_acts_from_the_first_control_instant_at_or_after_its_time() -> None:
    """MuJoCo, from θ = 0.3 rad (the paper's start, whose traction demand needs μ ≈ 8): ice
    (μ = 0.05) at t_5 makes the wheels slip over [t_5, t_6), so x_true departs at row 6."""
    ice = {"friction_change": {"t": 5 * TS, "friction": 0.05}}
    base = simulate(scenario(initial_state={"theta": 0.3}), "mujoco")
    slip = simulate(scenario(initial_state={"theta": 0.3}, environment=ice), "mujoco")
    assert first_row_that_differs(base, slip, "x_true") == 6
    env = Environment(scenario(initial_state={"theta": 0.3}, environment=ice), "mujoco")
    run_loop(env, env.scenario.controller.build(TS))
    floor = env.plant.model.geom("floor").id
    assert env.plant.model.geom_friction[floor, 0] == 0.05


# Sensing and position ---------------------------------------------------------------------------
@pytest.mark.parametrize("plant", PLANTS)
def test_row_0_is_the_initial_state_and_the_position_follows_the_odometry(plant: str) -> None:
    """x_0 is the scenario's initial state and pos_xy_0 = x_0 (cos ψ_0, sin ψ_0); on a straight run
    along ψ = 0.6 rad the axle moves along (cos 0.6, sin 0.6); on the analytic plant pos_xy_k is
    x_k (cos 0.6, sin 0.6) to rounding in every row (the same integral), so a row shift of either
    (0.4 mm at 0.4 m/s) shows."""
    x0 = {"x": 0.2, "theta": 0.05, "psi": 0.6, "dx": 0.4}
    r = simulate(scenario(initial_state=x0, reference={"kind": "setpoint", "x": 0.2, "psi": 0.6}, duration=0.05), plant)
    heading = np.array([math.cos(0.6), math.sin(0.6)])
    np.testing.assert_allclose(r.x[0], [0.2, 0.05, 0.6, 0.4, 0.0, 0.0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.pos_xy[0], 0.2 * heading, rtol=0, atol=1e-9)
    moved = r.pos_xy[-1] - r.pos_xy[0]
    assert np.linalg.norm(moved) > 0.01  # 0.4 m/s for 50 ms
    assert abs(math.atan2(moved[1], moved[0]) - 0.6) < 1e-3
    if plant == "analytic":
        np.testing.assert_allclose(r.pos_xy, r.x[:, S.X][:, None] * heading, rtol=0, atol=1e-12)


def test_sensor_bias_is_on_every_row_from_row_0() -> None:
    r = simulate(scenario(sensor={"bias": {"theta": 0.002, "dx": -0.01}}), "analytic")
    bias = np.zeros(6)
    bias[S.THETA], bias[S.DX] = 0.002, -0.01
    np.testing.assert_allclose(r.x - r.logs["x_true"], np.tile(bias, (13, 1)), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r.logs["x_true"][0], [0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
