"""The scenario library: each condition does what its physics says, on both plants."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.model.params import PAPER
from twir_mj.plants import AnalyticPlant, ConditionError, MujocoPlant, payload_params
from twir_mj.signals.references import FigureEight, RoundedSquare, SpeedProfile
from twir_mj.scenario.schema import load_scenario, parse_scenario
from twir_mj.sim.loop import simulate
from twir_mj.model.state import NX, S

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
LIBRARY = (
    "slope",
    "step_torque",
    "ramp_torque",
    "push",
    "sensor_noise",
    "saturation_case3",
    "latency",
    "payload",
    "low_friction",
    "figure_eight",
    "rounded_square",
    "speed_profile",
    "baselines_case2",
)


def short(name: str, duration: float | None = None, **changes) -> object:
    """scenarios/<name>.yaml with top-level keys replaced as a dict (validated: a misspelt key is a
    ScenarioError, and the edit cannot silently miss as a text replacement can)."""
    data = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text()) | changes
    if duration is not None:
        assert duration <= data["duration"], "short() shortens"
        data["duration"] = duration
    scenario = parse_scenario(data, name, default_name=name)
    assert duration is None or scenario.duration == duration
    return scenario


@pytest.mark.parametrize("name", LIBRARY)
def test_library_file_loads_and_says_what_it_tests(name: str) -> None:
    path = SCENARIOS / f"{name}.yaml"
    assert path.read_text().startswith("# ")
    assert load_scenario(path).description


# Slope ---------------------------------------------------------------------------------------
SLOPE = 0.05  # [rad]


@pytest.fixture(scope="module")
def slope_runs() -> dict:
    return {
        (kind, plant): simulate(short("slope", controller={"kind": kind}), plant)
        for kind in ("lqr", "lqr_dob")
        for plant in ("mujoco", "analytic")
    }


def test_slope_lean_matches_static_balance_on_both_plants(slope_runs: dict) -> None:
    p = PAPER
    # Static balance on the incline: wheels hold r(M+2m) g sinα, the body leans until its gravity
    # torque M g cosα l sinθ carries that reaction plus the along-slope pull on the body.
    theta_ss = math.asin(math.tan(SLOPE) * (p.r * (p.M + 2 * p.m) + p.M * p.l) / (p.M * p.l))
    for key, r in slope_runs.items():
        assert r.status == "completed", key
        assert r.x[-1, S.THETA] == pytest.approx(theta_ss, abs=1e-3), key  # still settling: 6 s
    # The two plants (tilted gravity vs. generalized forces) agree to contact softness.
    th_mj, th_an = slope_runs["lqr_dob", "mujoco"].x[:, S.THETA], slope_runs["lqr_dob", "analytic"].x[:, S.THETA]
    assert np.max(np.abs(th_mj - th_an)) < 1e-3


def test_slope_is_almost_unmatched_so_the_observer_leaves_the_offset(slope_runs: dict) -> None:
    lqr, dob = slope_runs["lqr", "mujoco"], slope_runs["lqr_dob", "mujoco"]
    assert lqr.x[-1, S.X] < -0.2  # pushed downhill
    # The generalized force of the slope ((M+2m), Ml)·a_t is far from the input direction (1/r, −1):
    # its projection on B is ~1e-4 N·m, so d̂ is tiny and the offset is plain LQR's.
    assert np.max(np.abs(dob.d_hat[-1])) < 1e-3
    assert dob.x[-1, S.X] == pytest.approx(lqr.x[-1, S.X], abs=5e-3)


# Matched input torques --------------------------------------------------------------------------
def test_observer_cancels_a_step_torque_that_offsets_plain_lqr() -> None:
    dob = simulate(short("step_torque"), "mujoco")
    lqr = simulate(short("step_torque", controller={"kind": "lqr"}), "mujoco")
    assert dob.status == lqr.status == "completed"
    assert abs(dob.x[-1, S.X]) < 1e-3
    assert abs(lqr.x[-1, S.X]) > 20 * abs(dob.x[-1, S.X])
    # d̂ converges to the true torque, to O(T_s) (eq. 25)
    assert np.allclose(dob.d_hat[-1], dob.d_true[-1], atol=5e-3)


def test_ramp_torque_is_logged_and_tracked() -> None:
    r = simulate(short("ramp_torque"), "analytic")
    t = r.t
    assert np.allclose(r.d_true[t < 1.0], 0.0)
    mid = np.argmin(np.abs(t - 2.0))
    assert np.allclose(r.d_true[mid], [0.1, -0.05], atol=1e-9)
    assert np.allclose(r.d_true[-1], [0.2, -0.1])
    assert np.max(np.abs(r.d_hat[t > 3.5] - r.d_true[t > 3.5])) < 0.01


# Push ---------------------------------------------------------------------------------------
def test_push_is_logged_and_both_plants_agree_on_the_response() -> None:
    runs = {p: simulate(short("push", duration=2.5), p) for p in ("mujoco", "analytic")}
    for plant, r in runs.items():
        assert r.status == "completed", plant
        on = (r.t >= 1.0) & (r.t < 1.05)
        assert np.allclose(r.logs["f_push"][on], [20.0, 0.0]) and np.allclose(r.logs["f_push"][~on], 0.0)
        assert r.d_true.max() == 0.0  # a push is a force, not an input torque
    peak = {p: np.max(np.abs(r.x[:, S.THETA])) for p, r in runs.items()}
    assert peak["mujoco"] > 0.05  # the shove tips the body visibly …
    assert peak["mujoco"] == pytest.approx(peak["analytic"], rel=0.1)  # … and the models agree
    assert abs(runs["mujoco"].x[-1, S.THETA]) < 0.05  # … and it recovers


# Sensor noise ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def noise_runs() -> dict:
    out = {}
    for Ts in (0.0005, 0.001, 0.002):
        for kind in ("lqr", "lqr_dob"):
            sc = short("sensor_noise", duration=2.0, control_period=Ts, controller={"kind": kind})
            out[Ts, kind] = simulate(sc, "analytic")
    return out


def test_observer_noise_grows_as_one_over_the_control_period(noise_runs: dict) -> None:
    std = {Ts: np.std(noise_runs[Ts, "lqr_dob"].d_hat[noise_runs[Ts, "lqr_dob"].t > 0.5]) for Ts in (0.0005, 0.001, 0.002)}
    # d̂ = (B_dᵀB_d)⁻¹B_dᵀ(x_k − z_k) with B_d = T_s B: white rate noise divided by T_s.
    assert std[0.0005] / std[0.001] == pytest.approx(2.0, rel=0.15)
    assert std[0.001] / std[0.002] == pytest.approx(2.0, rel=0.15)
    # and it reaches the wheels: at T_s = 0.5 ms the observer law's torque is far noisier than LQR's
    u_std = {k: np.std(noise_runs[0.0005, k].u[noise_runs[0.0005, k].t > 0.5]) for k in ("lqr", "lqr_dob")}
    assert u_std["lqr_dob"] > 2 * u_std["lqr"]


def test_sensor_errors_are_logged_and_deterministic_per_seed() -> None:
    a = simulate(short("sensor_noise", duration=0.3), "analytic")
    b = simulate(short("sensor_noise", duration=0.3), "analytic")
    c = simulate(short("sensor_noise", duration=0.3, seed=8), "analytic")
    for key, arr in a.arrays().items():
        assert np.array_equal(arr, b.arrays()[key]), key
    assert not np.array_equal(a.x, c.x)
    err = a.x - a.logs["x_true"]
    assert np.mean(err[:, S.THETA]) == pytest.approx(0.002, abs=1e-12)  # the bias, no noise on θ
    assert np.std(err[:, S.DTHETA]) == pytest.approx(0.01, rel=0.15)
    assert np.all(err[:, S.PSI] == 0.0)


# Actuator --------------------------------------------------------------------------------------
def test_saturation_below_the_needed_torque_makes_case3_fall_and_says_so() -> None:
    fell = simulate(short("saturation_case3"), "mujoco")
    assert fell.status == "fell" and fell.fell
    assert np.max(np.abs(fell.logs["u_applied"])) <= 0.5
    held = simulate(short("saturation_case3", actuator={"torque_limit": 1.0}), "mujoco")
    assert held.status == "completed"
    assert np.max(np.abs(held.u)) > 1.0  # the command did exceed the limit: it saturated


def test_observer_integrates_the_applied_not_the_commanded_torque() -> None:
    """A 0.1 N·m step at 1 s with a ±0.12 N·m limit: the command exceeds the limit in the three
    periods after the step is seen (rows 1001–1003, clipped by 36, 25 and 12 mN·m). In the rows
    right after them, d̂ must already be the true torque to the observer's O(T_s) error (< 5 mN·m,
    measured 0.5 mN·m): integrating the command instead of the applied torque, it would be off
    by the clipped share. (After the saturation ends both would converge: checking only the end
    cannot tell them apart.)"""
    r = simulate(short("step_torque", duration=1.5, actuator={"torque_limit": 0.12}), "analytic")
    assert r.status == "completed"
    u, ua = r.u, r.logs["u_applied"]
    np.testing.assert_array_equal(ua, np.clip(u, -0.12, 0.12))
    saturated = np.nonzero(np.any(np.abs(u) > 0.12, axis=1))[0]
    np.testing.assert_array_equal(saturated, [1001, 1002, 1003])
    share = np.abs(u - ua).max(axis=1)
    assert share[1001] > 0.03 and share[1002] > 0.02 and share[1003] > 0.01
    err = np.abs(r.d_hat - r.d_true).max(axis=1)
    assert err[saturated + 1].max() < 5e-3
    assert err[-1] < 5e-3


def test_latency_beyond_the_fast_pole_destabilises_the_loop() -> None:
    # Eq. (45)'s fastest closed-loop pole is −625 s⁻¹ (1.6 ms): 2 periods are harmless, 3 are not.
    two = simulate(short("latency", duration=1.0, actuator={"latency_periods": 2}), "analytic")
    assert two.status == "completed" and np.max(np.abs(two.u)) < 0.5
    dob = simulate(short("latency", duration=1.0), "analytic")
    lqr = simulate(short("latency", duration=1.0, controller={"kind": "lqr"}), "analytic")
    assert dob.status == "fell"
    assert np.max(np.abs(lqr.u)) > 50.0  # unstable oscillation, not a balanced robot
    u, ua = lqr.u, lqr.logs["u_applied"]
    assert np.array_equal(ua[3:], u[:-3]) and np.all(ua[:3] == 0.0)


# Environment -------------------------------------------------------------------------------------
def test_payload_changes_the_body_on_both_plants() -> None:
    """0.3 kg at 0.15 m on the paper's body (0.765 kg, CoM 0.1 m above the axle): M = 1.065 kg,
    l = (0.765·0.1 + 0.3·0.15)/1.065 = 0.11408 m, I2 = M l²/2 (§4's I2 = M l²/2)."""
    M, l = 1.065, (0.765 * 0.1 + 0.3 * 0.15) / 1.065
    p = payload_params(PAPER, 0.3, 0.15)
    assert p.M == pytest.approx(M, abs=1e-12) and p.l == pytest.approx(l, abs=1e-12)
    assert p.I2 == pytest.approx(M * l * l / 2, abs=1e-12) and p.m == PAPER.m and p.r == PAPER.r
    mj = MujocoPlant(PAPER)
    mj.add_payload(0.3, 0.15)
    chassis = mj.model.body("chassis").id
    assert mj.model.body_mass[chassis] == pytest.approx(M, abs=1e-12)
    assert mj.model.body_ipos[chassis][2] == pytest.approx(l, abs=1e-12)
    assert mj.model.body_inertia[chassis][1] == pytest.approx(M * l * l / 2, abs=1e-12)
    an = AnalyticPlant(PAPER)
    an.add_payload(0.3, 0.15)
    assert (an.params.M, an.params.l) == pytest.approx((M, l), abs=1e-12)
    runs = {plant: simulate(short("payload", duration=3.0), plant) for plant in ("mujoco", "analytic")}
    assert all(r.status == "completed" for r in runs.values())
    assert abs(runs["mujoco"].x[-1, S.X] - 1.0) < 0.2  # on its way to x = 1 m
    assert np.max(np.abs(runs["mujoco"].x[:, S.THETA] - runs["analytic"].x[:, S.THETA])) < 1e-3


def _odometry_slip(r) -> float:
    """Largest |odometry x − axle path length| [m]: wheel slip shows here."""
    path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(r.pos_xy, axis=0), axis=1))])
    return float(np.max(np.abs(r.x[:, S.X] - path)))


