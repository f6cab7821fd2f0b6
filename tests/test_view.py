"""`twir view`: without a display it exits 2 with one line (what CI has); the session behind the
window (clock, keys, pushes, decorations) runs headless. The window itself needs a desktop and is
not tested here (docs/gymnasium.md says so)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pytest

from twir_mj.commands import view
from twir_mj.errors import EXIT_BAD_INPUT, BadInput, UsageError
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import load_scenario, shortened
from twir_mj.sim.loop import simulate
from twir_mj.model.state import S
from twir_mj.envs.viewer import (
    KEY_DOWN,
    KEY_EQUAL,
    KEY_MINUS,
    KEY_RIGHT,
    KEY_SPACE,
    KEY_UP,
    PUSH_FORCE,
    ViewSession,
    display_problem,
)

ROOT = Path(__file__).resolve().parent.parent


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="twir")
    view.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(argv)


def _no_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")


def test_no_display_is_one_line_suggesting_twir_render(monkeypatch: pytest.MonkeyPatch) -> None:
    _no_display(monkeypatch)
    args = _parse(["view", "paper_case3"])
    with pytest.raises(UsageError) as err:
        args.func(args)
    msg = str(err.value)
    assert isinstance(err.value, BadInput)  # twir_mj.cli.main: one line on stderr, exit 2
    assert "\n" not in msg and msg.startswith("twir view: no display")
    assert "twir render paper_case3 -o clip.mp4" in msg and "DISPLAY" in msg


def test_no_display_through_the_command_line(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """`twir view` without a display: exit 2, one line on stderr."""
    from twir_mj import cli

    _no_display(monkeypatch)
    assert view in cli.COMMAND_MODULES
    assert cli.main(["view", "paper_case3", "--speed", "0.5"]) == EXIT_BAD_INPUT
    out, errout = capsys.readouterr()
    assert out == "" and errout.count("\n") == 1 and "no display" in errout and "twir render" in errout


def test_a_display_that_cannot_open_a_window_fails_cleanly() -> None:
    """DISPLAY names no X server: GLFW cannot initialise there (probed in a subprocess)."""
    if sys.platform != "linux":
        pytest.skip("the X11 probe is Linux's")
    why = display_problem({"DISPLAY": ":97", "PATH": "/usr/bin:/bin"}, probe_timeout=60)
    assert why is not None and ":97" in why


def test_bad_input_before_the_display(monkeypatch: pytest.MonkeyPatch) -> None:
    _no_display(monkeypatch)
    with pytest.raises(UsageError, match="--speed"):
        args = _parse(["view", "paper_case3", "--speed", "0"])
        args.func(args)
    with pytest.raises(BadInput, match="no_such_scenario"):
        args = _parse(["view", "no_such_scenario"])
        args.func(args)


def test_set_seed_and_duration_reach_the_viewer_as_in_twir_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """--duration sets the duration (a longer one than the file's is not clamped), as in run and
    render; --set and --seed are applied."""
    from twir_mj.envs import viewer

    seen = {}

    def run_viewer(scenario, **kwargs):
        seen.update(scenario=scenario, **kwargs)
        return "done"

    monkeypatch.setattr(viewer, "require_display", lambda *a, **k: None)
    monkeypatch.setattr(viewer, "run_viewer", run_viewer)
    args = _parse(["view", "paper_case3", "--duration", "25", "--seed", "3", "--set", "plant.friction=1.0", "--speed", "0.5"])
    assert args.func(args) == 0
    s = seen["scenario"]
    assert load_scenario(resolve_scenario("paper_case3")).duration == 20.0
    assert (s.duration, s.seed, s.plant.friction) == (25.0, 3, 1.0) and s.steps == 25_000
    assert seen["speed"] == 0.5 and seen["scenario_arg"] == "paper_case3"
    with pytest.raises(BadInput, match="--duration"):
        args = _parse(["view", "paper_case3", "--duration", "0.0005"])
        args.func(args)


# --------------------------------------------------------------------------------------------
# The session behind the window


def _case3(duration: float = 0.4):
    return shortened(load_scenario(resolve_scenario("paper_case3")), duration)


def test_session_runs_the_scenarios_closed_loop_at_the_clocks_pace() -> None:
    scenario = _case3(0.3)
    s = ViewSession(scenario, speed=0.5)
    assert s.tick(100.0) == 0  # the first tick sets the pace
    assert s.tick(100.2) == 100  # 0.2 s of wall time at half speed: 0.1 s of simulated time
    s.on_key(KEY_EQUAL)  # faster: 1×
    assert s.tick(100.25) == 0 and s.speed == 1.0  # a speed change re-sets the pace
    while not s.ended:
        s.tick(s._clock[0] + 10.0)
    assert s.ended == "completed" and s.t == pytest.approx(0.3)
    run = simulate(scenario, "mujoco")
    np.testing.assert_array_equal(s.batch.x_true[0], run.logs["x_true"][-1])  # the run `twir run` logs
    np.testing.assert_array_equal(s.batch.d_hat[0], run.d_hat[-1])
    s.on_key(KEY_MINUS)
    s.tick(0.0)
    assert s.speed == 0.5


def test_keys_pause_step_and_push() -> None:
    s = ViewSession(_case3(), speed=1.0, paused=True)
    assert s.tick(0.0) == 0 and s.tick(5.0) == 0  # paused: the clock does not run it
    for _ in range(3):
        s.on_key(KEY_RIGHT)
    assert s.tick(5.0) == 3 and s.batch.k[0] == 3
    s.on_key(KEY_SPACE)  # run
    s.tick(6.0)
    assert s.tick(6.01) == 10
    calm = ViewSession(_case3(), speed=1.0)
    calm.tick(0.0)
    calm.tick(0.013)
    assert calm.batch.k[0] == s.batch.k[0] == 13
    np.testing.assert_array_equal(calm.batch.x_true[0], s.batch.x_true[0])
    s.on_key(KEY_UP)  # push forward, along the heading, from now on for PUSH_DURATION
    calm_f, pushed_f = [], []
    for w in np.arange(1, 41) * 1e-3:
        calm.tick(0.013 + w)
        s.tick(6.01 + w)
        calm_f.append(calm.batch.f_push[0].copy())
        pushed_f.append(s.batch.f_push[0].copy())
    psi = s.batch.x_true[0, S.PSI]
    assert np.max(np.linalg.norm(pushed_f, axis=1)) == pytest.approx(PUSH_FORCE) and not np.any(calm_f)
    assert np.dot(pushed_f[0], [np.cos(psi), np.sin(psi)]) > 0.99 * PUSH_FORCE
    assert s.batch.x_true[0, S.DX] > calm.batch.x_true[0, S.DX] + 1e-3  # pushed forward
    s.on_key(KEY_DOWN)
    s.tick(7.0)
    assert len(s.pushes.added) == 2 and s.pushes.added[1].force[0] * pushed_f[0][0] < 0


def test_session_decorates_the_scene_and_writes_the_overlay() -> None:
    import mujoco

    s = ViewSession(shortened(load_scenario(resolve_scenario("paper_case4_tracking")), 0.2))
    s.tick(0.0)
    s.tick(0.05)
    scene = mujoco.MjvScene(s.model, maxgeom=2000)
    s.decorate(scene)
    n = scene.ngeom
    assert n > 150  # the circle's path (160 segments), the marker and four bars
    s.decorate(scene)
    assert scene.ngeom == n  # replaced each frame, not piled up
    left, right = s.texts()
    assert left.count("\n") == right.count("\n") and "d_hat" in left and "Space" in left
    s.close()


# --------------------------------------------------------------------------------------------
# run_viewer's loop, against a stand-in for mujoco.viewer's window (no display needed)


class _FakeHandle:
    """The part of mujoco.viewer.Handle that run_viewer uses: a real camera and user scene, the
    calls recorded, each checked against the real Handle's signature; `script` presses keys
    through the key callback after frame i ({i: [keycodes]}); the window "closes" after `frames`."""

    def __init__(self, model, key_callback, frames: int, script: dict[int, list[int]]) -> None:
        import mujoco
        import mujoco.viewer

        self._real = mujoco.viewer.Handle
        self.model = model
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, maxgeom=mujoco.viewer._Simulate.MAX_GEOM)
        self.key_callback, self.frames, self.script = key_callback, frames, script
        self.frame = 0
        self.texts: list = []
        self.ngeom: list[int] = []

    def _check(self, name: str, *args) -> None:
        import inspect

        inspect.signature(getattr(self._real, name)).bind(self, *args)

    def __enter__(self) -> _FakeHandle:
        assert hasattr(self._real, "__enter__")
        return self

    def __exit__(self, *exc) -> None:
        return None

    def lock(self):
        import contextlib

        self._check("lock")
        return contextlib.nullcontext()

    def is_running(self) -> bool:
        self._check("is_running")
        return self.frame < self.frames

    def set_texts(self, texts) -> None:
        self._check("set_texts", texts)
        _, _, left, right = texts  # one (font, gridpos, text1, text2) tuple
        assert isinstance(left, str) and isinstance(right, str)
        self.texts.append(texts)

    def sync(self) -> None:
        self._check("sync")
        self.ngeom.append(self.user_scn.ngeom)
        for key in self.script.get(self.frame, []):
            self.key_callback(key)
        self.frame += 1


def _fake_viewer(monkeypatch: pytest.MonkeyPatch, frames: int, script: dict[int, list[int]] | None = None) -> list:
    """Replace the display check and mujoco.viewer.launch_passive; returns the handles made."""
    import inspect

    import mujoco.viewer

    from twir_mj.envs import viewer

    real = inspect.signature(mujoco.viewer.launch_passive)
    made: list[_FakeHandle] = []

    def launch_passive(model, data, **kwargs):
        real.bind(model, data, **kwargs)
        made.append(_FakeHandle(model, kwargs["key_callback"], frames, script or {}))
        return made[-1]

    monkeypatch.setattr(viewer, "require_display", lambda *a, **k: None)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    return made


def _shown(handle: _FakeHandle, label: str) -> str:
    """The overlay's value of row `label` in the last frame."""
    _, _, left, right = handle.texts[-1]
    return dict(zip(left.split("\n"), right.split("\n")))[label]


def test_run_viewer_plays_the_run_into_the_window(monkeypatch: pytest.MonkeyPatch) -> None:
    import mujoco

    from twir_mj.envs.viewer import run_viewer

    made = _fake_viewer(monkeypatch, frames=24)  # 24 frames at 60 fps: 0.4 s at 1×, the run is 0.05 s
    ended = run_viewer(_case3(0.05), speed=1.0)
    (h,) = made
    assert ended == "completed" and h.frame == 24
    assert h.cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING and h.cam.trackbodyid == h.model.body("chassis").id
    assert min(h.ngeom) > 0  # the reference and the d̂ / d bars drawn into the scene, every frame
    assert h.texts[-1][1] == mujoco.mjtGridPos.mjGRID_TOPLEFT
    assert _shown(h, "t").startswith("0.050 s (completed")


def test_run_viewer_keys_reach_the_session(monkeypatch: pytest.MonkeyPatch) -> None:
    """Keys pressed in the window (the key callback): → steps while paused, = doubles the speed."""
    from twir_mj.envs.viewer import run_viewer

    made = _fake_viewer(monkeypatch, frames=6, script={1: [KEY_RIGHT, KEY_RIGHT, KEY_RIGHT], 3: [KEY_EQUAL]})
    assert run_viewer(_case3(0.2), speed=0.5, paused=True) == ""  # the window closed first
    (h,) = made
    assert _shown(h, "t") == "0.003 s (paused, 1x)"


def test_run_viewer_on_macos_without_mjpython_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import mujoco.viewer

    from twir_mj.envs.viewer import run_viewer

    made = _fake_viewer(monkeypatch, frames=1)
    monkeypatch.setattr(sys, "platform", "darwin")
    monkeypatch.setattr(mujoco.viewer, "_MJPYTHON", None, raising=False)
    with pytest.raises(UsageError, match="mjpython") as err:
        run_viewer(_case3(0.05))
    assert "\n" not in str(err.value) and not made
