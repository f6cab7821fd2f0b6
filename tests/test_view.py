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
from twir_mj.scenario import load_scenario, shortened
from twir_mj.sim import simulate
from twir_mj.state import S
from twir_mj.viewer import (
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