def test_friction_change_acts_at_run_time_and_only_on_mujoco() -> None:
    with pytest.raises(ConditionError, match="mujoco"):
        AnalyticPlant(PAPER).set_friction(0.3)
    from twir_mj.cli import EXIT_BAD_INPUT, main

    argv = ["run", str(SCENARIOS / "low_friction.yaml"), "--out", "/nonexistent/never-written", "--plant", "analytic"]
    assert main(argv) == EXIT_BAD_INPUT  # bad combination of input: one line, nothing written
    ice = simulate(short("low_friction", duration=1.5), "mujoco")
    assert ice.status == "fell" and _odometry_slip(ice) > 1.0
    # The large traction the paper's law demands is only needed at the start: μ = 0.3 from 0.5 s
    # leaves the run as it was with μ = 20 (no contact reaches its friction cone).
    dry = simulate(short("low_friction", duration=1.5, environment={}), "mujoco")
    mild = simulate(short("low_friction", duration=1.5, environment={"friction_change": {"t": 0.5, "friction": 0.3}}), "mujoco")
    assert dry.status == mild.status == "completed"
    assert np.max(np.abs(mild.x - dry.x)) < 1e-9
    assert _odometry_slip(dry) < 0.005


# References -------------------------------------------------------------------------------------
REFS = [FigureEight(), RoundedSquare(), SpeedProfile(t_start=0.5)]


