"""What a live run looks like: the decorations of `twir view` and the environments' rgb_array frames.

Drawn (both): the robot as MuJoCo simulates it, the reference as `twir render` draws it
(setpoint: a target disc and an arrow at the desired heading; trajectory: the path on the floor
and a marker at the current reference point), and the observer at work: above each wheel a bar
of the estimate d̂ (blue) beside one of the true input disturbance d (orange), BAR_SCALE m per
N·m, upwards for a positive torque.

Built on `twir render`'s pieces: the backend selection and renderer (`twir_mj.output.gl_backend`),
the robot's pose, the follow camera and the reference decorations (`twir_mj.output.scene`), the
overlay text (`twir_mj.output.overlay`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.state import S
from twir_mj.output.gl_backend import open_renderer, select_backend
from twir_mj.output.overlay import draw_overlay, draws_greek, overlay_text_size
from twir_mj.output.scene import (
    FOLLOW_CAMERA, RobotPose, add_segment, aim_follow_camera, camera_names, draw_reference, follow_camera, path_points,
)
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.robot import scenario_model, true_params

__all__ = ["LiveScene", "OffscreenView", "BAR_SCALE"]

Array = NDArray[np.float64]

BAR_SCALE = 0.25
"""[m per N·m] length of the d̂ and d bars above the wheels."""


class LiveScene:
    """The reference and the estimate of one run, drawn into an `mujoco.MjvScene` each frame.

    Args:
        scenario: the run's scenario (its reference is sampled at every control instant once).
    """

    def __init__(self, scenario: Scenario) -> None:
        from twir_mj.output.plots import is_trajectory

        self.params = true_params(scenario)
        n = scenario.steps
        self.times = np.arange(n + 1) * scenario.control_period
        reference = scenario.reference.build()
        samples = [reference(float(t)) for t in self.times]
        self.x_ref = np.array([s.x for s in samples])
        self.dx_ref = np.array([s.dx for s in samples])
        self.trajectory = is_trajectory({"x_ref": self.x_ref, "dx_ref": self.dx_ref})
        self.path: Array | None = None
        self.path_pts: Array | None = None
        self._start: Array | None = None

    def start(self, pos_xy0: Array) -> None:
        """The robot starts at pos_xy0 [m]: the trajectory's floor path is drawn from there."""
        from twir_mj.output.plots import reference_path_xy

        start = np.asarray(pos_xy0, dtype=float)
        if self._start is not None and np.array_equal(start, self._start):
            return
        self._start = start.copy()
        if self.trajectory:
            self.path = reference_path_xy(self.times, self.x_ref, self.dx_ref, start)
            self.path_pts = path_points(self.path)

    def aim(self, cam: Any, x: Array, x_ref: Array, pos_xy: Array) -> None:
        """Point a free camera at the robot (and, for a setpoint, half-way to the target), as
        `twir render`'s follow camera does."""
        aim_follow_camera(cam, x, x_ref, pos_xy, self.params.l, self.trajectory)

    def follow_camera(self) -> Any:
        """A free camera set as `twir render`'s "follow" camera."""
        return follow_camera(self.trajectory)

    def decorate(
        self, scene: Any, k: int, x: Array, x_ref: Array, pos_xy: Array, d_hat: Array | None = None, d_true: Array | None = None
    ) -> None:
        """Add the reference at control instant k, and the d̂ / d bars, to `scene`."""
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(pos_xy))):
            return
        k = int(min(max(k, 0), len(self.times) - 1))
        draw_reference(scene, k, x, x_ref, pos_xy, self.path_pts, self.path)
        if d_hat is not None:
            self._bars(scene, x, pos_xy, d_hat, d_true)

    def _bars(self, scene: Any, x: Array, pos_xy: Array, d_hat: Array, d_true: Array | None) -> None:
        p = self.params
        psi = float(x[S.PSI])
        heading = np.array([math.cos(psi), math.sin(psi), 0.0])
        left = np.array([-math.sin(psi), math.cos(psi), 0.0])
        base_z = 2 * p.l + 0.12
        for w, side in enumerate((1.0, -1.0)):  # left wheel at +d/2 along the axle
            hub = np.array([pos_xy[0], pos_xy[1], base_z]) + side * (p.d / 2) * left
            for value, offset, width, rgba in (
                (d_hat[w], 0.0, 0.008, (0.2, 0.45, 1.0, 0.95)),
                (None if d_true is None else d_true[w], 0.025, 0.004, (1.0, 0.55, 0.1, 0.95)),
            ):
                if value is None or not math.isfinite(value):
                    continue
                a = hub + offset * heading
                b = a + np.array([0.0, 0.0, BAR_SCALE * float(value)])
                if np.allclose(a, b):
                    b = a + np.array([0.0, 0.0, 1e-4])
                add_segment(scene, a, b, width, rgba)


class OffscreenView:
    """Frames (H×W×3 uint8) of a robot of the Gymnasium environment, rendered off-screen with
    `twir render`'s backend selection and scene: a MuJoCo plant's (`MujocoPlant`) own model and data
    as they are; any other plant's state (the analytic one's) posed on the robot model as
    `twir render` poses a log.

    Call `twir_mj.output.gl_backend.select_backend()` before mujoco is first imported (the
    environment does, when it is made with render_mode="rgb_array")."""

    def __init__(self, scenario: Scenario, plant: Any, width: int = 480, height: int = 360, camera: str = "follow") -> None:
        select_backend()
        import mujoco

        from twir_mj.output.render import VideoOptions
        from twir_mj.plants.mujoco_plant import MujocoPlant

        self.scenario = scenario
        self.live = LiveScene(scenario)
        self.params = true_params(scenario)
        self._pose: RobotPose | None = None  # None: the plant's own data are drawn as they are
        if isinstance(plant, MujocoPlant):
            self.model, self.data = plant.model, plant.data
        else:
            self.model = scenario_model(scenario, self.params)
            self.data, self._pose = mujoco.MjData(self.model), RobotPose.of(self.model)
        options = VideoOptions(camera=camera, width=width, height=height)
        options.validate(camera_names(self.model))
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self.renderer = open_renderer(self.model, height, width)
        self.follow = camera == FOLLOW_CAMERA
        self.camera: Any = self.live.follow_camera() if self.follow else camera
        self.text_size = overlay_text_size(height)
        self.greek = draws_greek(self.text_size)

    def frame(self, k: int, t: float, x: Array, x_ref: Array, pos_xy: Array, d_hat: Array, d_true: Array) -> NDArray[np.uint8]:
        """The frame at control instant k (t [s]) of a robot at true state x and floor position pos_xy [m]."""
        if k == 0:
            self.live.start(pos_xy)
        finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(pos_xy)))
        if self._pose is not None and finite:
            self._pose.apply(self.model, self.data, self.params, x, pos_xy)
        if self.follow and finite:
            self.live.aim(self.camera, x, x_ref, pos_xy)
        self.renderer.update_scene(self.data, camera=self.camera)
        self.live.decorate(self.renderer.scene, k, x, x_ref, pos_xy, d_hat, d_true)
        img = self.renderer.render()
        draw_overlay(img, float(t), x, d_hat, self.text_size, self.greek)
        return img

    def close(self) -> None:
        """Free the renderer's GL context."""
        self.renderer.close()
