"""A run, live: `twir view SCENARIO` in MuJoCo's interactive viewer.

The scene shows the robot as MuJoCo simulates it, the reference as `twir render` draws it and
the observer at work, d̂ against d above the wheels (`twir_mj.output.frames.LiveScene`, the same
decorations as the Gymnasium environments' rgb_array frames).

`twir view` (`run_viewer`): the scenario's closed loop (the same steps as `twir run`, through
`twir_mj.envs.core.RobotBatch`), paced to the wall clock at `speed` × real time, shown with
`mujoco.viewer.launch_passive`. Keys (the passive viewer leaves them free):
    Space       pause / resume
    →           one control period, while paused
    ↑ / ↓       push the robot forward / backward along its heading (PUSH_FORCE for PUSH_DURATION)
    - / =       half / double the speed
A push from a key is a `disturbances.Push` added to the run's pushes from the next period on;
it is part of the run (f_push), unlike the viewer's own mouse perturbation (Ctrl + drag), which
acts on the MuJoCo data between periods only.

Without a display (no DISPLAY or WAYLAND_DISPLAY on Linux, or no GLFW window can be opened
there) `run_viewer` raises UsageError (exit 2, one line) and suggests `twir render`. The window
needs a desktop and has not been run by the tests; `ViewSession`, which holds everything but the
window (the clock, the keys, the decorations), is tested, and so is `run_viewer`'s loop against a
stand-in for MuJoCo's viewer handle (tests/test_view.py).
"""

from __future__ import annotations

import math
import os
import queue
import subprocess
import sys
import threading
import time
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import UsageError
from twir_mj.scenario.schema import Scenario
from twir_mj.model.state import S

__all__ = [
    "display_problem",
    "require_display",
    "check_speed",
    "LivePushes",
    "ViewSession",
    "run_viewer",
    "KEYS",
    "PUSH_FORCE",
    "PUSH_DURATION",
]

Array = NDArray[np.float64]

PUSH_FORCE = 20.0
"""[N] horizontal force of a push key (as scenarios/push.yaml)."""
PUSH_DURATION = 0.05
"""[s] how long a push key pushes."""

KEY_SPACE, KEY_RIGHT, KEY_DOWN, KEY_UP, KEY_MINUS, KEY_EQUAL = 32, 262, 264, 265, 45, 61  # GLFW key codes
KEYS = {
    "Space": "pause / resume",
    "Right": "one control period (paused)",
    "Up/Down": "push forward / backward",
    "-/=": "slower / faster",
}
"""The viewer's keys, as its overlay lists them."""

_PROBE = (
    "import sys, glfw\n"
    "if not glfw.init(): sys.exit(3)\n"
    "glfw.window_hint(glfw.VISIBLE, glfw.FALSE)\n"
    "w = glfw.create_window(32, 32, 'twir view probe', None, None)\n"
    "if not w: sys.exit(4)\n"
    "glfw.make_context_current(w); glfw.destroy_window(w); glfw.terminate()\n"
)


# --------------------------------------------------------------------------------------------
# The display


def display_problem(environ: dict[str, str] | None = None, probe_timeout: float = 30.0) -> str | None:
    """Why no interactive window can be opened here, or None when one can.

    On Linux and the BSDs: neither DISPLAY nor WAYLAND_DISPLAY set, or GLFW cannot initialise or
    open a GL window there (tried in a subprocess: a failed GL initialisation cannot be undone
    in-process, and the viewer's own thread would wait forever on one)."""
    env = dict(os.environ if environ is None else environ)
    if sys.platform.startswith(("win", "cygwin", "darwin")):
        return None
    shown = [f"{k}={env[k]}" for k in ("DISPLAY", "WAYLAND_DISPLAY") if env.get(k)]
    if not shown:
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=probe_timeout, check=False
        )
    except subprocess.TimeoutExpired:
        return f"opening a window on {', '.join(shown)} timed out"
    except OSError as exc:
        return f"cannot start the display probe ({exc})"
    if done.returncode == 0:
        return None
    what = {3: "GLFW cannot initialise", 4: "GLFW cannot open an OpenGL window"}.get(done.returncode, "the display probe failed")
    return f"{what} on {', '.join(shown)}"


