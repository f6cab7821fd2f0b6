"""The MuJoCo plant (twir_mj/plants/mujoco_plant.py) at unit level: a few physics steps each.

Expected values: gravity vectors and payload bodies worked out by hand; statics (the wheels carry
the weight, an accelerometer at rest reads +g); the physics-step arithmetic of `physics_steps`'s
docstring; and, for the conditions that must take effect at once (slope, friction, payload), the
same plant built with that condition from the start (a model edited before reset), which must
step identically.
"""

from __future__ import annotations

import logging
import math

import mujoco
import numpy as np
import pytest

from twir_mj.plants import mujoco_plant
from twir_mj.plants.mjcf import NAMES, build_model
from twir_mj.plants.mujoco_plant import MujocoPlant, rest_height
from twir_mj.model.params import PAPER, Params
from twir_mj.plants.api import zero_disturbance
from twir_mj.model.state import NX, S

G = 9.81
WEIGHT = (0.765 + 2 * 0.03) * G  # (M + 2m) g [N]


@pytest.fixture
def plant() -> MujocoPlant:
    """A fresh plant per test (function scope: mutmut maps each test to the code its own call
    and setup run, so a shared plant would hide what the constructor does from later tests)."""
    return MujocoPlant(PAPER)


def x_(**kw: float) -> np.ndarray:
    x = np.zeros(NX)
    for k, v in kw.items():
        x[S[k.upper()]] = v
    return x


def run(p: MujocoPlant, periods: int, u=(0.0, 0.0), d=zero_disturbance, push=None, t0: float = 0.0, T: float = 1e-3):
    for k in range(periods):
        p.advance(np.array(u), d, t0 + k * T, T, push=push)
    return p.sense()


# construction, flags ------------------------------------------------------------------------------
def test_flags_and_a_fresh_plant(plant: MujocoPlant) -> None:
    assert (plant.can_slip, plant.measures_contact, plant.has_imu) == (True, True, True)
    fresh = MujocoPlant(PAPER)
    assert fresh.params is PAPER and fresh.failure_reason == "" and fresh.diverged is False
    assert fresh.imu_enabled is False and fresh.timestep == 0.0005  # models/twir.xml
    assert fresh.model.geom_friction[fresh.model.geom(NAMES.floor).id, 0] == 20.0  # DEFAULT_FRICTION


def test_a_given_model_is_used_as_it_is() -> None:
    m = build_model(PAPER, friction=0.6)
    p = MujocoPlant(PAPER, m, friction=3.0)  # friction applies to a model it builds, not to this one
    assert p.model is m and p.model.geom_friction[m.geom(NAMES.floor).id, 0] == pytest.approx(0.6)
    q = MujocoPlant(PAPER, friction=3.0)
    assert q.model.geom_friction[q.model.geom(NAMES.floor).id, 0] == pytest.approx(3.0)


def test_rest_height_is_where_the_soft_contacts_carry_the_weight() -> None:
    """A little below r (the soft wheel contacts sink under the weight): lower and the floor
    pushes the robot up, higher and it falls; the bisection's bracket is [0.95 r, 1.01 r]."""
    m = build_model(PAPER)
    h = rest_height(m, PAPER)
    assert 0.95 * PAPER.r < h < PAPER.r
    d = mujoco.MjData(m)
    vz = m.joint(NAMES.root_joint).dofadr[0] + 2
    from twir_mj.plants.sensing import embed_state

    acc = []
    for z in (h - 1e-6, h, h + 1e-6):
        d.qpos[:], d.qvel[:] = embed_state(m, PAPER, np.zeros(NX), z)
        mujoco.mj_forward(m, d)
        acc.append(d.qacc[vz])
    assert acc[0] > 0 > acc[2]
    assert abs(acc[1]) < 0.05 * G
    assert abs(rest_height(m, PAPER, iterations=5) - h) < 0.06 * PAPER.r / 2**5  # 5 halvings of 0.06 r
    # No halving: the middle of the bracket, 0.98 r; one: h > 0.98 r, so the upper half's middle.
    assert rest_height(m, PAPER, iterations=0) == pytest.approx(0.98 * PAPER.r, rel=1e-14)
    assert h > 0.98 * PAPER.r and rest_height(m, PAPER, iterations=1) == pytest.approx(0.995 * PAPER.r, rel=1e-14)
    assert MujocoPlant(PAPER).rest_height == h


