"""Off-screen video of a run: `twir render SCENARIO.yaml -o FILE.mp4|FILE.gif`, a contact sheet of
stills (`twir render SCENARIO -o FILE.png --frames N`) and `twir run ... --video`.

The simulation runs first (either plant); the video is a replay of its log: for each video frame
the robot's qpos is rebuilt from the logged paper state x (N×6) and floor position pos_xy (N×2)
with `sensing.embed_state`, so the analytic plant renders exactly like the MuJoCo one. The wheels
are turned by their own odometry, φ_{L,R} = (x ∓ d ψ / 2) / r − θ.

Headless OpenGL, through MuJoCo's public API only: `mujoco.Renderer` takes its GL backend from
MUJOCO_GL as it was when `mujoco` was first imported. `select_backend()` keeps a MUJOCO_GL given by
the user; otherwise it probes egl, then osmesa, each in a subprocess (a failed GL initialisation
cannot be undone in-process), and sets MUJOCO_GL to the first that works, before anything here
imports mujoco. When none works, or mujoco was imported earlier with a backend that cannot render
here, it raises BackendError (exit 2) saying what to install or set.

The scene shows the floor, the robot seen by a camera that follows it ("follow", default; or any
camera of models/twir.xml, e.g. "track", "side"), the reference (setpoint: a target disc with an
arrow at the desired heading, placed the remaining distance ahead along the current heading;
trajectory: the reference path on the floor and a marker at the current reference point), added
to `Renderer.scene` as decoration geoms, and a small text overlay (time, θ, ψ, d̂) drawn by Pillow
with its built-in scalable font (labels spelled out in ASCII where that font lacks the glyphs).
"""

from __future__ import annotations

import functools
import math
import os
import platform
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Mapping, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import UsageError
from twir_mj.output.plots import is_trajectory, reference_path_xy
from twir_mj.progress import progress_bar
from twir_mj.model.state import S

if TYPE_CHECKING:
    from PIL.ImageFont import FreeTypeFont, ImageFont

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
    "overlay_font",
    "overlay_lines",
    "draw_text",
    "FOLLOW_CAMERA",
    "INSTALL_HINT",
]

Array = NDArray[np.float64]
Image8 = NDArray[np.uint8]
Font = Union["FreeTypeFont", "ImageFont"]

BACKENDS = ("egl", "osmesa")
"""Headless backends probed, in order, when MUJOCO_GL is not set."""

INSTALL_HINT = "install the system packages libegl1 libegl-mesa0 (EGL) or libosmesa6 (OSMesa)"

FOLLOW_CAMERA = "follow"
"""A free camera looking at the robot from behind-left, following its position (not its heading)."""

OUTPUT_SUFFIXES = (".mp4", ".gif", ".png")
"""What `twir render -o` writes: an H.264 video, a GIF, or (with --frames N) a PNG contact sheet."""
MAX_SHEET_FRAMES = 48
"""Most frames on one contact sheet."""
MAX_SHEET_PIXELS = 50_000_000
"""Largest contact sheet [pixels] (about 150 MB while it is assembled)."""
GIF_MAX_FPS = 50.0
"""Highest GIF frame rate [1/s]: a GIF's frame delays are whole 1/100 s, and browsers play a delay
under 2/100 s as 1/10 s."""
SHEET_MAX_COLUMNS = 4
"""Most frames side by side on a contact sheet (more go on further rows)."""

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 16, 16)\n"
    "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d); r.render(); r.close()\n"
)


class BackendError(UsageError):
    """No headless OpenGL backend works here (exit 2, one line)."""


_selected: str | None = None


def _default_backend() -> str:
    """The backend mujoco picks with MUJOCO_GL unset (its gl_context rule, for messages)."""
    return "cgl" if platform.system() == "Darwin" else "glfw"


def probe_backend(name: str, timeout: float = 60.0) -> bool:
    """True when a tiny mujoco.Renderer works with MUJOCO_GL=name ("" = unset), in a subprocess."""
    env = dict(os.environ)
    if name:
        env["MUJOCO_GL"] = name
    else:
        env.pop("MUJOCO_GL", None)
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=timeout, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def select_backend() -> str:
    """The GL backend mujoco.Renderer will use here (MUJOCO_GL if set, else egl, else osmesa).

    Sets MUJOCO_GL when mujoco is not imported yet. Raises BackendError (what to install or set)
    when none works, or when mujoco was already imported with a backend that cannot render.
    """
    global _selected
    if _selected is not None:
        return _selected
    given = os.environ.get("MUJOCO_GL", "").strip().lower()
    defaulted = given != "" and os.environ.get("TWIR_MJ_DEFAULT_GL") == given  # twir_mj's own default
    if "mujoco" in sys.modules:  # its GL backend is fixed: the one MUJOCO_GL named at import
        if probe_backend(given):
            _selected = given or _default_backend()
            return _selected
        what = f"MUJOCO_GL={given}" if given else f"MUJOCO_GL unset ({_default_backend()})"
        hint = next((f"MUJOCO_GL={b}" for b in BACKENDS if b != given and probe_backend(b)), None)
        fix = f"set {hint} before mujoco is imported" if hint else INSTALL_HINT
        raise BackendError(f"mujoco was imported with {what}, which cannot render off-screen here; {fix}")
    for name in (given,) if given and not defaulted else BACKENDS:
        if probe_backend(name):
            os.environ["MUJOCO_GL"] = name  # read by mujoco when it is first imported
            if defaulted:
                os.environ["TWIR_MJ_DEFAULT_GL"] = name
            _selected = name
            return name
    if given:
        raise BackendError(f"MUJOCO_GL={given}: cannot render off-screen with it; unset MUJOCO_GL or {INSTALL_HINT}")
    raise BackendError(f"no headless OpenGL backend works (tried {', '.join(BACKENDS)}); {INSTALL_HINT}")


