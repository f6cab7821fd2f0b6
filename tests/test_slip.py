"""Slip that is slip: each wheel's sliding on the floor from MuJoCo's contact (issue 20, point 2).

The sliding speed (`plants.sensing.wheel_contacts`, the third column of
`MujocoPlant.contact_forces`) is the speed of the wheel's material point at the contact point,
v_g + ω × (p_c − p_g), in the floor plane; `TractionLog` integrates it into slip_distance and
counts slip_time above `CREEP_SPEED`. Expected values:
- closed forms on states set by hand: a locked wheel dragged at v slides at v; a wheel spinning
  at ω over an axle at rest slides at ω (r − δ/2) (δ: the soft contact's penetration; MuJoCo's
  contact point lies δ/2 inside the wheel); rolling as `embed_state` places it (ω = v/r) slides at
  v δ/(2r); a wheel in the air has no contact and does not slide;
- the once-per-period sample against the sum over every physics step;
- whole runs: ~0 where nothing can slide (μ = 20, circles and other paths: at most the creep),
  large where a launch asks more than μ = 0.2 gives.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from twir_mj.model.params import PAPER
from twir_mj.model.state import NX, S
from twir_mj.output.metrics import summarize
from twir_mj.plants.api import CONTACT_SLIDING, zero_disturbance
from twir_mj.plants.mjcf import NAMES, build_model
from twir_mj.plants.mujoco_plant import MujocoPlant, rest_height
from twir_mj.plants.sensing import SensorLayout, embed_state, wheel_contacts
from twir_mj.scenario.schema import load_scenario
from twir_mj.sim.conditions import CREEP_SPEED, TractionLog
from twir_mj.sim.loop import simulate
from twir_mj.resources import scenarios_dir

WHEELS = (0, 1)
KINEMATIC_TOL = 1e-9
"""Relative tolerance of a closed form on a state set by hand [−]: sums of a few products."""
STEADY_CREEP = 0.005
"""MuJoCo's creep at μ = 20 after the start's first 50 ms, measured ≤ 4.7 mm/s on the paper's
cases (docs/validation.md, "Slip"; 2.2 mm/s on average on case 4's circle) [m/s]."""
SAMPLING_TOL = 0.05
"""The once-per-period sample (the period's last of two physics steps) against the per-step sum on
a launch at μ = 0.2: measured 1–3 % apart (the sliding speed changes within a period) [−]."""


def _state(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    return data


def _speeds(model: mujoco.MjModel, data: mujoco.MjData) -> list[float]:
    layout = SensorLayout.of(model)
    return wheel_contacts(data.sensordata, layout)[:, CONTACT_SLIDING].tolist()


def _rest(model: mujoco.MjModel, dx: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
    h = rest_height(model, PAPER)
    x = np.zeros(NX)
    x[S.DX] = dx
    qpos, qvel = embed_state(model, PAPER, x, h)
    return qpos, qvel, PAPER.r - h  # δ: how deep the wheel sits in the floor [m]


def _wheel_dofs(model: mujoco.MjModel) -> list[int]:
    return [int(model.joint(w).dofadr[0]) for w in (NAMES.left_wheel, NAMES.right_wheel)]


# closed forms on states set by hand ------------------------------------------------------------
@pytest.mark.parametrize("v", [0.3, -1.2])
def test_a_locked_wheel_dragged_at_v_slides_at_v(v: float) -> None:
    model = build_model(PAPER)
    qpos, qvel, _ = _rest(model, dx=v)
    qvel[_wheel_dofs(model)] = 0.0  # the wheels do not turn (and the body does not pitch)
    assert _speeds(model, _state(model, qpos, qvel)) == pytest.approx([abs(v)] * 2, rel=KINEMATIC_TOL)


def test_a_wheel_spinning_over_an_axle_at_rest_slides_at_its_rim_speed() -> None:
    model = build_model(PAPER)
    qpos, qvel, delta = _rest(model)
    omega = 25.0  # [rad/s], about the axle
    qvel[_wheel_dofs(model)] = omega
    rim = omega * (PAPER.r - delta / 2)  # the contact point sits δ/2 inside the wheel
    assert _speeds(model, _state(model, qpos, qvel)) == pytest.approx([rim] * 2, rel=KINEMATIC_TOL)


def test_rolling_as_embedded_creeps_by_the_contact_depth_only() -> None:
    model = build_model(PAPER)
    v = 1.0
    qpos, qvel, delta = _rest(model, dx=v)  # ω = v / r: rolls on r, touches at r − δ/2
    assert _speeds(model, _state(model, qpos, qvel)) == pytest.approx([v * delta / (2 * PAPER.r)] * 2, rel=1e-6)


def test_a_wheel_spinning_in_the_air_does_not_slide() -> None:
    p = MujocoPlant(PAPER)
    p.rest_height = 0.2  # 17 cm above the floor
    x = np.zeros(NX)
    x[S.DX] = 2.0  # the wheels turn at 2 / r rad/s
    p.reset(x)
    np.testing.assert_array_equal(p.contact_forces(), np.zeros((2, 3)))


# sampling once per period against every physics step -----------------------------------------
class _EveryStep(MujocoPlant):
    """A MujocoPlant that also sums the sliding distance over every physics step (its hook):
    Σ_j s_j h over the states q_0 … q_{N−1} each step starts from."""

    def reset(self, x0: np.ndarray) -> None:
        self.per_step = np.zeros(2)
        super().reset(x0)
        self.first = self.contact_forces()

    def _after_step(self) -> None:
        # after mj_step2: the position and velocity sensors still hold the state the step started from
        self.per_step += wheel_contacts(self.data.sensordata, self.sensor.layout)[:, CONTACT_SLIDING] * self.timestep


def _launch(period: float, periods: int) -> tuple[_EveryStep, np.ndarray]:
    """A 0.15 N·m step on both wheels from upright rest at μ = 0.2 (the floor carries at most
    μ N r ≈ 0.027 N·m per wheel): the per-step sum and the per-period sample [m] per wheel."""
    p = _EveryStep(PAPER, friction=0.2)
    p.reset(np.zeros(NX))
    per_period = np.zeros(2)
    for k in range(periods):
        p.advance(np.array([0.15, 0.15]), zero_disturbance, k * period, period)
        per_period += p.contact_forces()[:, CONTACT_SLIDING] * period  # 0 in the air (no contact)
    return p, per_period


def test_one_step_periods_sample_every_step() -> None:
    """One physics step a period (the model's own timestep): the period's sample, the state at its
    end t_k, is every step's but the first start's and with the last end's: Σ_{j=1…N} s_j h."""
    p, per_period = _launch(0.0005, 120)
    assert p.steps_per_period == 1
    h, s0, s_end = p.timestep, p.first[:, CONTACT_SLIDING], p.contact_forces()[:, CONTACT_SLIDING]
    assert per_period == pytest.approx(p.per_step + (s_end - s0) * h, rel=1e-12)
    assert per_period.min() > 0.005  # it slid


def test_the_period_sample_approximates_the_per_step_integral() -> None:
    p, per_period = _launch(0.001, 60)
    assert p.steps_per_period == 2
    assert per_period == pytest.approx(p.per_step, rel=SAMPLING_TOL)


# TractionLog's figures -------------------------------------------------------------------------
def test_figures_integrate_loaded_wheels_and_count_time_above_the_creep() -> None:
    log = TractionLog(5)
    s = [(0.0, 0.0), (0.01, 0.2), (0.03, 0.2), (0.5, 0.02), (0.5, 0.0)]  # [m/s] per row
    loads = [(4.0, 4.0), (4.0, 4.0), (4.0, 4.0), (4.0, 4.0), (0.0, 4.0)]  # row 4: left wheel lifted
    for k, ((sl, sr), (nl, nr)) in enumerate(zip(s, loads)):
        log.record(k, np.array([[nl, 0.1, sl], [nr, 0.1, sr]]))
    fig = log.figures(np.arange(5) * 1e-3, last=4, period=1e-3)
    assert fig["slip_distance_left"] == pytest.approx((0.01 + 0.03 + 0.5) * 1e-3)  # row 0 is no period; row 4 unloaded
    assert fig["slip_distance_right"] == pytest.approx((0.2 + 0.2 + 0.02) * 1e-3)
    assert fig["slip_distance"] == max(fig["slip_distance_left"], fig["slip_distance_right"])
    assert fig["slip_time"] == pytest.approx(3e-3)  # rows 1–3 above CREEP_SPEED, row 4 below
    np.testing.assert_array_equal(log.forces[:, :, 0], np.array(loads))  # the forces as before


def test_a_reading_without_sliding_speeds_has_no_slip_figures() -> None:
    log = TractionLog(3)
    for k in range(3):
        log.record(k, np.array([[4.0, 0.1], [4.0, 0.1]]))
    fig = log.figures(np.arange(3) * 1e-3, last=2, period=1e-3)
    assert all(math.isnan(fig[k]) for k in ("slip_distance", "slip_distance_left", "slip_distance_right", "slip_time"))
    assert fig["wheel_lift_time"] == 0.0


# whole runs --------------------------------------------------------------------------------------
def _shipped(name: str, duration: float, friction: float | None = None):
    sc = load_scenario(scenarios_dir() / f"{name}.yaml")
    update: dict[str, object] = {"duration": duration}
    if friction is not None:
        update["plant"] = sc.plant.model_copy(update={"friction": friction})
    return sc.model_copy(update=update)


@pytest.mark.parametrize("name", ["paper_case4_tracking", "figure_eight", "rounded_square"])
def test_nothing_slides_at_mu_20_on_any_path(name: str) -> None:
    sc = _shipped(name, 2.0, friction=20.0)
    s = summarize(simulate(sc, "mujoco"))
    assert s["status"] == "completed"
    assert s["slip_time"] == 0.0
    assert s["slip_distance"] <= CREEP_SPEED * sc.duration
    assert s["slip_distance"] <= STEADY_CREEP * sc.duration
    for w in ("left", "right"):
        assert 0.0 < s[f"slip_distance_{w}"] <= s["slip_distance"]


def test_the_circle_at_mu_20_slides_less_than_the_odometry_drifts() -> None:
    """The figure that used to be called slip (odometry against the path) is the contact's
    rolling radius r − δ/2, not sliding: it is larger than the real slip on the circle."""
    s = summarize(simulate(_shipped("paper_case4_tracking", 2.0, friction=20.0), "mujoco"))
    assert s["odometry_drift"] > s["slip_distance"]


def test_a_launch_at_mu_0_2_slides() -> None:
    """Realistic case 1 (1.5 m setpoint from θ = 0.3 rad, DC motors) on a floor of μ = 0.2: the
    wheels spin; the same start at its own μ = 0.8 does not slide past the creep."""
    slippery = summarize(simulate(_shipped("realistic/case1", 1.0, friction=0.2), "mujoco"))
    grip = summarize(simulate(_shipped("realistic/case1", 1.0), "mujoco"))
    assert grip["slip_time"] == 0.0 and grip["slip_distance"] <= STEADY_CREEP * 1.0
    assert slippery["slip_time"] > 0.1  # [s]
    assert slippery["slip_distance"] > 0.05  # [m]
    assert slippery["slip_distance"] > 20 * grip["slip_distance"]


def test_the_analytic_plant_has_no_slip_figures() -> None:
    s = summarize(simulate(_shipped("paper_case1", 0.1), "analytic"))
    assert all(s[k] is None for k in ("slip_distance", "slip_distance_left", "slip_distance_right", "slip_time",
                                      "odometry_drift"))
