"""Off-screen video of a run: `twir render SCENARIO.yaml -o FILE.mp4` and `twir run ... --video`.

The simulation runs first (either plant); the video is a replay of its log: for each video frame
the robot's qpos is rebuilt from the logged paper state x (N×6) and floor position pos_xy (N×2)
with `sensing.embed_state`, so the analytic plant renders exactly like the MuJoCo one. The wheels
are turned by their own odometry, φ_{L,R} = (x ∓ d ψ / 2) / r − θ.

Headless OpenGL: MuJoCo picks its GL backend from MUJOCO_GL when `mujoco` is first imported.
`select_backend()` keeps a MUJOCO_GL given by the user; otherwise it probes egl, then osmesa, each
in a subprocess (a failed GL initialisation cannot be undone in-process), and installs the first
that works as MuJoCo's GL context class. When none works it raises BackendError (exit 2) naming
the system packages to install.

The scene shows the floor, the robot seen by a camera that follows it ("follow", default; or any
camera of models/twir.xml, e.g. "track", "side"), the reference (setpoint: a target disc with an
arrow at the desired heading, placed the remaining distance ahead along the current heading;
trajectory: the reference path on the floor and a marker at the current reference point), and a
small text overlay (time, θ, ψ, d̂) drawn with a built-in 3×5 bitmap font.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import UsageError
from twir_mj.progress import progress_bar
from twir_mj.plots import is_trajectory, reference_path_xy
from twir_mj.state import S

__all__ = [
    "BackendError",
    "select_backend",
    "probe_backend",
    "VideoOptions",
    "frame_times",
    "render_frames",
    "write_video",
    "render_result",
    "FOLLOW_CAMERA",
    "INSTALL_HINT",
]

Array = NDArray[np.float64]

BACKENDS = ("egl", "osmesa")
"""Headless backends probed, in order, when MUJOCO_GL is not set."""

INSTALL_HINT = "install the system packages libegl1 libegl-mesa0 (EGL) or libosmesa6 (OSMesa)"

FOLLOW_CAMERA = "follow"
"""A free camera looking at the robot from behind-left, following its position (not its heading)."""

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 16, 16)\n"
    "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d); r.render(); r.close()\n"
)


class BackendError(UsageError):
    """No headless OpenGL backend works here (exit 2, one line)."""


_selected: str | None = None


def probe_backend(name: str, timeout: float = 60.0) -> bool:
    """True when a tiny mujoco.Renderer works with MUJOCO_GL=name (tried in a subprocess)."""
    env = dict(os.environ, MUJOCO_GL=name)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=timeout, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def _install(name: str) -> None:
    """Make `name` the GL context class mujoco.Renderer uses in this process."""
    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "_MUJOCO_GL", None) == name and hasattr(gl_context, "GLContext"):
        return  # mujoco was imported with MUJOCO_GL=name already
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if "OpenGL" in sys.modules and platform not in (None, name):
        raise BackendError(f"MUJOCO_GL: PyOpenGL already runs on {platform!r}; start again with MUJOCO_GL={name}")
    os.environ["MUJOCO_GL"] = name
    if name == "egl":
        from mujoco.egl import GLContext
    elif name == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    gl_context.GLContext = GLContext


def select_backend() -> str:
    """The GL backend to render with (MUJOCO_GL if set, else egl, else osmesa), installed.

    Raises BackendError with the packages to install when none works.
    """
    global _selected
    if _selected is not None:
        return _selected
    given = os.environ.get("MUJOCO_GL", "").strip().lower()
    candidates = (given,) if given else BACKENDS
    for name in candidates:
        if probe_backend(name):
            _install(name)
            _selected = name
            return name
    if given:
        raise BackendError(f"MUJOCO_GL={given}: cannot render off-screen with it; unset MUJOCO_GL or {INSTALL_HINT}")
    raise BackendError(f"no headless OpenGL backend works (tried {', '.join(BACKENDS)}); {INSTALL_HINT}")


# --------------------------------------------------------------------------------------------
# Overlay: a 3×5 bitmap font, enough for "t 1.234 s", "θ +0.012", "ψ", "d̂L", digits and signs.

_FONT_ROWS = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001010010010",
    "8": "111101111101111", "9": "111101111001111", ".": "000000000000010", "-": "000000111000000",
    "+": "000010111010000", " ": "000000000000000", ":": "000010000010000", "=": "000111000111000",
    "t": "010111010010011", "s": "000011110011110", "m": "000111111101101", "N": "101111111111101",
    "d": "001001111101111", "L": "100100100100111", "R": "110101110101101", "x": "000101010101000",
    # θ (theta) and ψ (psi): a barred ring and a trident
    "θ": "111101111101111", "ψ": "101101111010010", "^": "010101000000000", "/": "001001010100100",
}
_GLYPHS = {c: np.array([int(b) for b in bits], dtype=bool).reshape(5, 3) for c, bits in _FONT_ROWS.items()}
_GLYPHS["θ"] = np.array([[0, 1, 0], [1, 0, 1], [1, 1, 1], [1, 0, 1], [0, 1, 0]], dtype=bool)


def draw_text(img: NDArray[np.uint8], text: str, x: int, y: int, scale: int = 2, color=(255, 255, 255)) -> None:
    """Draw `text` in place at pixel (x, y) (top-left), on a dark box; unknown characters → space."""
    w = (4 * len(text) + 1) * scale
    h = 7 * scale
    y0, y1, x0, x1 = max(y, 0), min(y + h, img.shape[0]), max(x, 0), min(x + w, img.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    img[y0:y1, x0:x1] = (img[y0:y1, x0:x1] * 0.35).astype(np.uint8)
    for i, ch in enumerate(text):
        glyph = _GLYPHS.get(ch, _GLYPHS[" "])
        mask = np.kron(glyph, np.ones((scale, scale), dtype=bool))
        gy, gx = y + scale, x + (1 + 4 * i) * scale
        ys, xs = np.nonzero(mask)
        ys, xs = ys + gy, xs + gx
        ok = (ys >= 0) & (ys < img.shape[0]) & (xs >= 0) & (xs < img.shape[1])
        img[ys[ok], xs[ok]] = color


def overlay_lines(t: float, x: Array, d_hat: Array) -> list[str]:
    """The overlay's text lines at one instant."""
    return [
        f"t {t:6.2f} s",
        f"θ {x[S.THETA]:+.3f}",
        f"ψ {x[S.PSI]:+.3f}",
        f"d^ {d_hat[0]:+.2f} {d_hat[1]:+.2f}",
    ]