# --------------------------------------------------------------------------------------------
# Overlay: Pillow's built-in scalable font (Pillow ≥ 10.1: no font file to ship).

_GREEK = {"theta": "θ", "psi": "ψ", "d_hat": "d\u0302"}
"""The overlay's labels as the font may draw them; spelled out when a glyph is missing."""


@functools.lru_cache(maxsize=8)
def overlay_font(size: int) -> Font:
    """Pillow's default font at `size` pixels (a FreeTypeFont; a fixed bitmap font without FreeType)."""
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def _ink(font: Font, text: str) -> bytes:
    """The pixels of `text` drawn alone with `font` (to compare glyphs)."""
    from PIL import Image, ImageDraw

    size = int(getattr(font, "size", 12))
    im = Image.new("L", (4 * size, 2 * size))
    ImageDraw.Draw(im).text((0, 0), text, font=font, fill=255)
    return im.tobytes()


@functools.lru_cache(maxsize=32)
def has_glyphs(font: Font, chars: str) -> bool:
    """True when `font` draws every character of `chars` (not as its missing-glyph box)."""
    missing = _ink(font, "\uffff")
    return all(_ink(font, c) != missing for c in chars if not c.isspace())


def overlay_lines(t: float, x: Array, d_hat: Array, greek: bool = False) -> list[str]:
    """The overlay's text lines at one instant; Greek labels (θ, ψ, d̂) or ASCII (theta, psi, d_hat)."""
    name = (lambda k: _GREEK[k]) if greek else (lambda k: k)
    return [
        f"t {t:.2f} s",
        f"{name('theta')} {x[S.THETA]:+.3f}",
        f"{name('psi')} {x[S.PSI]:+.3f}",
        f"{name('d_hat')} L {d_hat[0]:+.2f} R {d_hat[1]:+.2f}",
    ]


def draw_text(
    img: Image8, lines: Sequence[str], x: int, y: int, size: int = 12, color: tuple[int, int, int] = (255, 255, 255)
) -> tuple[int, int, int, int] | None:
    """Draw `lines` in place at pixel (x, y) (top-left) on a darkened box, with Pillow's default font.

    What follows the first space of each line is aligned in a second column. Returns the changed
    box (x0, y0, x1, y1), clipped to the image, or None when it lies outside the image.
    """
    from PIL import Image, ImageDraw

    font = overlay_font(size)
    pad, step = max(1, size // 6), round(1.25 * size)
    cells = [(line.split(" ", 1) + [""])[:2] for line in lines]
    col = max((font.getlength(a) for a, _ in cells), default=0.0) + font.getlength("  ")
    width = int(math.ceil(max((col + font.getlength(b) if b else font.getlength(a) for a, b in cells), default=0.0)))
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + width + 2 * pad, img.shape[1]), min(y + step * len(lines) + 2 * pad, img.shape[0])
    if x1 <= x0 or y1 <= y0:
        return None
    tile = Image.fromarray((img[y0:y1, x0:x1] * 0.35).astype(np.uint8))
    draw = ImageDraw.Draw(tile)
    for j, (a, b) in enumerate(cells):
        ty = y - y0 + pad + j * step
        draw.text((x - x0 + pad, ty), a, font=font, fill=color)
        if b:
            draw.text((x - x0 + pad + col, ty), b, font=font, fill=color)
    img[y0:y1, x0:x1] = np.asarray(tile)
    return x0, y0, x1, y1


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


def _camera_names(model: Any) -> tuple[str, ...]:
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


def _add_geom(scene: Any, gtype: int, size: Any, pos: Any, mat: Any, rgba: Any) -> None:
    _next_geom(scene, gtype, size, pos, mat, rgba)


def _add_segment(scene: Any, a: Any, b: Any, width: float, rgba: Any) -> None:
    import mujoco

    capsule = mujoco.mjtGeom.mjGEOM_CAPSULE
    g = _next_geom(scene, capsule, np.zeros(3), np.zeros(3), np.eye(3), rgba)
    if g is not None:
        mujoco.mjv_connector(g, capsule, width, np.asarray(a, float), np.asarray(b, float))


