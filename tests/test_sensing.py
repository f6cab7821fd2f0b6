"""MuJoCo state ↔ paper state (twir_mj/plants/sensing.py) at unit level, against quantities built here:

- wrap_angle against its definition [−π, π) at and beside the edges;
- heading_roll_pitch on quaternions multiplied out by hand (Hamilton product written here) from
  R = Rz(ψ) Rx(φ) Ry(θ), including non-unit rounding at roll ±π/2;
- embed_state against rigid-body kinematics read from MuJoCo itself (the axle position, the
  chassis orientation, the wheels' contact points at rest: rolling without slip);
- StateSensor on states placed with qpos / qvel written here (not with embed_state).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from twir_mj.plants.mjcf import NAMES, build_model
from twir_mj.model.params import PAPER, Params
from twir_mj.plants.sensing import StateSensor, embed_state, heading_roll_pitch, wrap_angle
from twir_mj.model.state import NX, S

OTHER = Params(r=0.05, d=0.3, M=1.0, l=0.12)  # a robot unlike the paper's: r and d matter


@pytest.fixture(scope="module", params=[PAPER, OTHER], ids=["paper", "other"])
def robot(request):
    p = request.param
    m = build_model(p)
    return p, m, mujoco.MjData(m)


def qmul(a, b):
    """Hamilton product of quaternions [w, x, y, z]."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def quat_hrp(psi: float, roll: float, theta: float) -> np.ndarray:
    """The quaternion of Rz(ψ) Rx(φ) Ry(θ)."""
    qz = [math.cos(psi / 2), 0, 0, math.sin(psi / 2)]
    qx = [math.cos(roll / 2), math.sin(roll / 2), 0, 0]
    qy = [math.cos(theta / 2), 0, math.sin(theta / 2), 0]
    return qmul(qmul(qz, qx), qy)


# wrap_angle ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "a, want",
    [
        (0.0, 0.0),
        (0.5, 0.5),
        (-0.5, -0.5),
        (math.pi, -math.pi),  # the half-open end
        (-math.pi, -math.pi),
        (3 * math.pi / 2, -math.pi / 2),
        (-3 * math.pi / 2, math.pi / 2),
        (2 * math.pi + 0.25, 0.25),
        (-7.0, -7.0 + 2 * math.pi),
        (20.0, 20.0 - 6 * math.pi),
    ],
)
def test_wrap_angle_is_into_minus_pi_to_pi(a: float, want: float) -> None:
    assert wrap_angle(a) == pytest.approx(want, abs=1e-12)
    assert -math.pi <= wrap_angle(a) < math.pi