@pytest.mark.parametrize("ref", REFS, ids=lambda r: type(r).__name__)
def test_reference_is_kinematically_consistent(ref) -> None:
    h = 1e-6
    for t in np.linspace(0.05, 9.9, 37):
        s = ref(t)
        assert np.array_equal(s.dx[:3], s.x[3:6])
        assert s.x[S.THETA] == 0.0 and s.dx[S.THETA] == 0.0
        # central differences; the sample times stay > h away from the piecewise references' switches
        fd = (ref(t + h).x - ref(t - h).x) / (2 * h)
        assert np.allclose(fd, s.dx, atol=1e-4), t


def _path(ref, T: float, dt: float = 1e-3) -> np.ndarray:
    t = np.arange(0.0, T, dt)
    x = np.array([ref(ti).x for ti in t])
    v = np.stack([x[:, S.DX] * np.cos(x[:, S.PSI]), x[:, S.DX] * np.sin(x[:, S.PSI])], axis=1)
    return np.cumsum(v, axis=0) * dt


def test_figure_eight_and_rounded_square_close_and_speed_profile_respects_its_limits() -> None:
    assert np.linalg.norm(_path(FigureEight(), 20.0)[-1]) < 2e-3  # J0(c) = 0: closes
    lap = (4 * 1.0 + 2 * math.pi * 0.3) / 0.5  # default square: sides 1 m, corners 0.3 m, 0.5 m/s
    assert np.linalg.norm(_path(RoundedSquare(), lap)[-1]) < 2e-3  # (geometry: tests/test_references.py)
    sp = SpeedProfile(distance=2.0, max_speed=0.5, max_accel=0.5)
    t = np.arange(0.0, 8.0, 1e-3)
    samples = [sp(ti) for ti in t]
    v = np.array([s.x[S.DX] for s in samples])
    a = np.array([s.dx[S.DX] for s in samples])
    assert v.max() == pytest.approx(0.5) and np.abs(a).max() == pytest.approx(0.5)
    assert samples[-1].x[S.X] == pytest.approx(2.0) and v[-1] == 0.0
    assert sp.duration == pytest.approx(5.0)


