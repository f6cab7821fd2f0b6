"""The compiled arithmetic of a control period: small C extensions (this folder's `.c` files, built by
`pip install`, setup.py), each the one implementation of its piece and each giving the bits of the
Python and numpy code it replaced (docs/architecture.md, "The C kernels"):

- `_sensordata`: the paper state and the wheels' contacts from MuJoCo's sensordata, one robot or n;
- `_steps`: a control period's MuJoCo physics steps (bound by `plants.mujoco_steps`);
- `_rk4`: the analytic plant's RK4 period (eq. 5);
- `_linear`: the paper's observer (eq. 16, 24) and laws (31, 33) of one robot (bound by `controllers.blas`);
- `_rows`: a control instant's log rows in one call.

They import nothing of the package (the bottom of the layers); `_arrays.h` checks their numpy arguments.
"""

import importlib

_KERNELS = ("_sensordata", "_steps", "_rk4", "_linear", "_rows")


def __getattr__(name: str) -> object:
    """A kernel by name (`from twir_mj.kernels import _rk4`), imported on first use; one that is not
    there means the source tree's extensions were not built: say so, and how."""
    if name in _KERNELS:
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as e:
            raise ImportError(f"twir_mj's C kernel {name} (twir_mj/kernels/{name}.c) is not built: run "
                              "`bash scripts/setup.sh` or `pip install -e .` in the repository") from e
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
