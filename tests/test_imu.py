"""sensor.model imu (docs/realistic.md, "Sensors"): the robot's own IMU, encoders and firmware
filters on the MuJoCo plant — opt-in, MuJoCo only, reading the state at rest, following case 3's
start, quantised encoders, zero wheel speed while the body rocks on still wheels, the gyro bias
calibrated at rest, and no effect on the physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import SCENARIOS
from twir_mj.controllers.registry import build_controller
from twir_mj.sim.environment import Environment
from twir_mj.model.params import PAPER
from twir_mj.scenario.schema import load_scenario, shortened, with_changes
from twir_mj.sim.loop import run_loop
from twir_mj.model.state import S

REALISTIC = SCENARIOS / "realistic"
CASES = ("case1", "case2", "case3", "case4_tracking")


def realistic(name: str, duration: float | None = None, **changes):
    sc = load_scenario(REALISTIC / f"{name}.yaml")
    if changes:
        sc = with_changes(sc, **changes)
    return shortened(sc, duration) if duration is not None else sc


# --- sensor.model: imu -------------------------------------------------------------------------

EXACT_IMU = {"gyro_noise_std": 0.0, "gyro_bias": [0.0, 0.0, 0.0], "accel_noise_std": 0.0, "encoder_counts": 10**9}


def _estimate_errors(sc) -> tuple[str, np.ndarray]:
    env = Environment(sc, "mujoco")
    c = build_controller(sc.controller, sc.control_period)
    log, last, status, _ = run_loop(env, c)
    return status, np.abs(log.x[: last + 1] - log.x_true[: last + 1])


def test_imu_is_opt_in_and_mujoco_only() -> None:
    from twir_mj.errors import ScenarioError

    for name in CASES:  # the paper's idealisation keeps the exact state; the realistic set senses
        paper = "paper_case4_tracking" if name == "case4_tracking" else f"paper_{name}"
        assert load_scenario(SCENARIOS / f"{paper}.yaml").sensor.model == "ideal"
        assert realistic(name).sensor.model == "imu"
    with pytest.raises(ScenarioError, match="sensor.model"):
        Environment(realistic("case1", 0.1, sensor={"model": "imu"}), "analytic")
    with pytest.raises(ScenarioError, match="sensor.imu.encoder_counts"):
        realistic("case1", sensor={"model": "imu", "imu": {"encoder_counts": 0}})


def test_imu_at_rest_reads_the_state() -> None:
    sc = realistic("case1", 0.3, initial_state={"theta": 0.0}, reference={"kind": "setpoint"}, disturbances=[])
    status, err = _estimate_errors(with_changes(sc, sensor={"model": "imu", "imu": EXACT_IMU}))
    assert status == "completed"
    assert np.max(err[:, S.THETA]) < 2e-3 and np.max(err[:, S.X]) < 1e-4 and np.max(err[:, S.PSI]) < 1e-4


def test_imu_estimate_follows_the_start_of_case3() -> None:
    """The first second of realistic case 3 (0.3 rad start, the hardest second for the filter: the
    axle accelerates at up to 14 m/s²): pitch within 12 mrad RMS (measured 9.0 mrad, with and
    without the sensors' errors: the filter's own lag dominates); it still completes."""
    for imu, tol in ((EXACT_IMU, 0.012), ({}, 0.012)):
        status, err = _estimate_errors(realistic("case3", 1.0, sensor={"model": "imu", "imu": imu}))
        assert status == "completed"
        assert float(np.sqrt(np.mean(err[:, S.THETA] ** 2))) < tol, imu


def test_encoders_are_quantised() -> None:
    from twir_mj.sim.conditions import ImuConfig, ImuSensor

    imu = ImuSensor(ImuConfig(gyro_noise_std=0.0, gyro_bias=(0.0, 0.0, 0.0), accel_noise_std=0.0, encoder_counts=100, speed_window=2), r=0.05, d=0.3, period=0.001)
    imu.reset(np.random.default_rng(0), np.zeros(6))
    g = np.array([0.0, 0.0, 9.81])
    q = 2 * math.pi / 100
    x0 = imu.measure(g, np.zeros(3), np.array([0.5 * q, 0.5 * q]))
    x1 = imu.measure(g, np.zeros(3), np.array([1.5 * q, 1.5 * q]))
    assert x0[S.X] == 0.0 and x1[S.X] == pytest.approx(0.05 * q)
    assert x1[S.DX] == pytest.approx(0.05 * q / 0.002)  # one count over the two-period window


def _exact_imu(**changes):
    from twir_mj.sim.conditions import ImuConfig, ImuSensor

    cfg = ImuConfig(**({"gyro_noise_std": 0.0, "gyro_bias": (0.0, 0.0, 0.0), "accel_noise_std": 0.0, "encoder_counts": 10**9} | changes))
    imu = ImuSensor(cfg, r=0.05, d=0.3, period=0.001)
    imu.reset(np.random.default_rng(0), np.zeros(6))
    return imu


def test_wheel_speed_is_zero_while_the_body_rocks_on_still_wheels() -> None:
    """Wheels still on the floor, body pitching θ(t) = A sin Ωt (A = 0.01 rad, Ω = 100 rad/s): the
    encoders (on the body) read φ = −θ, the gyro θ̇ = A Ω cos Ωt, and the axle does not move. Both
    terms of ẋ̂ = r (Δφ̄/(W T) + Δθ/(W T)) span the same W periods, so they cancel up to the
    trapezoid rule's error, A Ω (Ω T)² / 12 ≈ 8e-4 rad/s; the current θ̇ beside a W/2-period-old
    Δφ̄ would leave r A Ω · Ω W T / 2 ≈ 25 mm/s."""
    A, Om, T = 0.01, 100.0, 0.001
    imu = _exact_imu(speed_window=10)
    g = np.array([0.0, 0.0, 9.81])
    worst = 0.0
    for k in range(200):
        th = A * math.sin(Om * k * T)
        x = imu.measure(g, np.array([0.0, A * Om * math.cos(Om * k * T), 0.0]), np.array([-th, -th]))
        if k >= 10:
            worst = max(worst, abs(x[S.DX]))
    assert worst < 0.05 * A * Om * (Om * T) ** 2 / 12 * 1.5  # r × the trapezoid bound, 50 % margin
    assert worst > 0.0  # the bound is tight enough to mean something: the error is not exactly 0


def test_gyro_bias_is_calibrated_at_rest() -> None:
    """The firmware averages n = calibration time / T gyro readings at rest: without noise it
    removes the bias exactly; with noise σ what is left has standard deviation σ/√n; without a
    calibration the whole bias reads as a rate."""
    bias = (0.002, -0.003, 0.004)
    g = np.array([0.0, 0.0, 9.81])
    rest = (g, np.zeros(3), np.zeros(2))
    x = _exact_imu(gyro_bias=bias, gyro_calibration_time=1.0).measure(*rest)
    assert x[S.DTHETA] == 0.0 and x[S.DPSI] == 0.0
    x = _exact_imu(gyro_bias=bias, gyro_calibration_time=0.0).measure(*rest)
    assert x[S.DTHETA] == bias[1] and x[S.DPSI] == pytest.approx(bias[2] * math.cos(0.0))
    from twir_mj.sim.conditions import ImuConfig, ImuSensor

    sigma, cal = 0.01, 0.25  # n = 250: σ/√n = 6.3e-4 rad/s
    imu = ImuSensor(ImuConfig(gyro_noise_std=sigma, gyro_bias=bias, gyro_calibration_time=cal), r=0.05, d=0.3, period=0.001)
    left = []
    for seed in range(400):
        imu.reset(np.random.default_rng(seed), np.zeros(6))
        left.append(imu.bias_estimate - np.array(bias))
    sd = float(np.std(np.array(left)))
    assert sd == pytest.approx(sigma / math.sqrt(250), rel=0.1)  # 1200 draws: ±4 % (2σ of an SD)


def test_imu_measurement_leaves_the_physics_alone() -> None:
    from twir_mj.plants.mujoco_plant import MujocoPlant
    from twir_mj.plants.api import zero_disturbance

    x0 = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    states = []
    for imu in (False, True):
        plant = MujocoPlant(PAPER, friction=0.8)
        if imu:
            plant.enable_imu()
        plant.reset(x0)
        for k in range(50):
            plant.advance(np.array([0.05, -0.02]) * math.sin(0.1 * k), zero_disturbance, k * 1e-3, 1e-3)
        states.append(np.concatenate([plant.data.qpos, plant.data.qvel]))
    np.testing.assert_array_equal(states[0], states[1])
