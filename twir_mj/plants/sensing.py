"""MuJoCo state ↔ paper state [x, θ, ψ, ẋ, θ̇, ψ̇] (eq. 4), at any heading and over many turns.

What the robot measures, as a real one would:
- θ, ψ and their rates from the IMU site on the chassis (orientation quaternion and body-frame
  gyro), with the orientation written R = Rz(ψ) Rx(φ) Ry(θ) (heading, roll, pitch): ψ is the
  direction of the axle, θ the tilt of the body in the heading plane, defined for any pitch
  (a fallen robot reads |θ| > π/2) and singular only with the axle vertical; ψ is unwrapped
  between readings, so it keeps counting over many turns;
- x and ẋ from wheel odometry: x = r (½(φ_L + φ_R) + θ), where φ are the hinge angles of the
  wheels relative to the chassis, so x is the distance rolled along the heading. With rolling
  without slip it equals the axle's path length; slip shows as a difference (see `axle_xy`).

The arithmetic of both readings is the C kernel `twir_mj.kernels._sensordata` (kernels/_sensordata.c: one
call per reading for one robot or n, Python's float operations in the same order, so the same
bits), used by the single and the batched MuJoCo paths alike. Where each of those sensors (and the wheels' contact sensors) sits in `data.sensordata` is worked
out once, by `SensorLayout.of(model)`: `StateSensor`, `mujoco_plant.MujocoPlant` (IMU reading,
contact forces) and the batched engine (`mujoco_batch`) all read through it.

Slip (`wheel_contacts`): each wheel's sliding speed on the floor, the speed of the wheel's
material point at its contact, v_c = v_g + ω × (p_c − p_g) (v_g, ω: the wheel collider's linear and
angular velocity at its centre p_g; p_c: MuJoCo's contact point), in the contact's tangent plane;
from sensors only (contact position and normal, framepos, framelinvel, frameangvel).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.kernels import _sensordata  # type: ignore[attr-defined]  # the C kernel (kernels/_sensordata.c)
from twir_mj.plants.mjcf import NAMES
from twir_mj.model.params import Params
from twir_mj.model.state import NX, S

__all__ = ["SensorLayout", "StateSensor", "wrap_angle", "heading_roll_pitch", "embed_state", "imu_frame",
           "QUAT_DIM", "GYRO_DIM", "AXLE_DIM", "FLOOR_DIM", "CONTACT_DIM", "CONTACT_POINT_DIM", "FRAME_DIM",
           "state_index", "contact_index", "wheel_contacts"]

Vector = NDArray[np.float64]

QUAT_DIM = 4
"""Values of the orientation sensor (framequat): the quaternion [w, x, y, z]."""
GYRO_DIM = 3
"""Values of the gyro: the body-frame angular velocity (x, y, z) [rad/s]."""
AXLE_DIM = 3
"""Values of the axle position sensor (framepos): world (x, y, z) [m]."""
FLOOR_DIM = 2
"""The first values of the axle position that lie in the floor plane: world (x, y) [m]."""
CONTACT_DIM = 3
"""Values read of a wheel's contact sensor (data="force"): the contact-frame force (normal,
tangent 1, tangent 2) [N]."""
CONTACT_POINT_DIM = 6
"""Values of a wheel's contact-point sensor (data="pos normal"): the contact's world position
(x, y, z) [m], then its unit normal (world frame); zeros where the wheel has no contact."""
FRAME_DIM = 3
"""Values of a frame sensor (framepos, framelinvel, frameangvel): world (x, y, z) [m, m/s, rad/s]."""


@dataclass(frozen=True)
class SensorLayout:
    """Where in `data.sensordata` the sensors of models/twir.xml start (each an index): what
    `StateSensor` reads for the paper state, the IMU's gyro and the wheel encoders
    (`MujocoPlant.imu_reading`), and the wheels' contact sensors (`MujocoPlant.contact_forces`).
    Two models with equal layouts (==) have their sensors at the same places."""

    quat: int
    """Chassis orientation quaternion (QUAT_DIM values)."""
    gyro: int
    """Chassis body-frame angular velocity (GYRO_DIM values)."""
    axle: int
    """World position of the axle midpoint (AXLE_DIM values)."""
    phi_l: int
    """Left wheel's hinge angle relative to the chassis [rad] (one value)."""
    phi_r: int
    """Right wheel's hinge angle [rad]."""
    dphi_l: int
    """Left wheel's hinge speed [rad/s]."""
    dphi_r: int
    """Right wheel's hinge speed [rad/s]."""
    contact: tuple[int, int]
    """Left and right wheels' contact sensors (CONTACT_DIM values each)."""
    contact_point: tuple[int, int]
    """Left and right wheels' contact position and normal (CONTACT_POINT_DIM values each)."""
    wheel_centre: tuple[int, int]
    """Left and right wheel colliders' world position (FRAME_DIM values each) [m]."""
    wheel_linvel: tuple[int, int]
    """Left and right wheel colliders' world linear velocity at their centre (FRAME_DIM) [m/s]."""
    wheel_angvel: tuple[int, int]
    """Left and right wheels' world angular velocity (FRAME_DIM values each) [rad/s]."""
    nsensordata: int
    """Length of sensordata."""

    @classmethod
    def of(cls, model: mujoco.MjModel) -> SensorLayout:
        """The layout of `model`'s named sensors (mjcf.NAMES); ValueError where one of them has
        fewer values than read from it (KeyError where one is missing, as `model.sensor`)."""

        def adr(name: str, dim: int = 1) -> int:
            sensor = model.sensor(name)
            if int(sensor.dim[0]) < dim:
                raise ValueError(f"sensor {name!r}: expected at least {dim} values (got {int(sensor.dim[0])})")
            return int(sensor.adr[0])

        return cls(
            quat=adr(NAMES.quat_sensor, QUAT_DIM),
            gyro=adr(NAMES.gyro_sensor, GYRO_DIM),
            axle=adr(NAMES.axle_pos_sensor, AXLE_DIM),
            phi_l=adr(NAMES.left_angle_sensor),
            phi_r=adr(NAMES.right_angle_sensor),
            dphi_l=adr(NAMES.left_speed_sensor),
            dphi_r=adr(NAMES.right_speed_sensor),
            contact=(adr(NAMES.left_contact_sensor, CONTACT_DIM), adr(NAMES.right_contact_sensor, CONTACT_DIM)),
            contact_point=(adr(NAMES.left_contact_point_sensor, CONTACT_POINT_DIM),
                           adr(NAMES.right_contact_point_sensor, CONTACT_POINT_DIM)),
            wheel_centre=(adr(NAMES.left_wheel_centre_sensor, FRAME_DIM), adr(NAMES.right_wheel_centre_sensor, FRAME_DIM)),
            wheel_linvel=(adr(NAMES.left_wheel_linvel_sensor, FRAME_DIM), adr(NAMES.right_wheel_linvel_sensor, FRAME_DIM)),
            wheel_angvel=(adr(NAMES.left_wheel_angvel_sensor, FRAME_DIM), adr(NAMES.right_wheel_angvel_sensor, FRAME_DIM)),
            nsensordata=int(model.nsensordata),
        )

    @property
    def quat_values(self) -> slice:
        """sensordata[quat_values]: the quaternion [w, x, y, z]."""
        return slice(self.quat, self.quat + QUAT_DIM)

    @property
    def gyro_values(self) -> slice:
        """sensordata[gyro_values]: the gyro's (ω_x, ω_y, ω_z) [rad/s]."""
        return slice(self.gyro, self.gyro + GYRO_DIM)

    @property
    def axle_xy_values(self) -> slice:
        """sensordata[axle_xy_values]: the axle midpoint's world (x, y) on the floor plane [m]."""
        return slice(self.axle, self.axle + FLOOR_DIM)