def _open_renderer(model: Any, height: int, width: int) -> Any:
    """mujoco.Renderer(model, height, width); a GL failure becomes BackendError (one line)."""
    import mujoco

    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # noqa: BLE001 - any GL initialisation failure is the environment's
        first = (str(exc).strip().splitlines() or [""])[0]
        raise BackendError(
            f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}: cannot open an off-screen GL context "
            f"({type(exc).__name__}: {first}); set MUJOCO_GL before mujoco is imported, or {INSTALL_HINT}"
        ) from None


def render_frames(
    log: Mapping[str, Array],
    params: Any,
    *,
    options: VideoOptions = VideoOptions(),
    friction: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    segmentation: bool = False,
    times: Sequence[float] | None = None,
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
    """
    select_backend()  # before mujoco is imported: it reads MUJOCO_GL then
    import mujoco

    from twir_mj.plants.mjcf import NAMES, build_model
    from twir_mj.plants.sensing import embed_state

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
    times = frame_times(float(t[-1]), options.fps) if times is None else np.asarray(times, dtype=float)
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
    text_size = max(8, round(options.height / 20))  # 12 px at 240 rows
    greek = has_glyphs(overlay_font(text_size), "".join(_GREEK.values()))

    renderer = _open_renderer(model, options.height, options.width)
    if segmentation:
        renderer.enable_segmentation_rendering()
    scene_option = mujoco.MjvOption()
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
            renderer.update_scene(data, camera=camera, scene_option=scene_option)
            scene = renderer.scene
            if options.quality == "fast":
                scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            _draw_reference(scene, k, xk, x_ref[k], pos_xy[k], path_pts, path, z_floor)
            img = renderer.render()  # a new array each call
            if options.overlay and not segmentation:
                margin = text_size // 3
                draw_text(img, overlay_lines(float(t[k]), xk, d_hat[k], greek), margin, margin, text_size)
            if progress is not None:
                progress(i + 1, len(rows))
            yield img
    finally:
        renderer.close()


def _setpoint_xy(xk: Array, xr: Array, p: Array) -> Array:
    """Where a setpoint x_d lies on the floor: the remaining distance x_d − x ahead along ψ."""
    psi = xk[S.PSI]
    return p + (xr[S.X] - xk[S.X]) * np.array([math.cos(psi), math.sin(psi)])


def _draw_reference(
    scene: Any, k: int, xk: Array, xr: Array, p: Array, path_pts: Array | None, path: Array | None, z: float
) -> None:
    """Add the reference's decoration geoms (setpoint disc and arrow, or path and marker) to `scene`."""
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
    """Write an H.264 mp4 (or, for a path ending in .gif, a GIF with one palette for the whole clip)
    atomically with imageio-ffmpeg's ffmpeg (no system ffmpeg). Returns frames written."""
    import imageio_ffmpeg
    import mediapy

    from twir_mj.output.files import default_file_mode

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix or ".mp4")
    os.close(fd)
    n = 0
    codec = {"codec": "gif"} if path.suffix.lower() == ".gif" else {"crf": 28}
    try:
        with mediapy.VideoWriter(tmp, shape=size, fps=fps, **codec) as writer:
            for frame in frames:
                writer.add_image(frame)
                n += 1
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return n


def sheet_times(t_end: float, n: int) -> Array:
    """The instants [s] of a contact sheet's `n` frames: evenly spaced from 0 to `t_end` (0 alone for n = 1)."""
    return np.linspace(0.0, float(t_end), int(n))


def sheet_columns(n: int) -> int:
    """Frames side by side on a sheet of `n`: all of them up to SHEET_MAX_COLUMNS, else as few rows
    of at most SHEET_MAX_COLUMNS as hold them, filled evenly (6 → 2 rows of 3, 9 → 3 of 3)."""
    rows = math.ceil(n / SHEET_MAX_COLUMNS)
    return math.ceil(n / rows)


def contact_sheet(frames: Sequence[Image8], columns: int, fill: int = 255) -> Image8:
    """The frames (each H×W×3 uint8, all of one size) on one image, row by row, `columns` to a row;
    the cells after the last frame are `fill`."""
    h, w, c = frames[0].shape
    rows = math.ceil(len(frames) / columns)
    sheet = np.full((rows * h, columns * w, c), fill, np.uint8)
    for i, frame in enumerate(frames):
        r, k = divmod(i, columns)
        sheet[r * h : (r + 1) * h, k * w : (k + 1) * w] = frame
    return sheet


def write_sheet(path: Path, frames: Iterator[Image8], columns: int) -> int:
    """Write the frames as one PNG contact sheet (`contact_sheet`), atomically. Returns frames on it."""
    from PIL import Image

    from twir_mj.output.files import write_atomic

    images = list(frames)
    sheet = Image.fromarray(contact_sheet(images, columns))
    write_atomic(Path(path), lambda fh: sheet.save(fh, format="PNG"), ".png")
    return len(images)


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
        images = render_frames(
            log, scenario.plant.params(), options=options, friction=scenario.plant.friction, progress=update, times=times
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

    options.validate(_camera_names(build_model()), flag=flag)
