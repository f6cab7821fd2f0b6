"""MuJoCo's physics steps of a control period, in C (twir_mj/kernels/_steps.c), bound to the MuJoCo
library the Python bindings loaded: `steps` is the one implementation of `MujocoPlant.advance`'s steps.

`steps(model, data, ctrl, left, right, u, d, xfrc, chassis, push, first, count, finish)` writes the
controls u + d_i (and the push p_i on body `chassis`) of steps first … first + count − 1, each
followed by mj_step2 and mj_step1 (the last one's mj_step1 only if `finish`: the plant measures the
accelerometer or runs its hook between them). A MuJoCo error raises mujoco.FatalError, as the
bindings' own mj_step2 does; warnings reach the bindings' handlers as before. `warned(counts, which)`:
whether MuJoCo counted any of the warnings `which` (an intp array) in data.warning.number (a view).
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco

from twir_mj.kernels import _steps  # type: ignore[attr-defined]  # the C kernel (kernels/_steps.c)

__all__ = ["steps", "warned", "library_path"]


def library_path() -> str:
    """The MuJoCo shared library inside the mujoco package (the one its bindings link)."""
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "libmujoco*.dylib"))
                   + glob.glob(os.path.join(folder, "mujoco.dll")))
    if not found:
        raise ImportError(f"MuJoCo's shared library was not found in {folder}")
    return found[0]


def _bind() -> None:
    lib = ctypes.CDLL(library_path())  # already loaded by the bindings: the same library, the same globals

    def address(name: str) -> int:
        return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0)

    _steps.bind(address("mj_step1"), address("mj_step2"), address("_mjPRIVATE_setTlsLogHandler"),
                address("_mjPRIVATE_getGlobalLogHandler"), mujoco.FatalError)


_bind()
steps = _steps.steps
warned = _steps.warned