def state_index(layout: SensorLayout) -> NDArray[np.intp]:
    """What `_sensordata.sense` reads of sensordata: where the quaternion, gyro, axle position, left and
    right hinge angles and speeds start (7,)."""
    return np.array([layout.quat, layout.gyro, layout.axle, layout.phi_l, layout.phi_r, layout.dphi_l, layout.dphi_r],
                    dtype=np.intp)


def contact_index(layout: SensorLayout) -> NDArray[np.intp]:
    """What `_sensordata.contacts` reads of sensordata, per wheel (left, right) (2, 5): where its
    contact force, contact point and normal, collider centre, linear and angular velocity start."""
    return np.array([[layout.contact[w], layout.contact_point[w], layout.wheel_centre[w], layout.wheel_linvel[w],
                      layout.wheel_angvel[w]] for w in range(2)], dtype=np.intp)


def wheel_contacts(sd: Vector, layout: SensorLayout) -> Vector:
    """Each wheel's contact (2, 3) from one robot's sensordata `sd` (nsensordata,): rows left, right;
    columns the normal force, |tangential| force [N] (zeros without a contact) and the sliding speed
    [m/s] of the wheel's material point at MuJoCo's contact point p_c, v_c = v_g + ω × (p_c − p_g)
    (v_g, ω: the collider's linear and angular velocity at its centre p_g) less its component along
    the contact normal (the floor does not move); 0 without a contact (the sensor's normal is zero).
    The arithmetic is `_sensordata.contacts`', the one the plants use."""
    out = np.empty((1, 2, CONTACT_DIM))
    _sensordata.contacts(np.asarray(sd, dtype=np.float64), None, contact_index(layout), out)
    return out[0]