# --------------------------------------------------------------------------------------------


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


def _camera_names(model) -> tuple[str, ...]:
    return tuple(model.camera(i).name for i in range(model.ncam))


def _add_geom(scene, gtype, size, pos, mat, rgba) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, gtype, np.asarray(size, float), np.asarray(pos, float), np.asarray(mat, float).ravel(), np.asarray(rgba, np.float32))
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    g.segid = scene.ngeom  # its own segment (objid −1: not a model object)
    scene.ngeom += 1


def _add_segment(scene, a, b, width, rgba) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.asarray(a, float), np.asarray(b, float))
    g.segid = scene.ngeom  # its own segment (objid −1: not a model object)
    scene.ngeom += 1


def render_frames(
    log: Mapping[str, Array],
    params,
    *,
    options: VideoOptions = VideoOptions(),
    friction: float | None = None,
    progress=None,
    segmentation: bool = False,
) -> Iterator[NDArray]:
    """Frames (H×W×3 uint8) replaying a run's log (arrays t, x, x_ref, dx_ref, d_hat, pos_xy).

    With segmentation=True, yields instead MuJoCo's segmentation images (H×W×2 int32: object id,
    object type; −1 for the background and the reference markers), without overlay.

    Args:
        log: the run's arrays (SimResult.arrays() or log.npz).
        params: the plant's parameters (the robot is drawn with them).
        options: camera, size, rate, quality.
        progress: called as progress(done_frames, total_frames).
    """
    import mujoco

    from twir_mj.mjcf import NAMES, build_model
    from twir_mj.sensing import embed_state

    select_backend()
    model = build_model(params) if friction is None else build_model(params, friction=friction)
    options.validate(_camera_names(model))
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, options.width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, options.height)
    if options.quality == "fast":
        model.vis.quality.offsamples = 0
    data = mujoco.MjData(model)
    t, x, pos_xy, d_hat = log["t"], log["x"], log["pos_xy"], log["d_hat"]
    x_ref, dx_ref = log["x_ref"], log["dx_ref"]
    Ts = float(t[1] - t[0]) if len(t) > 1 else 1.0
    times = frame_times(float(t[-1]), options.fps)
    rows = np.minimum(np.rint(times / Ts).astype(int), len(t) - 1)
    # A diverged run logs a non-finite last row: show the last finite pose instead.
    finite = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(pos_xy), axis=1) & np.all(np.isfinite(d_hat), axis=1)
    last_finite = np.maximum.accumulate(np.where(finite, np.arange(len(t)), 0))
    rows = last_finite[rows]
    root = model.joint(NAMES.root_joint)
    qadr = int(root.qposadr[0])
    qadr_l = int(model.joint(NAMES.left_wheel).qposadr[0])
    qadr_r = int(model.joint(NAMES.right_wheel).qposadr[0])
    trajectory = is_trajectory(log)
    path = reference_path_xy(t, x_ref, dx_ref, pos_xy[0]) if trajectory else None
    path_pts = path[:: max(1, len(path) // 160)] if path is not None else None
    z_floor = 0.002

    renderer = mujoco.Renderer(model, options.height, options.width)
    if segmentation:
        renderer.enable_segmentation_rendering()
    cam = mujoco.MjvCamera()
    follow = options.camera == FOLLOW_CAMERA
    if follow:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.distance = 2.2 if not trajectory else 2.6
        cam.azimuth = 60.0  # 3/4 view from behind-right: +x runs to the right of the frame
        cam.elevation = -22.0
    camera = cam if follow else options.camera
    try:
        for i, k in enumerate(rows):
            xk = x[k]
            qpos, _ = embed_state(model, params, xk, params.r)
            qpos[qadr : qadr + 2] = pos_xy[k]
            qpos[qadr_l] = (xk[S.X] - params.d * xk[S.PSI] / 2) / params.r - xk[S.THETA]
            qpos[qadr_r] = (xk[S.X] + params.d * xk[S.PSI] / 2) / params.r - xk[S.THETA]
            data.qpos[:] = qpos
            data.qvel[:] = 0.0
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_camlight(model, data)
            if follow:
                centre = pos_xy[k]
                if not trajectory:  # keep the setpoint marker in view: aim between robot and target
                    centre = 0.5 * (centre + _setpoint_xy(xk, x_ref[k], pos_xy[k]))
                cam.lookat[:] = [centre[0], centre[1], params.l]
            renderer.update_scene(data, camera=camera)
            scene = renderer.scene
            if options.quality == "fast":
                scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            _draw_reference(scene, k, xk, x_ref[k], pos_xy[k], path_pts, path, z_floor)
            img = renderer.render().copy()
            if options.overlay and not segmentation:
                scale = max(1, round(options.height / 160))
                for j, line in enumerate(overlay_lines(float(t[k]), xk, d_hat[k])):
                    draw_text(img, line, 4 * scale, 4 * scale + j * 8 * scale, scale)
            if progress is not None:
                progress(i + 1, len(rows))
            yield img
    finally:
        renderer.close()


def _setpoint_xy(xk: Array, xr: Array, p: Array) -> Array:
    """Where a setpoint x_d lies on the floor: the remaining distance x_d − x ahead along ψ."""
    psi = xk[S.PSI]
    return p + (xr[S.X] - xk[S.X]) * np.array([math.cos(psi), math.sin(psi)])


def _draw_reference(scene, k, xk, xr, p, path_pts, path, z) -> None:
    import mujoco

    if path is None:  # setpoint: target disc the remaining distance ahead, arrow at ψ_d
        target = _setpoint_xy(xk, xr, p)
        c = np.array([target[0], target[1], z])
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [0.06, 0.001, 0], c, np.eye(3), [0.95, 0.3, 0.2, 0.8])
        tip = c + 0.25 * np.array([math.cos(xr[S.PSI]), math.sin(xr[S.PSI]), 0.0])
        _add_segment(scene, c, tip, 0.008, [0.95, 0.8, 0.2, 1.0])
        return
    for a, b in zip(path_pts[:-1], path_pts[1:]):
        _add_segment(scene, [a[0], a[1], z], [b[0], b[1], z], 0.006, [0.95, 0.8, 0.2, 0.9])
    q = path[k]
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, [0.03, 0, 0], [q[0], q[1], 0.03], np.eye(3), [0.95, 0.3, 0.2, 0.9])


