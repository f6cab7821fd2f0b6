"""Off-screen rendering: each headless backend (in its own process, MUJOCO_GL set before mujoco is
imported) renders a short replay; image properties are checked, not pixels."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
CASE3 = ROOT / "scenarios" / "paper_case3.yaml"

# Runs in a fresh interpreter with MUJOCO_GL set; prints one JSON line of measured properties.
_SCRIPT = r"""
import dataclasses, json, sys
import numpy as np
import imageio_ffmpeg
from pathlib import Path
from twir_mj.output.render import VideoOptions, render_frames, select_backend, write_video
from twir_mj.scenario.schema import shortened
from twir_mj.scenario.schema import load_scenario
from twir_mj.sim.loop import simulate

scenario = shortened(load_scenario(sys.argv[1]), 1.0)
result = simulate(scenario, "analytic")
opts = VideoOptions(width=160, height=120, fps=10, quality="fast")
log, params = result.arrays(), scenario.plant.params()
frames = list(render_frames(log, params, options=opts))
plain = list(render_frames(log, params, options=dataclasses.replace(opts, overlay=False)))
seg = list(render_frames(log, params, options=opts, segmentation=True))
import mujoco
from twir_mj.plants.mjcf import build_model
model = build_model(params)
def robot_mask(s):
    ids, types = s[..., 0], s[..., 1]
    geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
    body = np.where(geom, model.geom_bodyid[np.clip(ids, 0, model.ngeom - 1)], 0)
    return body > 0
masks = [robot_mask(s) for s in seg]
changed = [np.nonzero(np.any(f != g, axis=2)) for f, g in zip(frames, plain)]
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
    "overlay_px": [int(len(ys)) for ys, _ in changed],
    "overlay_extent": [int(max(ys.max() for ys, _ in changed)), int(max(xs.max() for _, xs in changed))],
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
    # The overlay is drawn: only a box at the top left differs from the frames rendered without it.
    assert min(r["overlay_px"]) > 200, r["overlay_px"]
    assert r["overlay_extent"][0] < 0.6 * 120 and r["overlay_extent"][1] < 0.8 * 160, r["overlay_extent"]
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


def test_overlay_text_is_drawn_by_pillow_without_missing_glyphs() -> None:
    import unicodedata

    import numpy as np

    from twir_mj.output.overlay import GREEK_LABELS, draws_greek
    from twir_mj.output.render import draw_text, has_glyphs, overlay_font, overlay_lines

    img = np.full((60, 200, 3), 128, np.uint8)
    box = draw_text(img, ["t 1.25 s", "psi +0.5"], 2, 2, size=12)
    assert box is not None
    x0, y0, x1, y1 = box
    assert (img[y0:y1, x0:x1] > 200).all(axis=2).sum() > 40  # glyph pixels, white on the dark box
    assert (img[y0:y1, x0:x1] < 60).all(axis=2).sum() > 100  # the darkened box behind them
    outside = np.ones(img.shape[:2], bool)
    outside[y0:y1, x0:x1] = False
    assert (img[outside] == 128).all()  # nothing drawn outside the box
    assert draw_text(img, ["x"], 500, 500) is None  # off the image: nothing drawn
    x = np.array([0, 0.1, -0.2, 0, 0, 0.0])
    d = np.array([0.3, -0.4])
    ascii_lines = overlay_lines(1.0, x, d)
    assert ascii_lines == ["t 1.00 s", "theta +0.100", "psi -0.200", "d_hat L +0.30 R -0.40"]
    assert overlay_lines(1.0, x, d, greek=True)[1:3] == ["θ +0.100", "ψ -0.200"]
    font = overlay_font(12)
    assert has_glyphs(font, "".join(ascii_lines))
    # Pillow's default font has no θ, ψ or combining circumflex: the overlay must spell them out
    # (has_glyphs decides), never draw the missing-glyph box.
    greek = has_glyphs(font, "".join(GREEK_LABELS.values()))
    assert draws_greek(12) == greek
    lines = overlay_lines(1.0, x, d, greek=greek)
    assert has_glyphs(font, "".join(lines))
    assert not any(unicodedata.combining(c) for c in "".join(lines)) or greek


