"""Build the MuJoCo model of the TWIR for any parameter set, from models/scene.xml via MjSpec.

The XML holds the structure (bodies, joints, colliders, sensors, cameras); this module writes
every physical quantity from a Params object into the spec before compiling, so the nominal
and the perturbed (case 3) robots come from the same file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from twir_mj.model.params import DEFAULT_FRICTION, PAPER, Params
from twir_mj.resources import models_dir

__all__ = ["DEFAULT_FRICTION", "MODELS_DIR", "NAMES", "ROBOT_XML", "SCENE_XML", "Names", "build_model", "build_spec"]

MODELS_DIR = models_dir()
SCENE_XML = MODELS_DIR / "scene.xml"
ROBOT_XML = MODELS_DIR / "twir.xml"

# Visual proportions relative to the parameters (appearance only: visual geoms carry no mass).
_TYRE_HALF_WIDTH_PER_RADIUS = 0.25
_CHASSIS_HALF_DEPTH = 0.03  # [m]



@dataclass(frozen=True, slots=True)
class Names:
    """Names of the MJCF elements the simulator refers to (one place, no string literals elsewhere)."""

    chassis: str = "chassis"
    root_joint: str = "root"
    left_wheel: str = "left_wheel"
    right_wheel: str = "right_wheel"
    imu_site: str = "imu"
    com_site: str = "com"
    floor: str = "floor"
    keyframe: str = "upright"
    track_camera: str = "track"
    quat_sensor: str = "chassis_quat"
    gyro_sensor: str = "chassis_gyro"
    axle_pos_sensor: str = "axle_pos"
    axle_linvel_sensor: str = "axle_linvel"
    left_angle_sensor: str = "left_wheel_angle"
    right_angle_sensor: str = "right_wheel_angle"
    left_speed_sensor: str = "left_wheel_speed"
    right_speed_sensor: str = "right_wheel_speed"
    left_contact_sensor: str = "left_wheel_contact"
    right_contact_sensor: str = "right_wheel_contact"
    left_contact_point_sensor: str = "left_wheel_contact_point"
    right_contact_point_sensor: str = "right_wheel_contact_point"
    left_wheel_centre_sensor: str = "left_wheel_centre"
    right_wheel_centre_sensor: str = "right_wheel_centre"
    left_wheel_linvel_sensor: str = "left_wheel_linvel"
    right_wheel_linvel_sensor: str = "right_wheel_linvel"
    left_wheel_angvel_sensor: str = "left_wheel_angvel"
    right_wheel_angvel_sensor: str = "right_wheel_angvel"

    def wheel_collision(self, wheel: str) -> str:
        return f"{wheel}_collision"

    def wheel_visual(self, wheel: str) -> str:
        return f"{wheel}_visual"


NAMES = Names()


def build_spec(
    p: Params = PAPER, scene: Path = SCENE_XML, *, friction: float = DEFAULT_FRICTION
) -> mujoco.MjSpec:
    """The MjSpec of `scene` with every mass, inertia, length and damping taken from `p`.

    Chassis: mass M, CoM l above the axle, principal inertia (I1, I2, I3) about the CoM.
    Wheels: mass m at ±d/2 on the axle, inertia J about the axle (y) and K about x and z,
    collider and visual radius r, joint damping C (the paper's viscous friction, eq. 1–3).
    Wheel and floor get the sliding friction coefficient `friction` (MuJoCo takes the larger).
    """
    spec = mujoco.MjSpec.from_file(str(scene))
    chassis = spec.body(NAMES.chassis)
    chassis.pos = [0.0, 0.0, p.r]
    chassis.mass = p.M
    chassis.ipos = [0.0, 0.0, p.l]
    chassis.inertia = [p.I1, p.I2, p.I3]
    half_height = p.l  # the visual box spans the axle to 2l, centred on the CoM
    half_width = max(p.d / 2 - 2 * _TYRE_HALF_WIDTH_PER_RADIUS * p.r, 0.2 * p.d)
    for geom_name in ("chassis_visual", "chassis_collision"):
        geom = spec.geom(geom_name)
        geom.size = [_CHASSIS_HALF_DEPTH, half_width, half_height]
        geom.pos = [0.0, 0.0, p.l]
    spec.site(NAMES.com_site).pos = [0.0, 0.0, p.l]
    for wheel, side in ((NAMES.left_wheel, 1.0), (NAMES.right_wheel, -1.0)):
        body = spec.body(wheel)
        body.pos = [0.0, side * p.d / 2, 0.0]
        body.mass = p.m
        body.inertia = [p.K, p.J, p.K]
        joint = spec.joint(wheel)
        joint.damping = [p.C, 0.0, 0.0]
        collider = spec.geom(NAMES.wheel_collision(wheel))
        collider.size = [p.r, 0.0, 0.0]
        collider.friction = [friction, *collider.friction[1:]]
        spec.geom(NAMES.wheel_visual(wheel)).size = [p.r, _TYRE_HALF_WIDTH_PER_RADIUS * p.r, 0.0]
    floor = spec.geom(NAMES.floor)
    floor.friction = [friction, *floor.friction[1:]]
    key = spec.key(NAMES.keyframe)
    qpos = np.array(key.qpos)
    qpos[2] = p.r
    key.qpos = qpos
    return spec


def build_model(
    p: Params = PAPER, scene: Path = SCENE_XML, *, friction: float = DEFAULT_FRICTION
) -> mujoco.MjModel:
    """Compile the MuJoCo model of the robot with parameters `p` (see build_spec)."""
    return build_spec(p, scene, friction=friction).compile()