# physics steps -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "duration, n, h",
    [(1e-3, 2, 5e-4), (5e-4, 1, 5e-4), (3e-4, 1, 3e-4), (7.5e-4, 2, 3.75e-4), (1.2e-3, 3, 4e-4), (2.5e-3, 5, 5e-4), (1e-2, 20, 5e-4)],
)
def test_physics_steps_are_the_fewest_not_longer_than_the_timestep(duration: float, n: int, h: float) -> None:
    p = MujocoPlant(PAPER)
    assert p.physics_steps(duration) == n
    assert p.timestep == pytest.approx(h, rel=1e-12)
    assert p.physics_steps(duration) == n  # cached: the same again


def test_physics_steps_follow_a_change_of_period() -> None:
    p = MujocoPlant(PAPER)
    assert p.physics_steps(1.2e-3) == 3 and p.timestep == pytest.approx(4e-4)
    assert p.physics_steps(1e-3) == 2 and p.timestep == 5e-4  # back to the model's own step, exactly
    assert p.physics_steps(3e-4) == 1 and p.timestep == pytest.approx(3e-4)


def test_a_period_of_whole_steps_keeps_the_models_timestep_exactly() -> None:
    """n · 0.5 ms = duration exactly: the timestep stays 0.5 ms, bit for bit, also where
    duration / n would round off it (n = 8059: 8059 · 5e-4 / 8059 ≠ 5e-4 in doubles)."""
    p = MujocoPlant(PAPER)
    p.physics_steps(1e-3)
    assert p.timestep == 0.0005
    assert 8059 * 0.0005 / 8059 != 0.0005  # the rounding this guards against
    assert p.physics_steps(8059 * 0.0005) == 8059 and p.timestep == 0.0005


# inputs within a period --------------------------------------------------------------------------
def test_torque_and_disturbance_are_summed_into_the_motors(plant: MujocoPlant) -> None:
    """u + d(t) is what the motors hold: u = (0.1, 0.05) with d = (−0.02, 0.03) steps exactly
    like u = (0.08, 0.08) with no d."""
    x0 = x_(theta=0.05)
    a, b = MujocoPlant(PAPER), MujocoPlant(PAPER)
    a.reset(x0)
    b.reset(x0)
    xa = run(a, 3, u=(0.1, 0.05), d=lambda t: np.array([-0.02, 0.03]))
    xb = run(b, 3, u=(0.08, 0.08))
    np.testing.assert_array_equal(xa, xb)
    assert xa[S.DPSI] == pytest.approx(0.0, abs=1e-9) and xa[S.DX] > 0


def test_the_left_torque_drives_the_left_wheel(plant: MujocoPlant) -> None:
    """A left-wheel torque alone turns the robot right (ψ̇ < 0: ψ̈ grows with τ_R − τ_L)."""
    plant.reset(np.zeros(NX))
    x = run(plant, 5, u=(0.05, 0.0))
    assert x[S.DPSI] < 0 and x[S.DX] > 0
    plant.reset(np.zeros(NX))
    x = run(plant, 5, u=(0.0, 0.05))
    assert x[S.DPSI] > 0


def test_inputs_are_sampled_at_the_start_of_each_physics_step() -> None:
    """Over [t0, t0 + 1 ms) with two 0.5 ms steps d is read at t0 and t0 + 0.5 ms: a d that is
    0.1 only on [t0 + 0.5 ms, t0 + 1 ms) acts in the second step alone — like a d that switches on at
    t0 + 0.5 ms — and unlike one read at t0 + 1 ms (0 there) or t0 (0 there)."""
    t0 = 0.004
    window = lambda t: np.array([0.1, 0.1]) if t0 + 4e-4 < t < t0 + 6e-4 else np.zeros(2)
    later = lambda t: np.array([0.1, 0.1]) if t >= t0 + 5e-4 else np.zeros(2)
    out = []
    for d in (window, later, zero_disturbance):
        p = MujocoPlant(PAPER)
        p.reset(x_(theta=0.02))
        p.advance(np.zeros(2), d, t0, 1e-3)
        out.append(p.sense())
    np.testing.assert_array_equal(out[0], out[1])
    assert not np.array_equal(out[0], out[2])


