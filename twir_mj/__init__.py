"""twir_mj: a MuJoCo testbed for two-wheeled inverted robots (see README.md)."""

import os
import sys

# The testbed's linear algebra is on 6×6 matrices, where BLAS threads only cost. With two runs
# side by side on a 2-core machine (pytest -n 2, `twir reproduce --workers 2`), a 2-thread OpenBLAS
# made hinf_relin's per-period Riccati solve 3.4–13.8 ms instead of 0.7–0.9 ms (4–17× over runs)
# (benchmarks/bench_blas_threads.py). A value the user set wins; this must run before numpy is
# first imported, so it holds when twir_mj is imported before numpy (as the `twir` command does).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# MuJoCo fixes its OpenGL backend when it is first imported. On a machine without a display its
# default (GLFW) cannot render, so a program that simulates and then renders in one process
# (a notebook, the Gymnasium env's rgb_array) would fail; headless, default to EGL, marked as our
# default so that twir_mj.output.render.select_backend may still choose OSMesa before MuJoCo is loaded.
_headless = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
if "MUJOCO_GL" not in os.environ and _headless and "mujoco" not in sys.modules:
    os.environ["MUJOCO_GL"] = "egl"
    os.environ["TWIR_MJ_DEFAULT_GL"] = "egl"

__version__ = "0.1.0"


# --- The public face (issue 18): lazily, so that `import twir_mj` loads neither MuJoCo nor the
# library until a name is used. Old dotted module names (twir_mj.sim as a module, twir_mj.control,
# …) are aliased to their new places for one release by twir_mj._moved, with a DeprecationWarning.
from twir_mj import _moved as _moved  # noqa: E402  (standard library only)

_moved.install()

_PUBLIC: dict[str, str] = {
    "load_scenario": "twir_mj.scenario.schema",
    "simulate": "twir_mj.sim.loop",
    "simulate_batch": "twir_mj.batch.engine",
    "Environment": "twir_mj.sim.environment",
    "make_plant": "twir_mj.plants",
    "build_model": "twir_mj.plants.mjcf",
    "Params": "twir_mj.model.params",
}
"""The user's API at the root: name → the module that holds it (imported on first use)."""
__all__ = [*_PUBLIC, "__version__"]


__getattr__, __dir__ = _moved.package_face(__name__, _PUBLIC)  # imported on first use
