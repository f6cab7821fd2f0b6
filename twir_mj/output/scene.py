"""What a rendered frame shows besides MuJoCo's own scene: the robot posed from a paper state, the
follow camera, and the reference drawn on the floor, as decoration geoms of a `mujoco.MjvScene`.

The reference: a setpoint is a target disc the remaining distance x_d − x ahead along the current
heading, with an arrow at the desired heading ψ_d; a trajectory is its path on the floor and a
marker at the current reference point. Shared by `twir render` (`twir_mj.output.render`), the
Gymnasium environments' frames and `twir view` (`twir_mj.output.frames`). Importing this module
loads no MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.state import S

__all__ = [
    "FOLLOW_CAMERA", "REFERENCE_Z", "PATH_POINTS", "camera_names", "add_geom", "add_segment", "setpoint_xy",
    "path_points", "draw_reference", "follow_camera", "aim_follow_camera", "RobotPose",
]

Array = NDArray[np.float64]

FOLLOW_CAMERA = "follow"
"""A free camera looking at the robot from behind-left, following its position (not its heading)."""
REFERENCE_Z = 0.002
"""[m] height above the floor of the drawn setpoint disc and reference path."""
PATH_POINTS = 160
"""About how many points of the reference path are drawn (the path thinned to every n-th sample)."""

_TARGET_RGBA = (0.95, 0.3, 0.2, 0.8)
_ARROW_RGBA = (0.95, 0.8, 0.2, 1.0)
_PATH_RGBA = (0.95, 0.8, 0.2, 0.9)
_MARKER_RGBA = (0.95, 0.3, 0.2, 0.9)


def camera_names(model: Any) -> tuple[str, ...]:
    """The names of the cameras of a `mujoco.MjModel` (models/twir.xml: "track", "side", …)."""
    return tuple(model.camera(i).name for i in range(model.ncam))


def _next_geom(scene: Any, gtype: int, size: Any, pos: Any, mat: Any, rgba: Any) -> Any:
    """Initialise and claim the next free geom of `scene` (a decoration, its own segment), or None."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g, gtype, np.asarray(size, float), np.asarray(pos, float), np.asarray(mat, float).ravel(), np.asarray(rgba, np.float32)
    )
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    g.segid = scene.ngeom  # its own segment (objid −1: not a model object)
    scene.ngeom += 1
    return g


def add_geom(scene: Any, gtype: int, size: Any, pos: Any, mat: Any, rgba: Any) -> None:
    """Add one decoration geom to `scene` (a `mujoco.MjvScene`): type `gtype` (an mjtGeom), MuJoCo's
    `size` [m], centre `pos` [m] (world frame), orientation `mat` (3×3), colour `rgba` (0…1).
    Nothing when the scene is full."""
    _next_geom(scene, gtype, size, pos, mat, rgba)


def add_segment(scene: Any, a: Any, b: Any, width: float, rgba: Any) -> None:
    """Add a capsule from point `a` to point `b` [m] (world frame) of radius `width` [m] and colour
    `rgba` (0…1) to `scene` as a decoration geom. Nothing when the scene is full."""
    import mujoco

    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    g = _next_geom(scene, capsule, np.zeros(3), np.zeros(3), np.eye(3), rgba)
    if g is not None:
        mujoco.mjv_connector(g, capsule, width, np.asarray(a, float), np.asarray(b, float))


def setpoint_xy(x: Array, x_ref: Array, pos_xy: Array) -> Array:
    """Where a setpoint lies on the floor [m]: the remaining distance x_d − x [m] ahead of the
    robot's floor position `pos_xy` [m] along its heading ψ [rad] (x, x_ref: paper states)."""
    psi = x[S.PSI]
    return pos_xy + (x_ref[S.X] - x[S.X]) * np.array([math.cos(psi), math.sin(psi)])