def test_a_push_acts_on_the_chassis_and_is_removed_after_the_period() -> None:
    """A forward push of 2 N along the heading ψ = 0.6 over one period: the robot starts forward,
    ẋ(1 ms) of order F/(M + 2m + 2J/r²) · 1 ms = 2/0.855 · 1e-3 = 2.3 mm/s (the pitch coupling and
    the contact take a share: within a factor 2); after the period xfrc_applied is zero again."""
    psi = 0.6
    fwd = 2.0 * np.array([math.cos(psi), math.sin(psi)])
    p = MujocoPlant(PAPER)
    p.reset(x_(psi=psi))
    p.advance(np.zeros(2), zero_disturbance, 0.0, 1e-3, push=lambda t: fwd)
    assert 0.5 * 2.3e-3 < p.sense()[S.DX] < 2 * 2.3e-3
    assert np.all(p.data.xfrc_applied == 0.0)
    side = MujocoPlant(PAPER)  # the same force across the heading does not drive it forward
    side.reset(x_(psi=psi))
    side.advance(np.zeros(2), zero_disturbance, 0.0, 1e-3, push=lambda t: np.array([-fwd[1], fwd[0]]))
    assert abs(side.sense()[S.DX]) < 0.01 * p.sense()[S.DX]


def test_the_push_is_sampled_at_each_physics_step() -> None:
    """A push on only over the second 0.5 ms step acts like a push from t0 + 0.5 ms on."""
    t0 = 0.002
    window = lambda t: np.array([2.0, 0.0]) if t0 + 4e-4 < t < t0 + 6e-4 else np.zeros(2)
    later = lambda t: np.array([2.0, 0.0]) if t >= t0 + 5e-4 else np.zeros(2)
    out = []
    for f in (window, later, None):
        p = MujocoPlant(PAPER)
        p.reset(np.zeros(NX))
        p.advance(np.zeros(2), zero_disturbance, t0, 1e-3, push=f)
        out.append(p.sense())
    np.testing.assert_array_equal(out[0], out[1])
    assert out[0][S.DX] > out[2][S.DX]


# conditions -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("angle, direction", [(0.1, 0.0), (0.2, 1.0), (-0.05, -2.0)])
def test_slope_tilts_gravity(angle: float, direction: float) -> None:
    p = MujocoPlant(PAPER)
    p.reset(np.zeros(NX))
    p.set_slope(angle, direction)
    want = [-G * math.sin(angle) * math.cos(direction), -G * math.sin(angle) * math.sin(direction), -G * math.cos(angle)]
    np.testing.assert_allclose(p.model.opt.gravity, want, rtol=1e-15, atol=1e-15)


def test_slope_direction_defaults_to_world_x() -> None:
    p = MujocoPlant(PAPER)
    p.set_slope(0.1)
    np.testing.assert_allclose(p.model.opt.gravity, [-G * math.sin(0.1), 0.0, -G * math.cos(0.1)], rtol=1e-15)


def built_with(edit) -> MujocoPlant:
    """A plant whose model was edited before it was built into the plant (the condition from t_0)."""
    m = build_model(PAPER)
    edit(m)
    return MujocoPlant(PAPER, m)


def test_a_slope_acts_from_the_next_step() -> None:
    """set_slope after reset steps exactly like a model tilted from the start (mj_forward refreshes
    mj_step1's bias forces); uphill ahead, the robot rolls back."""
    g = [-G * math.sin(0.1), 0.0, -G * math.cos(0.1)]
    a = MujocoPlant(PAPER)
    a.reset(np.zeros(NX))
    a.set_slope(0.1, 0.0)
    b = built_with(lambda m: m.opt.gravity.__setitem__(slice(None), g))
    b.rest_height = a.rest_height
    b.reset(np.zeros(NX))
    xa, xb = run(a, 3), run(b, 3)
    np.testing.assert_allclose(xa, xb, rtol=1e-12, atol=1e-15)
    assert xa[S.DX] < 0