def test_trajectory_scenarios_are_tracked_on_mujoco() -> None:
    for name, dur, tol in (("figure_eight", 5.0, 0.01), ("rounded_square", 5.0, 0.02), ("speed_profile", 3.0, 0.1)):
        r = simulate(short(name, duration=dur), "mujoco")
        e = r.x - r.x_ref
        assert r.status == "completed", name
        assert np.sqrt(np.mean(e[:, S.X] ** 2)) < tol, name
        assert np.sqrt(np.mean(e[:, S.PSI] ** 2)) < tol, name


def test_unknown_condition_keys_are_rejected() -> None:
    from twir_mj.scenario.schema import ScenarioError

    base = {"duration": 1.0, "reference": {"kind": "setpoint"}, "controller": {"kind": "lqr"}}
    with pytest.raises(ScenarioError, match="environment.slope.angel"):
        parse_scenario(base | {"environment": {"slope": {"angle": 0.1, "angel": 0.1}}})
    with pytest.raises(ScenarioError, match="sensor.noise_std.theta"):
        parse_scenario(base | {"sensor": {"noise_std": {"theta": -1.0}}})
    with pytest.raises(ScenarioError, match="actuator.latency_periods"):
        parse_scenario(base | {"actuator": {"latency_periods": 0.5}})
    assert NX == 6