def require_display(scenario_arg: str = "SCENARIO", environ: dict[str, str] | None = None) -> None:
    """Raise UsageError (exit 2, one line, suggesting `twir render`) when there is no display."""
    why = display_problem(environ)
    if why is not None:
        raise UsageError(f"twir view: no display ({why}); use twir render {scenario_arg} -o clip.mp4")


# --------------------------------------------------------------------------------------------
# The interactive run


class LivePushes:
    """The scenario's pushes (or none) plus those the keys add: t [s] → world (F_x, F_y) [N]."""

    def __init__(self, scheduled: Callable[[float], Array] | None) -> None:
        self.scheduled = scheduled
        self.added: list[Any] = []

    def add(self, force_xy: Array, t_on: float, duration: float = PUSH_DURATION) -> None:
        from twir_mj.signals.disturbances import Push

        self.added.append(Push((float(force_xy[0]), float(force_xy[1])), float(t_on), float(duration)))

    def __call__(self, t: float) -> Array:
        total = self.scheduled(t) if self.scheduled is not None else np.zeros(2)
        for push in self.added:
            total = total + push(t)
        return total


def check_speed(speed: float) -> None:
    """Raise UsageError unless 0.001 ≤ speed ≤ 100 (times real time)."""
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 1e-3 <= speed <= 100):
        raise UsageError(f"--speed: expected 0.001 … 100 times real time (got {speed!r})")


class ViewSession:
    """The closed loop of `scenario` on the MuJoCo plant, paced to a clock and driven by keys:
    everything `twir view` does but open the window (see the module docstring).

    Args:
        scenario: the validated scenario.
        speed: simulated seconds per wall-clock second (1 = real time, 0.25 = four times slower).
        paused: start paused.
    """

    MAX_CATCH_UP = 0.1
    """[s of simulated time] most work done in one frame: a slower machine runs late, not stuck."""

    def __init__(self, scenario: Scenario, *, speed: float = 1.0, paused: bool = False) -> None:
        from twir_mj.envs.core import RobotBatch
        from twir_mj.output.frames import LiveScene
        from twir_mj.envs.spaces import reward_weights

        check_speed(speed)
        self.scenario = scenario
        self.speed = float(speed)
        self.paused = paused
        self.batch = RobotBatch(scenario, "mujoco", 1, residual=True, scale=1.0, weights=reward_weights(scenario.controller))
        self.env = self.batch.envs[0]
        self.pushes = LivePushes(self.env.pushes)
        self.env.pushes = self.pushes  # the Environment samples its `pushes` every physics step
        self.rows = np.zeros(1, dtype=np.intp)
        self.batch.reset(self.rows, [None])
        self.live = LiveScene(scenario)
        self.live.start(self.batch.pos_xy[0])
        self.keys: queue.SimpleQueue[int] = queue.SimpleQueue()
        self.ended = ""
        self.steps_pending = 0
        self._clock: tuple[float, float] | None = None  # (wall, simulated) when the pace was set

    @property
    def model(self) -> Any:
        return self.env.plant.model

    @property
    def data(self) -> Any:
        return self.env.plant.data

    @property
    def t(self) -> float:
        return float(self.batch.t[0])

    def on_key(self, keycode: int) -> None:
        """The viewer's key callback (its own thread): queued, acted on at the next `tick`."""
        self.keys.put(int(keycode))

    def _handle_keys(self) -> None:
        while True:
            try:
                key = self.keys.get_nowait()
            except queue.Empty:
                return
            if key == KEY_SPACE:
                self.paused = not self.paused
                self._clock = None
            elif key == KEY_RIGHT and self.paused:
                self.steps_pending += 1
            elif key in (KEY_UP, KEY_DOWN):
                psi = float(self.batch.x_true[0, S.PSI])
                sign = 1.0 if key == KEY_UP else -1.0
                self.pushes.add(sign * PUSH_FORCE * np.array([math.cos(psi), math.sin(psi)]), self.t)
            elif key in (KEY_MINUS, KEY_EQUAL):
                self.speed = min(100.0, max(1e-3, self.speed * (0.5 if key == KEY_MINUS else 2.0)))
                self._clock = None

    def step(self) -> bool:
        """One control period (the scenario's controller, no residual). False once the run ended."""
        if self.ended:
            return False
        _, terminated, truncated = self.batch.step(self.rows, np.zeros((1, 2)))
        if terminated[0]:
            self.ended = "FELL" if self.batch.fell[0] else "DIVERGED"
        elif truncated[0]:
            self.ended = "completed"
        return not self.ended

    def tick(self, wall: float) -> int:
        """Act on the keys, then run the periods due by wall-clock time `wall` [s]. Returns how many ran."""
        self._handle_keys()
        n = 0
        if self.paused or self.ended:
            while self.steps_pending and self.step():
                self.steps_pending -= 1
                n += 1
            self.steps_pending = 0
            return n
        if self._clock is None:
            self._clock = (wall, self.t)
        wall0, sim0 = self._clock
        due = sim0 + (wall - wall0) * self.speed
        limit = self.t + self.MAX_CATCH_UP
        Ts = self.scenario.control_period
        while self.t + 0.5 * Ts <= min(due, limit) and self.step():
            n += 1
        if due > limit:  # behind: run late rather than pile up work
            self._clock = (wall, self.t)
        return n

    def decorate(self, scene: Any) -> None:
        """Replace the geoms of `scene` (the viewer's user_scn) with this instant's decorations."""
        b = self.batch
        scene.ngeom = 0
        self.live.decorate(scene, int(b.k[0]), b.x_true[0], b.x_ref[0], b.pos_xy[0], b.d_hat[0], b.d_true[0])

    def texts(self) -> tuple[str, str]:
        """The overlay's two columns (labels, values)."""
        b = self.batch
        x = b.x_true[0]
        state = self.ended or ("paused" if self.paused else "running")
        rows = [
            ("scenario", self.scenario.name),
            ("t", f"{self.t:.3f} s ({state}, {self.speed:g}x)"),
            ("theta / psi", f"{x[S.THETA]:+.3f} / {x[S.PSI]:+.3f} rad"),
            ("d_hat L / R", f"{b.d_hat[0, 0]:+.3f} / {b.d_hat[0, 1]:+.3f} N m"),
            ("d L / R", f"{b.d_true[0, 0]:+.3f} / {b.d_true[0, 1]:+.3f} N m"),
            ("traction L / R", f"{b.traction[0, 0]:.3f} / {b.traction[0, 1]:.3f}"),
            ("slip", f"{b.slip[0] * 1000:+.2f} mm"),
            *KEYS.items(),
        ]
        return "\n".join(a for a, _ in rows), "\n".join(v for _, v in rows)

    def close(self) -> None:
        self.batch.close()