def test_a_friction_change_acts_from_the_next_step() -> None:
    mu = 0.05
    a = MujocoPlant(PAPER)
    a.reset(x_(theta=0.05))
    a.set_friction(mu)
    for name in (NAMES.wheel_collision(NAMES.left_wheel), NAMES.wheel_collision(NAMES.right_wheel), NAMES.floor):
        assert a.model.geom_friction[a.model.geom(name).id, 0] == mu
    b = MujocoPlant(PAPER, friction=mu)
    b.rest_height = a.rest_height
    b.reset(x_(theta=0.05))
    u = (0.3, 0.3)  # more than μ = 0.05 passes: the wheels spin
    xa, xb = run(a, 3, u=u), run(b, 3, u=u)
    np.testing.assert_allclose(xa, xb, rtol=1e-12, atol=1e-15)
    c = MujocoPlant(PAPER)
    c.reset(x_(theta=0.05))
    assert not np.allclose(run(c, 3, u=u), xa, rtol=1e-6)  # the friction mattered


PAYLOAD_M, PAYLOAD_L = 0.965, (0.765 * 0.1 + 0.2 * 0.15) / 0.965  # 0.2 kg at 0.15 m on the paper's body


def test_a_payload_makes_the_chassis_of_mass_M_plus_mp() -> None:
    """0.2 kg at 0.15 m: chassis mass 0.965 kg, CoM at l' = (0.765 · 0.1 + 0.2 · 0.15)/0.965 above the
    axle, inertias of the paper's body of that mass and CoM: I1 = I3 = M'd²/2, I2 = M'l'²/2 (how it
    then moves: the next test)."""
    M2, l2 = PAYLOAD_M, PAYLOAD_L
    a = MujocoPlant(PAPER)
    a.reset(x_(theta=0.05))
    a.add_payload(0.2, 0.15)
    ch = a.model.body(NAMES.chassis)
    assert ch.mass[0] == pytest.approx(M2, rel=1e-14)
    np.testing.assert_allclose(ch.ipos, [0, 0, l2], rtol=1e-14)
    np.testing.assert_allclose(ch.inertia, [M2 * 0.195**2 / 2, M2 * l2**2 / 2, M2 * 0.195**2 / 2], rtol=1e-12)
    assert a.params.M == pytest.approx(M2) and a.params.l == pytest.approx(l2)


def test_a_payload_plant_moves_as_a_model_compiled_with_the_payload() -> None:
    """add_payload re-derives MuJoCo's mass-dependent constants (mj_setConst): without that the
    contacts' regularisation stayed the as-built body's and ẋ, θ̇ were 1.5 % off after 3 ms."""
    a = MujocoPlant(PAPER)
    a.reset(x_(theta=0.05))
    a.add_payload(0.2, 0.15)
    b = MujocoPlant(Params(M=PAYLOAD_M, l=PAYLOAD_L))
    b.rest_height = a.rest_height
    b.reset(x_(theta=0.05))
    np.testing.assert_allclose(run(a, 3, u=(0.02, 0.02)), run(b, 3, u=(0.02, 0.02)), rtol=1e-9, atol=1e-13)


def test_reset_undoes_every_condition() -> None:
    a = MujocoPlant(PAPER)
    a.reset(x_(theta=0.05))
    a.set_slope(0.2, 1.0)
    a.set_friction(0.1)
    a.add_payload(0.3, 0.2)
    run(a, 2, u=(0.2, 0.1))
    a.reset(x_(theta=0.05))
    assert a.params is PAPER
    fresh = MujocoPlant(PAPER)
    fresh.reset(x_(theta=0.05))
    for name in ("body_mass", "body_ipos", "body_inertia", "geom_friction"):
        np.testing.assert_array_equal(getattr(a.model, name), getattr(fresh.model, name), err_msg=name)
    np.testing.assert_array_equal(a.model.opt.gravity, [0, 0, -G])
    np.testing.assert_array_equal(run(a, 3, u=(0.1, 0.1)), run(fresh, 3, u=(0.1, 0.1)))
    np.testing.assert_array_equal(a.contact_forces(), fresh.contact_forces())