def wrap_angle(a: float) -> float:
    """Angle wrapped into [−π, π)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def heading_roll_pitch(quat: Vector) -> tuple[float, float, float]:
    """(ψ, φ, θ) of a unit quaternion [w, x, y, z] with R = Rz(ψ) Rx(φ) Ry(θ).

    ψ ∈ (−π, π] from the axle direction y_b = (−sψ cφ, cψ cφ, sφ); θ ∈ (−π, π] from the body
    axis z_b = Rz(ψ) (sθ, −sφ cθ, cφ cθ): θ = atan2(cφ f·z_b, e_z·z_b), f = (cψ, sψ, 0).
    The arithmetic is `_sensordata`'s, the one `StateSensor` reads with.
    """
    w, x, y, z = (float(v) for v in quat)
    return _sensordata.heading_roll_pitch(w, x, y, z)


class StateSensor:
    """Reads the paper state from the named sensors of a MuJoCo model (see models/twir.xml)."""

    def __init__(self, model: mujoco.MjModel, params: Params) -> None:
        self._layout = L = SensorLayout.of(model)
        self._index = state_index(L)
        self._radius = np.array([params.r])
        self._psi = np.zeros(1)  # the last heading read [rad], unwrapped from it
        self._xy = np.empty((1, FLOOR_DIM))  # the kernel's axle output (position_xy reads the data itself)
        self._axle_xy = L.axle_xy_values

    @property
    def layout(self) -> SensorLayout:
        """Where the sensors this reads (and the model's other named sensors) are in sensordata."""
        return self._layout

    def reset(self, psi0: float) -> None:
        """Start unwrapping the heading at ψ0 [rad] (the heading the robot was placed at)."""
        self._psi[0] = psi0

    def read(self, data: mujoco.MjData) -> Vector:
        """Paper state from `data.sensordata` (valid after mj_forward or mj_step), shape (6,):
        θ, φ, ψ from the quaternion (`heading_roll_pitch`), ψ unwrapped from the last reading;
        ω_b = ψ̇ (−sθ cφ, sφ, cθ cφ) + φ̇ (cθ, 0, sθ) + θ̇ (0, 1, 0) solved for ψ̇ and θ̇; x and ẋ
        by odometry, r (½(φ_L + φ_R) + θ) (module docstring). One call of `_sensordata.sense`."""
        x = np.empty(NX)  # one robot's row, 1-D
        _sensordata.sense(data.sensordata, None, self._index, self._radius, self._psi, x, self._xy)
        return x

    def axle_xy(self, data: mujoco.MjData) -> Vector:
        """World position of the axle's midpoint on the floor plane [m], shape (2,)."""
        return np.array(data.sensordata[self._axle_xy])


def imu_frame(model: mujoco.MjModel) -> tuple[Vector, Vector] | None:
    """The imu site's position [m] and quaternion in the chassis body frame, or None where the chassis
    frame is the paper frame itself (models/twir.xml: the site at the origin, unrotated). An
    imported MJCF (`plants.mjcf_import`) keeps its own chassis frame and carries the paper frame
    (axle midpoint; x forward, y left, z up) on this site."""
    site = model.site(NAMES.imu_site)
    pos, quat = np.array(site.pos, dtype=float), np.array(site.quat, dtype=float)
    if not pos.any() and quat[0] == 1.0 and not quat[1:].any():
        return None
    return pos, quat


def embed_state(model: mujoco.MjModel, params: Params, x: Vector, height: float) -> tuple[Vector, Vector]:
    """qpos, qvel placing the robot at paper state `x`, rolling without slip, axle at `height`.

    The axle midpoint starts at x·(cos ψ, sin ψ) in the world, so that odometry reads x. Where the
    chassis frame is not the paper frame (`imu_frame`), the paper frame (the imu site) is placed
    so, and the chassis body follows it (`_embed_through_site`).
    """
    frame = imu_frame(model)
    if frame is not None:
        return _embed_through_site(model, params, x, height, *frame)
    root = model.joint(NAMES.root_joint)
    qadr, vadr = int(root.qposadr[0]), int(root.dofadr[0])
    qadr_l = int(model.joint(NAMES.left_wheel).qposadr[0])
    qadr_r = int(model.joint(NAMES.right_wheel).qposadr[0])
    vadr_l = int(model.joint(NAMES.left_wheel).dofadr[0])
    vadr_r = int(model.joint(NAMES.right_wheel).dofadr[0])
    pos, th, psi, dx, dth, dpsi = (x[i] for i in S)
    r, d = params.r, params.d
    qpos = model.qpos0.copy()
    qvel = np.zeros(model.nv)
    heading = np.array([math.cos(psi), math.sin(psi), 0.0])
    qpos[qadr : qadr + 3] = pos * heading + np.array([0.0, 0.0, height])
    quat = np.empty(4)
    qz = np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])
    qy = np.array([math.cos(th / 2), 0.0, math.sin(th / 2), 0.0])
    mujoco.mju_mulQuat(quat, qz, qy)
    qpos[qadr + 3 : qadr + 7] = quat
    qpos[qadr_l] = qpos[qadr_r] = pos / r - th
    # Velocities: axle along the heading; ω_world = ψ̇ e_z + θ̇ e_left, expressed in the body frame.
    qvel[vadr : vadr + 3] = dx * heading
    left = np.array([-math.sin(psi), math.cos(psi), 0.0])
    omega_world = dpsi * np.array([0.0, 0.0, 1.0]) + dth * left
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    qvel[vadr + 3 : vadr + 6] = rot.reshape(3, 3).T @ omega_world
    qvel[vadr_l] = (dx - d * dpsi / 2) / r - dth
    qvel[vadr_r] = (dx + d * dpsi / 2) / r - dth
    return qpos, qvel