# heading_roll_pitch ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "psi, roll, theta",
    [
        (0.0, 0.0, 0.0),
        (0.7, 0.0, 0.2),
        (-2.5, 0.0, -0.4),
        (1.2, 0.3, 0.1),
        (-0.4, -0.25, 0.6),
        (3.0, 0.1, 1.9),  # fallen forward past π/2
        (-1.0, -0.2, -2.8),  # fallen backward
        (0.3, 1.2, -0.7),  # strongly rolled
    ],
)
def test_heading_roll_pitch_inverts_rz_rx_ry(psi: float, roll: float, theta: float) -> None:
    got = heading_roll_pitch(quat_hrp(psi, roll, theta))
    assert got == pytest.approx((psi, roll, theta), abs=1e-12)
    got = heading_roll_pitch(-quat_hrp(psi, roll, theta))  # q and −q are the same rotation
    assert got == pytest.approx((psi, roll, theta), abs=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_roll_of_a_quarter_turn_survives_rounding_past_one(sign: float) -> None:
    """At roll ±π/2, y_b's z component is ±1; a quaternion 1e-9 longer than unit puts it beyond
    ±1, where asin is undefined: the read-out clamps it and returns ±π/2."""
    q = np.array([math.cos(math.pi / 4), sign * math.sin(math.pi / 4), 0.0, 0.0]) * (1 + 1e-9)
    psi, roll, theta = heading_roll_pitch(q)
    assert roll == pytest.approx(sign * math.pi / 2, abs=1e-4)
    assert math.isfinite(psi) and math.isfinite(theta)


# embed_state ----------------------------------------------------------------------------------------
def forward(p, m, d, x, height):
    d.qpos[:], d.qvel[:] = embed_state(m, p, x, height)
    mujoco.mj_forward(m, d)


def test_embed_state_places_the_axle_on_the_heading_at_the_height(robot) -> None:
    p, m, d = robot
    x = np.array([1.3, 0.2, -2.0, 0.0, 0.0, 0.0])
    forward(p, m, d, x, 0.04)
    chassis = m.body(NAMES.chassis).id
    np.testing.assert_allclose(d.xpos[chassis], [1.3 * math.cos(-2.0), 1.3 * math.sin(-2.0), 0.04], atol=1e-12)
    # Orientation Rz(ψ) Ry(θ) (no roll): the axle (body y) is horizontal at heading ψ + π/2, the body
    # axis (body z) tilts by θ towards the heading.
    R = d.xmat[chassis].reshape(3, 3)
    np.testing.assert_allclose(R[:, 1], [-math.sin(-2.0), math.cos(-2.0), 0.0], atol=1e-12)
    np.testing.assert_allclose(
        R[:, 2], [math.sin(0.2) * math.cos(-2.0), math.sin(0.2) * math.sin(-2.0), math.cos(0.2)], atol=1e-12
    )


def test_embed_state_wheel_angles_are_the_distance_rolled_minus_the_pitch(robot) -> None:
    """Rolling x without slip turns each wheel x / r in the world; relative to a chassis pitched by θ
    the hinge reads x / r − θ (the hinge axis is the body y axis, pitch is about it)."""
    p, m, d = robot
    forward(p, m, d, np.array([0.4, 0.3, 0.5, 0.0, 0.0, 0.0]), p.r)
    for wheel in (NAMES.left_wheel, NAMES.right_wheel):
        assert d.qpos[m.joint(wheel).qposadr[0]] == pytest.approx(0.4 / p.r - 0.3, abs=1e-12)


@pytest.mark.parametrize(
    "x",
    [
        [0.0, 0.0, 0.0, 0.5, 0.0, 0.0],
        [0.0, 0.0, 0.8, 0.0, 0.0, 1.5],  # turning on the spot
        [0.2, 0.25, -1.1, 0.3, -0.8, 0.6],  # all at once, pitched
    ],
    ids=["straight", "spin", "general"],
)
def test_embed_state_velocities_roll_without_slip(robot, x) -> None:
    """Each wheel's contact point (r below its centre) is at rest, the axle moves at ẋ along the
    heading, and the chassis turns at ψ̇ about the vertical and θ̇ about the axle (world frame)."""
    p, m, d = robot
    x = np.array(x)
    forward(p, m, d, x, p.r)
    psi, dx, dth, dpsi = x[S.PSI], x[S.DX], x[S.DTHETA], x[S.DPSI]
    heading = np.array([math.cos(psi), math.sin(psi), 0.0])
    left = np.array([-math.sin(psi), math.cos(psi), 0.0])
    vel = np.zeros(6)
    chassis = m.body(NAMES.chassis).id
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, chassis, vel, 0)  # world frame, at the body origin
    np.testing.assert_allclose(vel[3:], dx * heading, atol=1e-12)
    np.testing.assert_allclose(vel[:3], dpsi * np.array([0, 0, 1.0]) + dth * left, atol=1e-12)
    for wheel in (NAMES.left_wheel, NAMES.right_wheel):
        b = m.body(wheel).id
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, b, vel, 0)
        omega, v_centre = vel[:3], vel[3:]
        v_contact = v_centre + np.cross(omega, [0.0, 0.0, -p.r])
        np.testing.assert_allclose(v_contact, 0.0, atol=1e-12, err_msg=wheel)


def test_embed_state_keeps_the_model_defaults_elsewhere(robot) -> None:
    p, m, _ = robot
    qpos, qvel = embed_state(m, p, np.zeros(NX), p.r)
    assert qpos.shape == (m.nq,) and qvel.shape == (m.nv,)
    np.testing.assert_allclose(qpos[3:7], [1, 0, 0, 0], atol=1e-15)
    assert not np.shares_memory(qpos, m.qpos0)


