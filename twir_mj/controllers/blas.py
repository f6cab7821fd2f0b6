"""numpy's own BLAS, bound for the C kernel of the paper's observer and laws (twir_mj/kernels/_linear.c).

The kernel computes each matrix–vector product by the dgemv call numpy's np.dot makes, in the BLAS
library numpy loaded (its wheel's scipy-openblas, ILP64), so its results are np.dot's bits. That is
checked here once, on a product of the sizes the controllers use: a kernel that would not give
np.dot's bits is not used silently, the import fails and says why.
"""

from __future__ import annotations

import ctypes
import glob
import os

import numpy as np

from twir_mj.kernels import _linear  # type: ignore[attr-defined]  # the C kernel (kernels/_linear.c)

__all__ = ["kernel"]

_SYMBOLS = (("scipy_cblas_dgemv64_", 8), ("cblas_dgemv64_", 8), ("scipy_cblas_dgemv", 4), ("cblas_dgemv", 4))
"""cblas_dgemv's names in the BLAS builds numpy's wheels bundle, with the size of their integers."""


def _numpy_blas() -> tuple[int, int, str]:
    """(address of cblas_dgemv, integer bytes, library) of the BLAS numpy's wheel bundles."""
    root = os.path.dirname(os.path.dirname(np.__file__))
    folders = [os.path.join(root, "numpy.libs"), os.path.join(os.path.dirname(np.__file__), ".dylibs")]
    libraries = sorted(p for f in folders for p in glob.glob(os.path.join(f, "*openblas*")))
    for path in libraries:
        lib = ctypes.CDLL(path)  # already loaded by numpy: the same library
        for name, size in _SYMBOLS:
            fn = getattr(lib, name, None)
            if fn is not None:
                return int(ctypes.cast(fn, ctypes.c_void_p).value or 0), size, path
    raise ImportError(f"numpy's BLAS (an openblas library with cblas_dgemv) was not found in {', '.join(folders)}")


def _bind() -> None:
    address, size, path = _numpy_blas()
    _linear.bind(address, size)
    rng = np.random.default_rng(22)
    for rows, cols in ((2, 6), (6, 6), (6, 2)):
        A, x, out = rng.standard_normal((rows, cols)), rng.standard_normal(cols), np.empty(rows)
        _linear.product(A, x, out)
        if not np.array_equal(out.view(np.uint64), np.dot(A, x).view(np.uint64)):
            raise ImportError(f"the controllers' C kernel does not give np.dot's bits with {path}: numpy uses another BLAS")


_bind()
kernel = _linear
"""The bound kernel: `product`, `observe`, `feedback`, `tracking` (_linear.c's header)."""