def _embed_through_site(
    model: mujoco.MjModel, params: Params, x: Vector, height: float, site_pos: Vector, site_quat: Vector
) -> tuple[Vector, Vector]:
    """embed_state for a chassis whose frame differs from the paper frame: the imu site (position
    `site_pos` [m], orientation `site_quat` in the chassis frame) takes the pose and velocity the
    chassis frame takes in models/twir.xml; the chassis origin o follows, q_body = q_paper q_site⁻¹,
    o = a − R_body s, v_o = v_a + ω × (o − a) (the free joint's linear velocity is the origin's)."""
    root = model.joint(NAMES.root_joint)
    qadr, vadr = int(root.qposadr[0]), int(root.dofadr[0])
    wheels = [model.joint(name) for name in (NAMES.left_wheel, NAMES.right_wheel)]
    pos, th, psi, dx, dth, dpsi = (x[i] for i in S)
    r, d = params.r, params.d
    qpos = model.qpos0.copy()
    qvel = np.zeros(model.nv)
    heading = np.array([math.cos(psi), math.sin(psi), 0.0])
    q_paper, q_body, site_inv = np.empty(4), np.empty(4), np.empty(4)
    mujoco.mju_mulQuat(q_paper, np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)]),
                       np.array([math.cos(th / 2), 0.0, math.sin(th / 2), 0.0]))
    mujoco.mju_negQuat(site_inv, site_quat)
    mujoco.mju_mulQuat(q_body, q_paper, site_inv)
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, q_body)
    R = rot.reshape(3, 3)
    arm = -(R @ site_pos)  # from the axle midpoint to the chassis origin, world [m]
    qpos[qadr : qadr + 3] = pos * heading + np.array([0.0, 0.0, height]) + arm
    qpos[qadr + 3 : qadr + 7] = q_body
    left = np.array([-math.sin(psi), math.cos(psi), 0.0])
    omega_world = dpsi * np.array([0.0, 0.0, 1.0]) + dth * left
    qvel[vadr : vadr + 3] = dx * heading + np.cross(omega_world, arm)
    qvel[vadr + 3 : vadr + 6] = R.T @ omega_world
    wl, wr = (int(w.qposadr[0]) for w in wheels)
    qpos[wl] = qpos[wr] = pos / r - th
    vl, vr = (int(w.dofadr[0]) for w in wheels)
    qvel[vl] = (dx - d * dpsi / 2) / r - dth
    qvel[vr] = (dx + d * dpsi / 2) / r - dth
    return qpos, qvel