# StateSensor ------------------------------------------------------------------------------------------
def place(m, d, p, *, psi, roll, theta, dpsi, droll, dtheta, wheel_angles, wheel_speeds, xy=(0.0, 0.0)):
    """qpos / qvel written here: the chassis orientation Rz Rx Ry, its body-frame angular velocity
    ω_b = ψ̇ (−sθ cφ, sφ, cθ cφ) + φ̇ (cθ, 0, sθ) + θ̇ (0, 1, 0), and the hinge angles and speeds."""
    d.qpos[:] = m.qpos0
    d.qvel[:] = 0.0
    root = m.joint(NAMES.root_joint)
    qa, va = root.qposadr[0], root.dofadr[0]
    d.qpos[qa : qa + 3] = (*xy, p.r)
    d.qpos[qa + 3 : qa + 7] = quat_hrp(psi, roll, theta)
    st, ct, sr, cr = math.sin(theta), math.cos(theta), math.sin(roll), math.cos(roll)
    d.qvel[va + 3 : va + 6] = (
        dpsi * np.array([-st * cr, sr, ct * cr]) + droll * np.array([ct, 0, st]) + dtheta * np.array([0, 1.0, 0])
    )
    for wheel, a, w in zip((NAMES.left_wheel, NAMES.right_wheel), wheel_angles, wheel_speeds):
        j = m.joint(wheel)
        d.qpos[j.qposadr[0]] = a
        d.qvel[j.dofadr[0]] = w
    mujoco.mj_forward(m, d)


def test_sensor_reads_the_paper_state_by_odometry_and_imu(robot) -> None:
    """x = r (½(φ_L + φ_R) + θ), ẋ = r (½(φ̇_L + φ̇_R) + θ̇); θ, ψ, θ̇, ψ̇ from the IMU, any roll."""
    p, m, d = robot
    psi, roll, theta, dpsi, droll, dtheta = 1.1, 0.15, -0.3, 0.4, 0.2, -0.7
    place(m, d, p, psi=psi, roll=roll, theta=theta, dpsi=dpsi, droll=droll, dtheta=dtheta,
          wheel_angles=(5.0, 7.0), wheel_speeds=(2.0, -1.0))
    s = StateSensor(m, p)
    s.reset(psi)
    x = s.read(d)
    want = [p.r * (6.0 + theta), theta, psi, p.r * (0.5 + dtheta), dtheta, dpsi]
    np.testing.assert_allclose(x, want, rtol=1e-12, atol=1e-12)
    assert x.shape == (NX,) and x.dtype == np.float64


def test_sensor_unwraps_from_the_heading_it_was_reset_to(robot) -> None:
    """Reset at 2π + 0.1 (a robot that has turned once): the orientation alone reads 0.1, the sensor
    2π + 0.1; read in steps under π it keeps counting (past the ±π seam of the raw heading)."""
    p, m, d = robot
    s = StateSensor(m, p)
    kw = {"roll": 0.0, "theta": 0.0, "dpsi": 0.0, "droll": 0.0, "dtheta": 0.0, "wheel_angles": (0.0, 0.0), "wheel_speeds": (0.0, 0.0)}
    s.reset(2 * math.pi + 0.1)
    place(m, d, p, psi=0.1, **kw)
    assert s.read(d)[S.PSI] == pytest.approx(2 * math.pi + 0.1, abs=1e-12)
    for psi_true in (2 * math.pi + 2.0, 2 * math.pi + 3.1, 2 * math.pi + 4.0, 4 * math.pi + 0.5):
        place(m, d, p, psi=psi_true, **kw)
        assert s.read(d)[S.PSI] == pytest.approx(psi_true, abs=1e-12)
    s.reset(-1.0)  # a reset forgets the turns counted
    place(m, d, p, psi=-1.0, **kw)
    assert s.read(d)[S.PSI] == pytest.approx(-1.0, abs=1e-12)
    fresh = StateSensor(m, p)  # never reset: unwraps from 0
    place(m, d, p, psi=-3.0, **kw)
    assert fresh.read(d)[S.PSI] == pytest.approx(-3.0, abs=1e-12)


def test_axle_xy_is_the_axle_midpoint_on_the_floor(robot) -> None:
    p, m, d = robot
    kw = {"psi": 0.6, "roll": 0.0, "theta": 0.4, "dpsi": 0.0, "droll": 0.0, "dtheta": 0.0, "wheel_angles": (0.0, 0.0), "wheel_speeds": (0.0, 0.0)}
    place(m, d, p, xy=(1.25, -0.75), **kw)
    xy = StateSensor(m, p).axle_xy(d)
    np.testing.assert_allclose(xy, [1.25, -0.75], atol=1e-12)
    assert xy.shape == (2,)
    xy[0] = 99.0  # a copy, not a view of sensordata
    np.testing.assert_allclose(StateSensor(m, p).axle_xy(d), [1.25, -0.75], atol=1e-12)