# contact forces, IMU ----------------------------------------------------------------------------------
def test_contact_forces_at_rest_carry_the_weight_with_no_traction(plant: MujocoPlant) -> None:
    plant.reset(np.zeros(NX))
    c = plant.contact_forces()
    assert c.shape == (2, 3)  # normal, |tangential| [N], sliding speed [m/s] (tests/test_slip.py)
    np.testing.assert_allclose(c[:, 0], WEIGHT / 2, rtol=0.01)  # half the weight per wheel, from reset on
    assert np.all(np.abs(c[:, 1]) < 1e-3 * WEIGHT)
    run(plant, 3)
    c = plant.contact_forces()
    np.testing.assert_allclose(c[:, 0], WEIGHT / 2, rtol=0.01)
    c[0, 0] = 99.0  # a copy
    assert plant.contact_forces()[0, 0] != 99.0


def test_traction_appears_on_the_wheel_that_is_driven(plant: MujocoPlant) -> None:
    """A torque on the left wheel alone: the floor pushes back on the left wheel (tangential force
    of the order τ / r = 0.05 / 0.033 = 1.5 N), far less on the right."""
    plant.reset(np.zeros(NX))
    run(plant, 2, u=(0.05, 0.0))
    c = plant.contact_forces()
    assert 0.3 < c[0, 1] < 3.0
    assert c[1, 1] < 0.5 * c[0, 1]


def test_a_robot_in_the_air_has_no_wheel_contact() -> None:
    p = MujocoPlant(PAPER)
    p.rest_height = 0.2  # placed 17 cm above the floor
    p.reset(np.zeros(NX))
    np.testing.assert_array_equal(p.contact_forces(), np.zeros((2, 3)))


def test_only_wheel_contacts_are_counted() -> None:
    """Fallen forward and come to rest (250 ms from θ = π/2 + 0.3) the robot lies on its chassis and
    its wheels: all contacts together carry the weight (statics), the two chassis contacts (listed
    before the wheels') a share the wheels' figure must leave out."""
    p = MujocoPlant(PAPER)
    p.reset(x_(theta=math.pi / 2 + 0.3))
    run(p, 250)
    wheels = {p.model.geom(NAMES.wheel_collision(w)).id for w in (NAMES.left_wheel, NAMES.right_wheel)}
    d = mujoco.MjData(p.model)  # the forces at the same state, from a fresh mj_forward
    d.qpos[:], d.qvel[:] = p.data.qpos, p.data.qvel
    mujoco.mj_forward(p.model, d)
    f = np.zeros(6)
    total = chassis = 0.0
    for i in range(d.ncon):
        mujoco.mj_contactForce(p.model, d, i, f)
        total += f[0]
        if not {int(d.contact.geom1[i]), int(d.contact.geom2[i])} & wheels:
            chassis += f[0]
    assert total == pytest.approx(WEIGHT, rel=0.02)
    assert 0.2 * WEIGHT < chassis < 0.8 * WEIGHT
    c = p.contact_forces()
    assert c[:, 0].sum() == pytest.approx(total - chassis, rel=0.02)
    np.testing.assert_allclose(c[0, 0], c[1, 0], rtol=0.02)  # lying square: the wheels share equally


def test_traction_does_not_depend_on_the_heading() -> None:
    """The floor is the same in every direction: driving at heading 0.8 rad gives the tangential
    contact force of heading 0 (it then lies along neither of the contact frame's tangent axes)."""
    out = []
    for psi in (0.0, 0.8, -2.0):
        p = MujocoPlant(PAPER)
        p.reset(x_(psi=psi))
        run(p, 2, u=(0.05, 0.05))
        out.append(p.contact_forces())
    np.testing.assert_allclose(out[1], out[0], rtol=1e-6)
    np.testing.assert_allclose(out[2], out[0], rtol=1e-6)
    assert np.all(out[0][:, 1] > 0.3)