def path_points(path: Array) -> Array:
    """The points of a reference path (N×2 [m]) drawn as segments: every n-th, about PATH_POINTS."""
    return path[:: max(1, len(path) // PATH_POINTS)]


def draw_reference(
    scene: Any, k: int, x: Array, x_ref: Array, pos_xy: Array, path_pts: Array | None, path: Array | None,
    z: float = REFERENCE_Z,
) -> None:
    """Add the reference at sample `k` to `scene` as decoration geoms.

    Without a `path` (a setpoint): a target disc at `setpoint_xy(x, x_ref, pos_xy)` and an arrow
    at the desired heading ψ_d. With one (N×2 floor positions [m], a trajectory): segments through
    `path_pts` (`path_points(path)`) and a marker at path[k]. `z` [m]: height of disc and path.
    """
    import mujoco

    if path is None:  # setpoint: target disc the remaining distance ahead, arrow at ψ_d
        target = setpoint_xy(x, x_ref, pos_xy)
        c = np.array([target[0], target[1], z])
        add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [0.06, 0.001, 0], c, np.eye(3), _TARGET_RGBA)
        tip = c + 0.25 * np.array([math.cos(x_ref[S.PSI]), math.sin(x_ref[S.PSI]), 0.0])
        add_segment(scene, c, tip, 0.008, _ARROW_RGBA)
        return
    assert path_pts is not None
    for a, b in zip(path_pts[:-1], path_pts[1:]):
        add_segment(scene, [a[0], a[1], z], [b[0], b[1], z], 0.006, _PATH_RGBA)
    q = path[k]
    add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.03, 0, 0], [q[0], q[1], 0.03], np.eye(3), _MARKER_RGBA)


def follow_camera(trajectory: bool) -> Any:
    """A free `mujoco.MjvCamera` set as the "follow" camera: a 3/4 view from behind-right (+x runs
    to the right of the frame), 22° down, 2.2 m away (2.6 m for a trajectory)."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = 2.6 if trajectory else 2.2
    cam.azimuth = 60.0
    cam.elevation = -22.0
    return cam


def aim_follow_camera(cam: Any, x: Array, x_ref: Array, pos_xy: Array, height: float, trajectory: bool) -> None:
    """Point the follow camera at the robot at floor position `pos_xy` [m], `height` [m] above the
    floor; for a setpoint, half-way to its target, to keep the target in view."""
    centre = np.asarray(pos_xy, dtype=float)
    if not trajectory:
        centre = 0.5 * (centre + setpoint_xy(x, x_ref, pos_xy))
    cam.lookat[:] = [centre[0], centre[1], height]


@dataclass(frozen=True)
class RobotPose:
    """Poses the robot model (models/twir.xml, or an imported MJCF) from a paper state x and a floor position, as
    `twir render` replays a log: qpos from `sensing.embed_state`, the root at pos_xy, the wheels
    turned by their own odometry, φ_{L,R} = (x ∓ d ψ / 2) / r − θ; velocities zero."""

    root: int
    """qpos address of the root joint (its x, y first)."""
    wheel_left: int
    """qpos address of the left wheel's hinge."""
    wheel_right: int
    """qpos address of the right wheel's hinge."""
    through_site: bool = False
    """The chassis frame is not the paper frame (an imported MJCF: `sensing.imu_frame`): the axle
    midpoint, not the chassis origin, is put at pos_xy."""

    @classmethod
    def of(cls, model: Any) -> "RobotPose":
        """The qpos addresses of `model`'s root and wheel joints."""
        from twir_mj.plants.mjcf import NAMES
        from twir_mj.plants.sensing import imu_frame

        def address(joint: str) -> int:
            return int(model.joint(joint).qposadr[0])

        through_site = imu_frame(model) is not None
        return cls(address(NAMES.root_joint), address(NAMES.left_wheel), address(NAMES.right_wheel), through_site)

    def apply(self, model: Any, data: Any, params: Any, x: Array, pos_xy: Sequence[float]) -> None:
        """Set `data`'s qpos for state x at floor position `pos_xy` [m], zero its qvel, and compute
        the kinematics, centres of mass and camera/light poses a frame needs."""
        import mujoco

        from twir_mj.plants.sensing import embed_state

        qpos, _ = embed_state(model, params, x, params.r)
        if self.through_site:  # embed_state put the axle midpoint at x (cos ψ, sin ψ): move it to pos_xy
            qpos[self.root : self.root + 2] += np.asarray(pos_xy, float) - x[S.X] * np.array([math.cos(x[S.PSI]), math.sin(x[S.PSI])])
        else:
            qpos[self.root : self.root + 2] = pos_xy
        qpos[self.wheel_left] = (x[S.X] - params.d * x[S.PSI] / 2) / params.r - x[S.THETA]
        qpos[self.wheel_right] = (x[S.X] + params.d * x[S.PSI] / 2) / params.r - x[S.THETA]
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_camlight(model, data)