def write_video(path: Path, frames: Iterator[NDArray[np.uint8]], fps: float, size: tuple[int, int]) -> int:
    """Write H.264 mp4 atomically with imageio-ffmpeg's ffmpeg (no system ffmpeg). Returns frames written."""
    import imageio_ffmpeg
    import mediapy

    from twir_mj.outputs import default_file_mode

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix or ".mp4")
    os.close(fd)
    n = 0
    try:
        with mediapy.VideoWriter(tmp, shape=size, fps=fps, crf=28) as writer:
            for frame in frames:
                writer.add_image(frame)
                n += 1
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return n


def render_result(result, path: Path, options: VideoOptions, *, label: str = "render") -> int:
    """Render a SimResult (or anything with .arrays() and .scenario) to `path`. Returns frames."""
    scenario = result.scenario
    update, close = progress_bar(label)
    try:
        frames = render_frames(
            result.arrays(), scenario.plant.params(), options=options, friction=scenario.plant.friction, progress=update
        )
        return write_video(path, frames, options.fps, (options.height, options.width))
    finally:
        close()


def check_video(options: VideoOptions, flag: str = "--") -> None:
    """Raise UsageError before any run if `options` cannot be rendered: a bad value, an unknown
    camera of models/twir.xml, or no working GL backend (the flags are named with prefix `flag`)."""
    from twir_mj.mjcf import build_model

    options.validate(flag=flag)
    options.validate(_camera_names(build_model()), flag=flag)
    select_backend()