def test_contacts_are_measured_in_a_period_of_one_physics_step() -> None:
    """With T = 0.5 ms (one step) the contact forces are those of that step: driven, the wheels
    carry traction (at reset, at rest, they carry none)."""
    p = MujocoPlant(PAPER)
    p.enable_imu()
    p.reset(np.zeros(NX))
    before, acc0 = p.contact_forces(), p.imu_reading()[0]
    assert np.all(before[:, 1] < 1e-3)
    p.advance(np.array([0.05, 0.05]), zero_disturbance, 0.0, 5e-4)
    assert np.all(p.contact_forces()[:, 1] > 0.3)
    assert np.abs(p.imu_reading()[0] - acc0).max() > 0.1  # the accelerometer felt the torque


def test_the_end_of_period_hook_runs_every_period_even_when_diverged() -> None:
    class Counting(MujocoPlant):
        periods = 0
        steps = 0

        def _after_period(self) -> None:
            self.periods += 1

        def _after_step(self) -> None:
            self.steps += 1

    p = Counting(PAPER)
    p.reset(x_(theta=0.1))
    run(p, 2)
    assert (p.periods, p.steps) == (2, 4)
    run(p, 2, u=(1e12, -1e12))
    assert p.diverged and (p.periods, p.steps) == (4, 8)


def test_imu_reads_plus_g_at_rest_and_only_when_enabled() -> None:
    p = MujocoPlant(PAPER)
    p.reset(np.zeros(NX))
    acc, _, wheels = p.imu_reading()
    np.testing.assert_array_equal(acc, np.zeros(3))  # not measured while disabled
    p.enable_imu()
    assert p.imu_enabled
    p.reset(x_(x=0.33, dpsi=0.0))
    acc, gyro, wheels = p.imu_reading()
    np.testing.assert_allclose(acc, [0.0, 0.0, G], atol=0.02 * G)  # specific force at rest
    np.testing.assert_allclose(wheels, [0.33 / PAPER.r] * 2, rtol=1e-12)  # hinge angles x / r − θ
    np.testing.assert_allclose(gyro, 0.0, atol=1e-12)  # at rest: no rotation
    run(p, 2)
    acc, _, _ = p.imu_reading()
    np.testing.assert_allclose(acc, [0.0, 0.0, G], atol=0.05 * G)
    acc[0] = 99.0
    assert p.imu_reading()[0][0] != 99.0


def test_imu_gyro_reads_the_body_rates() -> None:
    """Upright, turning at ψ̇ = 0.5 rad/s and pitching at θ̇ = 0.2 rad/s: body-frame ω = (0, 0.2, 0.5)."""
    p = MujocoPlant(PAPER)
    p.enable_imu()
    p.reset(x_(dpsi=0.5, dtheta=0.2))
    _, gyro, _ = p.imu_reading()
    np.testing.assert_allclose(gyro, [0.0, 0.2, 0.5], atol=1e-12)


# divergence --------------------------------------------------------------------------------------------
def test_a_simulation_changing_warning_ends_the_plant_as_diverged() -> None:
    """A torque of 1e12 N·m: MuJoCo's accelerations blow up, it resets the state and warns; the plant
    then reads NaN and says why, and a reset clears it."""
    p = MujocoPlant(PAPER)
    p.reset(x_(theta=0.1))
    run(p, 3, u=(1e12, -1e12))
    assert p.diverged and p.failure_reason.startswith("MuJoCo: ")
    assert np.all(np.isnan(p.sense()))
    first = p.failure_reason
    run(p, 1, u=(1e12, -1e12))
    assert p.failure_reason == first  # the first reason stays
    p.reset(np.zeros(NX))
    assert p.diverged is False and p.failure_reason == "" and np.all(np.isfinite(p.sense()))
    assert mujoco_plant._last_mujoco_warning[0] == ""


def test_mujoco_warnings_go_to_the_logger(caplog) -> None:
    with caplog.at_level(logging.INFO, logger="twir_mj.mujoco"):
        mujoco_plant._on_mujoco_warning("  Nan, Inf or huge value in QACC at DOF 0.\n")
    assert mujoco_plant._last_mujoco_warning[0] == "Nan, Inf or huge value in QACC at DOF 0."
    assert [r.getMessage() for r in caplog.records if r.name == "twir_mj.mujoco"] == ["Nan, Inf or huge value in QACC at DOF 0."]
    mujoco_plant._last_mujoco_warning[0] = ""
