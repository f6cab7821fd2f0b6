"""Off-screen video of a run: `twir render SCENARIO.yaml -o FILE.mp4|FILE.gif`, a contact sheet of
stills (`twir render SCENARIO -o FILE.png --frames N`) and `twir run ... --video`.

The simulation runs first (either plant); the video is a replay of its log: for each video frame
the robot's qpos is rebuilt from the logged paper state x (N×6) and floor position pos_xy (N×2)
with `sensing.embed_state`, so the analytic plant renders exactly like the MuJoCo one. The wheels
are turned by their own odometry, φ_{L,R} = (x ∓ d ψ / 2) / r − θ.

This module holds the options, the replay (`render_frames`) and the checks made before any run;
its parts, whose public names it also provides:
- `twir_mj.output.gl_backend`: headless OpenGL through MuJoCo's public API only (`select_backend`
  probes egl, then osmesa, before mujoco is imported; BackendError, exit 2, says what to install);
- `twir_mj.output.scene`: the robot posed from a state, the follow camera ("follow", default; or
  any camera of models/twir.xml, e.g. "track", "side"), the reference added to `Renderer.scene`
  as decoration geoms (setpoint: a target disc with an arrow at the desired heading, placed the
  remaining distance ahead along the current heading; trajectory: the reference path on the floor
  and a marker at the current reference point);
- `twir_mj.output.overlay`: a small text overlay (time, θ, ψ, d̂) drawn by Pillow with its built-in
  scalable font (labels spelled out in ASCII where that font lacks the glyphs);
- `twir_mj.output.video_files`: the mp4, GIF and PNG contact sheet written from the frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import UsageError
from twir_mj.output.gl_backend import BACKENDS, INSTALL_HINT, BackendError, open_renderer, probe_backend, select_backend
from twir_mj.output.overlay import (
    draw_overlay, draw_text, draws_greek, has_glyphs, overlay_font, overlay_lines, overlay_text_size,
)
from twir_mj.output.plots import is_trajectory, reference_path_xy
from twir_mj.output.scene import (
    FOLLOW_CAMERA, RobotPose, aim_follow_camera, camera_names, draw_reference, follow_camera, path_points,
)
from twir_mj.output.video_files import (
    GIF_MAX_FPS, MAX_SHEET_FRAMES, MAX_SHEET_PIXELS, OUTPUT_SUFFIXES, SHEET_MAX_COLUMNS, contact_sheet, sheet_columns,
    sheet_times, write_sheet, write_video,
)
from twir_mj.progress import progress_bar
from twir_mj.sim.robot import scenario_model, true_params

__all__ = [
    "BackendError",
    "select_backend",
    "probe_backend",
    "VideoOptions",
    "frame_times",
    "render_frames",
    "write_video",
    "render_result",
    "check_video",
    "check_render_output",
    "sheet_times",
    "contact_sheet",
    "write_sheet",
    "sheet_columns",
    "OUTPUT_SUFFIXES",
    "MAX_SHEET_FRAMES",
    "MAX_SHEET_PIXELS",
    "GIF_MAX_FPS",
    "SHEET_MAX_COLUMNS",
    "overlay_font",
    "overlay_lines",
    "draw_text",
    "has_glyphs",
    "FOLLOW_CAMERA",
    "INSTALL_HINT",
    "BACKENDS",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class VideoOptions:
    """How to render: camera name, frame size [px], frame rate [1/s], quality ("high" or "fast")."""

    camera: str = FOLLOW_CAMERA
    width: int = 640
    height: int = 480
    fps: float = 30.0
    quality: str = "high"  # "fast": no shadows, no multisampling (about 3× cheaper on CPU)
    overlay: bool = True

    def validate(self, camera_names: tuple[str, ...] = (), flag: str = "--") -> None:
        """Raise UsageError naming the option (flag prefix `flag`, e.g. "--video-") on a bad value."""
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise UsageError(f"{flag}width/{flag}height: expected 16…4096 pixels (got {self.width}×{self.height})")
        if self.width % 2 or self.height % 2:
            raise UsageError(f"{flag}width/{flag}height: expected even numbers for H.264 (got {self.width}×{self.height})")
        if not (1 <= self.fps <= 240) or not math.isfinite(self.fps):
            raise UsageError(f"{flag}fps: expected 1…240 frames per second (got {self.fps})")
        if self.quality not in ("high", "fast"):
            raise UsageError(f"{flag}quality: expected high or fast (got {self.quality!r})")
        names = (FOLLOW_CAMERA, *camera_names)
        if camera_names and self.camera not in names:
            raise UsageError(f"{flag}camera: expected one of {', '.join(names)} (got {self.camera!r})")


def frame_times(t_end: float, fps: float) -> Array:
    """Video frame instants [s], 0, 1/fps, … up to t_end."""
    n = int(math.floor(t_end * fps + 1e-9)) + 1
    return np.arange(n) / fps


def _frame_rows(log: Mapping[str, Array], times: Array) -> NDArray[np.int_]:
    """The logged row each frame instant shows: the nearest one, or, past a diverged run's last
    finite pose (a non-finite row of x, pos_xy or d_hat), that pose."""
    t, x, pos_xy, d_hat = log["t"], log["x"], log["pos_xy"], log["d_hat"]
    Ts = float(t[1] - t[0]) if len(t) > 1 else 1.0
    rows = np.minimum(np.rint(times / Ts).astype(int), len(t) - 1)
    finite = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(pos_xy), axis=1) & np.all(np.isfinite(d_hat), axis=1)
    last_finite = np.maximum.accumulate(np.where(finite, np.arange(len(t)), 0))
    return last_finite[rows]


def render_frames(
    log: Mapping[str, Array],
    params: Any,
    *,
    options: VideoOptions = VideoOptions(),
    friction: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    segmentation: bool = False,
    times: Sequence[float] | None = None,
    model: Any = None,
) -> Iterator[NDArray]:
    """Frames (H×W×3 uint8) replaying a run's log (arrays t, x, x_ref, dx_ref, d_hat, pos_xy).

    With segmentation=True, yields instead MuJoCo's segmentation images (H×W×2 int32: object id,
    object type; −1 for the background and the reference markers), without overlay.

    Args:
        log: the run's arrays (SimResult.arrays() or log.npz).
        params: the plant's parameters (the robot is drawn with them).
        options: camera, size, rate, quality, overlay.
        progress: called as progress(done_frames, total_frames).
        times: the frame instants [s] (default: 0, 1/fps, … up to the log's end); each frame
            shows the logged row nearest to its instant.
        model: the compiled MuJoCo model to draw (default: `build_model(params)`); it is changed
            (offscreen size, quality), so pass one of your own.
    """
    select_backend()  # before mujoco is imported: it reads MUJOCO_GL then
    import mujoco

    if model is None:
        from twir_mj.plants.mjcf import build_model

        model = build_model(params) if friction is None else build_model(params, friction=friction)
    options.validate(camera_names(model))
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, options.width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, options.height)
    if options.quality == "fast":
        model.vis.quality.offsamples = 0
    data = mujoco.MjData(model)
    t, x, pos_xy, d_hat = log["t"], log["x"], log["pos_xy"], log["d_hat"]
    x_ref, dx_ref = log["x_ref"], log["dx_ref"]
    times = frame_times(float(t[-1]), options.fps) if times is None else np.asarray(times, dtype=float)
    rows = _frame_rows(log, times)
    pose = RobotPose.of(model)
    trajectory = is_trajectory(log)
    path = reference_path_xy(t, x_ref, dx_ref, pos_xy[0]) if trajectory else None
    path_pts = path_points(path) if path is not None else None
    text_size = overlay_text_size(options.height)
    greek = draws_greek(text_size)

    renderer = open_renderer(model, options.height, options.width)
    if segmentation:
        renderer.enable_segmentation_rendering()
    scene_option = mujoco.MjvOption()
    follow = options.camera == FOLLOW_CAMERA
    cam = follow_camera(trajectory) if follow else None
    camera = cam if follow else options.camera
    try:
        for i, k in enumerate(rows):
            xk = x[k]
            pose.apply(model, data, params, xk, pos_xy[k])
            if follow:
                aim_follow_camera(cam, xk, x_ref[k], pos_xy[k], params.l, trajectory)
            renderer.update_scene(data, camera=camera, scene_option=scene_option)
            scene = renderer.scene
            if options.quality == "fast":
                scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            draw_reference(scene, k, xk, x_ref[k], pos_xy[k], path_pts, path)
            img = renderer.render()  # a new array each call
            if options.overlay and not segmentation:
                draw_overlay(img, float(t[k]), xk, d_hat[k], text_size, greek)
            if progress is not None:
                progress(i + 1, len(rows))
            yield img
    finally:
        renderer.close()


def render_result(result: Any, path: Path, options: VideoOptions, *, label: str = "render",
                  frames: int | None = None) -> int:
    """Render a SimResult (or anything with .arrays() and .scenario) to `path`: a video (.mp4, .gif)
    at options.fps or, with `frames` = N, a PNG contact sheet of N frames at `sheet_times`, each
    with its time in the overlay. Returns frames written."""
    scenario = result.scenario
    log = result.arrays()
    times = None if frames is None else sheet_times(float(log["t"][-1]), frames)
    update, close = progress_bar(label)
    try:
        params = true_params(scenario)
        images = render_frames(
            log, params, options=options, progress=update, times=times, model=scenario_model(scenario, params)
        )
        if frames is not None:
            return write_sheet(path, images, sheet_columns(frames))
        return write_video(path, images, options.fps, (options.height, options.width))
    finally:
        close()


def check_render_output(path: Path, options: VideoOptions, frames: int | None, *, option: str = "-o") -> Path:
    """Check, before any run, what `twir render` is to write: `path` a writable FILE.mp4, FILE.gif
    or (with `frames`) FILE.png; `frames` 1…MAX_SHEET_FRAMES and the sheet within MAX_SHEET_PIXELS;
    a GIF at most GIF_MAX_FPS. UsageError (exit 2, one line) otherwise; the path resolved."""
    from twir_mj.output.files import check_output_file

    resolved = check_output_file(path, OUTPUT_SUFFIXES, option=option)
    suffix = resolved.suffix.lower()
    if frames is None:
        if suffix == ".png":
            raise UsageError(f"{option}: a .png is a contact sheet of stills; add --frames N (e.g. --frames 6), "
                             "or write a video (.mp4, .gif)")
        if suffix == ".gif" and options.fps > GIF_MAX_FPS:
            raise UsageError(f"--fps: a GIF plays at most {GIF_MAX_FPS:g} frames per second "
                             f"(its frame delays are whole 1/100 s; got {options.fps:g})")
        return resolved
    if suffix != ".png":
        raise UsageError(f"--frames: makes a PNG contact sheet; use -o FILE.png (got {path})")
    if not 1 <= frames <= MAX_SHEET_FRAMES:
        raise UsageError(f"--frames: expected 1…{MAX_SHEET_FRAMES} frames on the sheet (got {frames})")
    columns = sheet_columns(frames)
    pixels = columns * math.ceil(frames / columns) * options.width * options.height
    if pixels > MAX_SHEET_PIXELS:
        raise UsageError(f"--frames/--width/--height: the sheet would have {pixels / 1e6:.0f} Mpx; "
                         f"at most {MAX_SHEET_PIXELS / 1e6:.0f} (fewer frames or smaller ones)")
    return resolved


def check_video(options: VideoOptions, flag: str = "--") -> None:
    """Raise UsageError before any run if `options` cannot be rendered: a bad value, an unknown
    camera of models/twir.xml, or no working GL backend (the flags are named with prefix `flag`)."""
    options.validate(flag=flag)
    select_backend()  # before twir_mj.plants.mjcf imports mujoco
    from twir_mj.plants.mjcf import build_model

    options.validate(camera_names(build_model()), flag=flag)