VIEWER_EXIT_WAIT = 2.0
"""How long [s] run_viewer waits for MuJoCo's viewer thread to stop after its handle is closed."""


def run_viewer(scenario: Scenario, *, speed: float = 1.0, paused: bool = False, scenario_arg: str = "SCENARIO") -> str:
    """Show the run in MuJoCo's interactive viewer until its window is closed. Returns how the run
    ended ("completed", "FELL", "DIVERGED", or "" when the window closed first).

    Raises:
        UsageError: no display (see `display_problem`), or macOS without mjpython.
    """
    require_display(scenario_arg)
    import mujoco
    import mujoco.viewer

    if sys.platform == "darwin" and getattr(mujoco.viewer, "_MJPYTHON", None) is None:
        raise UsageError("twir view: on macOS MuJoCo's viewer needs mjpython: run mjpython -m twir_mj view …")
    session = ViewSession(scenario, speed=speed, paused=paused)
    frame = 1.0 / 60.0
    before = set(threading.enumerate())
    try:
        with mujoco.viewer.launch_passive(session.model, session.data, key_callback=session.on_key) as handle:
            with handle.lock():
                handle.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
                handle.cam.trackbodyid = session.model.body("chassis").id
                handle.cam.distance, handle.cam.azimuth, handle.cam.elevation = 2.4, 60.0, -22.0
            while handle.is_running():
                start = time.perf_counter()
                session.tick(start)
                with handle.lock():
                    session.decorate(handle.user_scn)
                left, right = session.texts()
                handle.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, left, right))
                handle.sync()
                time.sleep(max(0.0, frame - (time.perf_counter() - start)))
    finally:
        # closing the handle only asks the viewer's thread to stop: wait for it before the model
        # and data go and the interpreter exits (after Ctrl-C or SIGTERM it otherwise drew into a
        # window GLFW's exit handler had destroyed: an X error and a hung or crashed process)
        for thread in set(threading.enumerate()) - before:
            thread.join(VIEWER_EXIT_WAIT)
        session.close()
    return session.ended
