"""Which headless OpenGL backend `mujoco.Renderer` uses here, and opening a renderer with it.

`mujoco.Renderer` takes its GL backend from MUJOCO_GL as it was when `mujoco` was first imported.
`select_backend()` keeps a MUJOCO_GL given by the user; otherwise it probes egl, then osmesa, each
in a subprocess (a failed GL initialisation cannot be undone in-process), and sets MUJOCO_GL to the
first that works, before anything imports mujoco. When none works, or mujoco was imported earlier
with a backend that cannot render here, it raises BackendError (exit 2) saying what to install or
set. Importing this module loads no MuJoCo.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from typing import Any

from twir_mj.errors import UsageError

__all__ = ["BackendError", "BACKENDS", "INSTALL_HINT", "probe_backend", "select_backend", "open_renderer"]

BACKENDS = ("egl", "osmesa")
"""Headless backends probed, in order, when MUJOCO_GL is not set."""

INSTALL_HINT = "install the system packages libegl1 libegl-mesa0 (EGL) or libosmesa6 (OSMesa)"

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
    """True when a tiny mujoco.Renderer works with MUJOCO_GL=name ("" = unset), in a subprocess
    given at most `timeout` [s]."""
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


def open_renderer(model: Any, height: int, width: int) -> Any:
    """A `mujoco.Renderer(model, height, width)` of frames `height`×`width` [px]; a GL
    initialisation failure becomes BackendError (one line). Call `select_backend()` first."""
    import mujoco

    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # noqa: BLE001 - any GL initialisation failure is the environment's
        first = (str(exc).strip().splitlines() or [""])[0]
        raise BackendError(
            f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}: cannot open an off-screen GL context "
            f"({type(exc).__name__}: {first}); set MUJOCO_GL before mujoco is imported, or {INSTALL_HINT}"
        ) from None
