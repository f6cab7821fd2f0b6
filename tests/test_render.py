"""Off-screen rendering: each headless backend (in its own process, MUJOCO_GL set before mujoco is
imported) renders a short replay; image properties are checked, not pixels."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CASE3 = ROOT / "scenarios" / "paper_case3.yaml"

# Runs in a fresh interpreter with MUJOCO_GL set; prints one JSON line of measured properties.
_SCRIPT = r"""
import json, sys
import numpy as np
import imageio_ffmpeg
from pathlib import Path
from twir_mj.render import VideoOptions, render_frames, select_backend, write_video
from twir_mj.scenario import shortened
from twir_mj.scenario import load_scenario
from twir_mj.sim import simulate

scenario = shortened(load_scenario(sys.argv[1]), 1.0)
result = simulate(scenario, "analytic")
opts = VideoOptions(width=160, height=120, fps=10, quality="fast")
log, params = result.arrays(), scenario.plant.params()
frames = list(render_frames(log, params, options=opts))
seg = list(render_frames(log, params, options=opts, segmentation=True))
import mujoco
from twir_mj.mjcf import build_model
model = build_model(params)
def robot_mask(s):
    ids, types = s[..., 0], s[..., 1]
    geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
    body = np.where(geom, model.geom_bodyid[np.clip(ids, 0, model.ngeom - 1)], 0)
    return body > 0
masks = [robot_mask(s) for s in seg]
ys, xs = np.nonzero(masks[0]); ye, xe = np.nonzero(masks[-1])
video = Path(sys.argv[2])
n_written = write_video(video, iter(frames), opts.fps, (opts.height, opts.width))
n_read, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
print(json.dumps({
    "backend": select_backend(),
    "n": len(frames), "shape": list(frames[0].shape), "dtype": str(frames[0].dtype),
    "std": [float(f.std()) for f in frames],
    "robot_px": [int(m.sum()) for m in masks],
    "mask_iou_first_last": float((masks[0] & masks[-1]).sum() / max(1, (masks[0] | masks[-1]).sum())),
    "frame_diff_first_last": float(np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean()),
    "robot_diff_first_last": float(np.abs(frames[0].astype(int) - frames[-1].astype(int))[masks[0] | masks[-1]].mean()),
    "n_written": n_written, "n_read": n_read, "size": video.stat().st_size,
}))
"""


_MAIN = "import sys; from twir_mj.cli import main; sys.exit(main(sys.argv[1:]))"


def _run(backend: str, tmp_path: Path) -> dict:
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)
    done = subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(CASE3), str(tmp_path / "clip.mp4")],
        env=env, capture_output=True, text=True, timeout=300, cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_backend_renders_a_moving_robot(backend: str, tmp_path: Path) -> None:
    r = _run(backend, tmp_path)
    assert r["backend"] == backend  # the user's MUJOCO_GL wins
    assert r["n"] == 11  # 1.0 s at 10 fps: t = 0, 0.1, …, 1.0
    assert r["shape"] == [120, 160, 3] and r["dtype"] == "uint8"
    assert min(r["std"]) > 10.0  # not blank: floor, sky and robot differ
    # The robot covers a visible part of the image in every frame (not the whole of it).
    assert all(0.005 * 160 * 120 < px < 0.5 * 160 * 120 for px in r["robot_px"]), r["robot_px"]
    # Between t = 0 (θ = 0.3 rad, at the start) and t = 1 s (upright, 1 m on) the robot moved in
    # the image: its silhouettes overlap less than 90 %, and its pixels changed.
    assert r["mask_iou_first_last"] < 0.9
    assert r["robot_diff_first_last"] > 5.0
    # The mp4 holds every frame.
    assert r["n_written"] == r["n_read"] == 11
    assert r["size"] > 1000


def test_no_backend_exits_2_with_the_packages_to_install(tmp_path: Path) -> None:
    env = dict(os.environ, MUJOCO_GL="glx")  # valid for MuJoCo, but there is no X display here
    env.pop("DISPLAY", None)
    out = tmp_path / "v.mp4"
    done = subprocess.run(
        [sys.executable, "-c", _MAIN, "render", str(CASE3), "-o", str(out), "--duration", "0.1"],
        env=env, capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "libosmesa6" in lines[0] and "libegl1" in lines[0]
    assert not out.exists() and not list(tmp_path.iterdir())


def test_bad_video_options_exit_2_before_running(tmp_path: Path) -> None:
    from twir_mj.cli import main

    out = tmp_path / "v.mp4"
    assert main(["render", str(CASE3), "-o", str(out), "--width", "101"]) == 2
    assert main(["render", str(CASE3), "-o", str(tmp_path / "v.avi")]) == 2
    assert main(["render", str(CASE3), "-o", str(out), "--fps", "0"]) == 2
    assert not list(tmp_path.iterdir())


def test_overlay_font_draws_text() -> None:
    import numpy as np

    from twir_mj.render import draw_text, overlay_lines

    img = np.full((40, 200, 3), 128, np.uint8)
    draw_text(img, "t 1.25 s", 2, 2, scale=2)
    assert (img == 255).all(axis=2).sum() > 40  # glyph pixels set
    assert img[30:].min() == 128  # nothing drawn below the text box
    lines = overlay_lines(1.0, np.array([0, 0.1, -0.2, 0, 0, 0.0]), np.array([0.3, -0.4]))
    assert lines[1] == "θ +0.100" and lines[2] == "ψ -0.200" and "+0.30" in lines[3]


def test_backend_is_chosen_automatically_without_mujoco_gl(tmp_path: Path) -> None:
    """With MUJOCO_GL unset (mujoco already imported with its default context), egl is probed first
    and installed in-process; the clip renders."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    script = (
        "import mujoco, json\n"
        "from twir_mj import render\n"
        "print(json.dumps({'egl': render.probe_backend('egl'), 'osmesa': render.probe_backend('osmesa'),"
        " 'chosen': render.select_backend()}))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    r = json.loads(done.stdout.strip().splitlines()[-1])
    assert r["chosen"] == ("egl" if r["egl"] else "osmesa")
    out = tmp_path / "auto.mp4"
    run = subprocess.run(
        [sys.executable, "-c", _MAIN, "render", str(CASE3), "-o", str(out), "--duration", "0.2",
         "--width", "64", "--height", "48", "--fps", "10", "--quality", "fast", "--plant", "analytic"],
        env=env, capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr
    assert f"backend {r['chosen']}" in run.stdout
    import imageio_ffmpeg

    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == 3