def test_backend_is_chosen_automatically_without_mujoco_gl(tmp_path: Path) -> None:
    """With MUJOCO_GL unset and mujoco not imported yet, egl is probed first, then osmesa; the
    choice is put in MUJOCO_GL before mujoco is imported, and `twir render` renders with it."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    script = (
        "import json, os, sys\n"
        "from twir_mj.output import render\n"
        "before = 'mujoco' in sys.modules\n"
        "probes = {'egl': render.probe_backend('egl'), 'osmesa': render.probe_backend('osmesa')}\n"
        "chosen = render.select_backend()\n"
        "import mujoco\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
        "r = mujoco.Renderer(m, 16, 16); d = mujoco.MjData(m); mujoco.mj_forward(m, d); r.update_scene(d)\n"
        "std = float(r.render().std()); r.close()\n"
        "print(json.dumps(dict(probes, chosen=chosen, env=os.environ['MUJOCO_GL'], before=before, std=std)))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    r = json.loads(done.stdout.strip().splitlines()[-1])
    assert r["before"] is False  # importing twir_mj.output.render loads no mujoco
    assert r["chosen"] == r["env"] == ("egl" if r["egl"] else "osmesa")
    assert r["std"] > 0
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


def test_mujoco_imported_without_mujoco_gl_is_a_one_line_error() -> None:
    """mujoco imported before MUJOCO_GL is set fixes its default backend (glfw, no display here):
    select_backend cannot change it through MuJoCo's public API, and says what to set."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    script = (
        "import mujoco\n"
        "from twir_mj.output import render\n"
        "try:\n"
        "    print('chose', render.select_backend())\n"
        "except render.BackendError as exc:\n"
        "    print('error', exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    out = done.stdout.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("error "), out
    assert "mujoco was imported with MUJOCO_GL unset" in out[0]
    assert "set MUJOCO_GL=egl" in out[0] or "set MUJOCO_GL=osmesa" in out[0] or "libosmesa6" in out[0]


def test_simulating_then_rendering_in_one_process_works_headless(tmp_path: Path) -> None:
    """twir_mj imported first (as a notebook or the Gymnasium env does): its headless default GL
    backend lets a MuJoCo run be rendered in the same process."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY", "TWIR_MJ_DEFAULT_GL")}
    script = (
        "import sys\n"
        "from twir_mj.scenario.schema import load_scenario, shortened\n"
        "from twir_mj.sim.loop import simulate\n"
        "from twir_mj.output.render import VideoOptions, render_result\n"
        "r = simulate(shortened(load_scenario(sys.argv[1]), 0.2), 'mujoco')\n"
        "print(render_result(r, __import__('pathlib').Path(sys.argv[2]), VideoOptions(width=64, height=48, fps=10)))\n"
    )
    done = subprocess.run([sys.executable, "-c", script, str(CASE3), str(tmp_path / "c.mp4")], env=env,
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    assert int(done.stdout.strip().splitlines()[-1]) == 3 and (tmp_path / "c.mp4").stat().st_size > 0


# --------------------------------------------------------------------------------------------
# GIF, contact sheet of stills, and the flags (-o/--out, --output deprecated, --duration sets).


def _render_cli(tmp_path: Path, *argv: str) -> subprocess.CompletedProcess:
    """`twir render paper_case3 …` small and fast (analytic plant, 64×48 … frames, no shadows), in
    its own process (its GL backend chosen there)."""
    return subprocess.run(
        [sys.executable, "-c", _MAIN, "render", "paper_case3", "--plant", "analytic", "--quality", "fast", *argv],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )


def test_gif_has_every_frame_at_its_rate(tmp_path: Path) -> None:
    """A GIF written by mediapy, read back by Pillow (mediapy.read_video fails with imageio-ffmpeg
    0.8): the frames t = 0, 0.1, …, 0.5 s, their size, 100 ms each, looping."""
    from PIL import Image

    done = _render_cli(tmp_path, "-o", "clip.gif", "--duration", "0.5", "--fps", "10", "--width", "96", "--height", "64")
    assert done.returncode == 0, done.stderr
    assert "clip.gif: 6 frames 96×64 at 10 fps" in done.stdout
    with Image.open(tmp_path / "clip.gif") as im:
        assert im.format == "GIF" and im.size == (96, 64) and im.n_frames == 6
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
        assert durations == [100] * 6 and im.info.get("loop") == 0
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(5)
        last = np.asarray(im.convert("RGB"))
    assert first.std() > 10 and np.abs(first.astype(int) - last.astype(int)).mean() > 1  # an image, and it moves
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.gif"]  # no temporary file left


def test_contact_sheet_holds_n_evenly_spaced_frames_with_their_times(tmp_path: Path) -> None:
    """`--frames 5`: 2 rows of 3 cells of 64×48, the sixth blank; t = 0, 0.1, …, 0.4 s."""
    from PIL import Image

    done = _render_cli(tmp_path, "--out", "sheet.png", "--frames", "5", "--duration", "0.4", "--width", "64", "--height", "48")
    assert done.returncode == 0, done.stderr
    assert "contact sheet of 5 frames 64×48 at t = 0.00, 0.10, 0.20, 0.30, 0.40 s" in done.stdout
    with Image.open(tmp_path / "sheet.png") as im:
        assert im.format == "PNG" and im.size == (3 * 64, 2 * 48)
        sheet = np.asarray(im.convert("RGB"))
    cells = [sheet[r * 48 : (r + 1) * 48, c * 64 : (c + 1) * 64] for r in range(2) for c in range(3)]
    assert all(cell.std() > 10 for cell in cells[:5])  # five rendered frames
    assert (cells[5] == 255).all()  # the empty cell
    assert all(np.abs(a.astype(int) - b.astype(int)).mean() > 1 for a, b in zip(cells[:4], cells[1:5]))  # different instants


def test_sheet_layout_and_times() -> None:
    from twir_mj.output.render import contact_sheet, sheet_columns, sheet_times

    assert [sheet_columns(n) for n in (1, 3, 4, 5, 6, 8, 9, 12, 13)] == [1, 3, 4, 3, 3, 4, 3, 4, 4]
    np.testing.assert_allclose(sheet_times(5.0, 6), [0, 1, 2, 3, 4, 5])
    np.testing.assert_array_equal(sheet_times(5.0, 1), [0.0])
    frames = [np.full((2, 3, 3), v, np.uint8) for v in (10, 20, 30)]
    sheet = contact_sheet(frames, 2, fill=7)
    assert sheet.shape == (4, 6, 3)
    assert (sheet[:2, :3] == 10).all() and (sheet[:2, 3:] == 20).all() and (sheet[2:, :3] == 30).all() and (sheet[2:, 3:] == 7).all()


BAD_RENDER = [
    (["-o", "s.png", "--frames", "0"], "twir: error: --frames: expected 1…48 frames on the sheet (got 0)"),
    (["-o", "s.png", "--frames", "49"], "twir: error: --frames: expected 1…48 frames on the sheet (got 49)"),
    (["-o", "s.png", "--frames", "six"], "twir: error: argument --frames: invalid int value: 'six'"),
    (["-o", "s.png"], "twir: error: -o: a .png is a contact sheet of stills; add --frames N"),
    (["-o", "s.mp4", "--frames", "3"], "twir: error: --frames: makes a PNG contact sheet; use -o FILE.png"),
    (["-o", "s.gif", "--fps", "60"], "twir: error: --fps: a GIF plays at most 50 frames per second"),
    (["-o", "s.avi"], "twir: error: -o: expected a file name ending in .mp4 or .gif or .png"),
    (["-o", "s.png", "--frames", "48", "--width", "2048", "--height", "1536"], "twir: error: --frames/--width/--height: the sheet would have"),
    ([], "twir: error: -o/--out: required: the output file: FILE.mp4"),
    (["-o", "s.mp4", "--duration", "0"], "twir: error: --duration: (value): expected a positive number of seconds"),
]


@pytest.mark.parametrize("argv, says", BAD_RENDER, ids=[" ".join(a) or "no -o" for a, _ in BAD_RENDER])
def test_bad_render_output_exits_2_in_one_line_before_running(tmp_path: Path, monkeypatch, argv, says, capsys) -> None:
    from twir_mj.sim import loop as sim
    from twir_mj.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sim, "simulate", lambda *a, **k: pytest.fail("ran"))
    try:
        code = main(["render", "paper_case3", *argv])
    except SystemExit as exc:  # argparse's own (cli's parser: one line)
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(says), err
    assert list(tmp_path.iterdir()) == []


def test_output_is_deprecated_but_works_and_warns_once(tmp_path: Path) -> None:
    import imageio_ffmpeg

    done = _render_cli(tmp_path, "--output", "c.mp4", "--duration", "0.1", "--fps", "10", "--width", "32", "--height", "32")
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if "deprecated" in line]
    assert warnings == ["twir: warning: --output is deprecated and will be removed in the next release; use -o/--out"]
    assert imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "c.mp4"))[0] == 2


def test_duration_sets_the_duration_as_in_twir_run(monkeypatch, tmp_path: Path, capsys) -> None:
    """`--duration S` is `--set duration=S` in render (and view) as in run: longer than the
    scenario's own is allowed (no silent clamp); what is run is what is rendered."""
    from twir_mj.output import render as render_mod
    from twir_mj.cli import main

    seen = []

    def simulate(scenario, plant, progress=None):
        seen.append(scenario)
        raise RuntimeError("stop before running")

    monkeypatch.setattr("twir_mj.sim.loop.simulate", simulate)
    monkeypatch.setattr(render_mod, "check_video", lambda options, flag="--": None)  # no GL needed here
    yaml_path = tmp_path / "short.yaml"
    yaml_path.write_text("duration: 0.2\nreference: {kind: setpoint}\ncontroller: {kind: lqr}\n", encoding="utf-8")
    assert main(["render", str(yaml_path), "-o", str(tmp_path / "c.mp4"), "--duration", "0.5"]) == 1
    assert [s.duration for s in seen] == [0.5]
    assert "stop before running" in capsys.readouterr().err


def test_output_modules_use_only_each_others_public_names() -> None:
    """Within twir_mj/output/, no module reaches into another's private names (`_name`): the
    renderer's parts (gl_backend, scene, overlay, video_files) and the page's (report_media,
    report_markdown) are used by render.py, frames.py and report_html.py through public API only.
    Checked as: no `from twir_mj.output.M import _name`, and no `X._name` but on self or cls."""
    import ast

    output = ROOT / "twir_mj" / "output"
    misuse = []
    for path in sorted(output.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("twir_mj.output"):
                misuse += [f"{path.name}:{node.lineno} {a.name}" for a in node.names if a.name.startswith("_")]
            elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                owner = node.value.id if isinstance(node.value, ast.Name) else None
                if owner not in ("self", "cls"):
                    misuse.append(f"{path.name}:{node.lineno} .{node.attr}")
    assert misuse == []
    assert all(len(p.read_text(encoding="utf-8").splitlines()) < 500 for p in output.glob("*.py"))
