"""The log-row kernel (`twir_mj.kernels._rows.put`, twir_mj/kernels/_rows.c): `logs[j][k] = rows[j]` for each j,
as numpy's assignment does, in one call; a pair that does not fit is refused before anything is
written (the loop then assigns with numpy, which converts lists and other dtypes)."""

from __future__ import annotations

import numpy as np
import pytest

from twir_mj.kernels._rows import put  # type: ignore[import-not-found]
from twir_mj.sim.loop import RunLog


def test_rows_are_copied_as_numpy_assigns_them():
    rng = np.random.default_rng(0)
    a, b = np.zeros((5, 6)), np.zeros((5, 2))
    x = rng.standard_normal(6)
    strided = rng.standard_normal((2, 3))[:, 1]  # a view with a stride of 3 values
    put(3, (a, b), (x, strided))
    assert np.array_equal(a[3], x) and np.array_equal(b[3], strided)
    assert not a[[0, 1, 2, 4]].any() and not b[[0, 1, 2, 4]].any()
    x[0] = np.nan
    put(0, (a,), (x,))
    assert np.isnan(a[0, 0]) and np.array_equal(a[0, 1:], x[1:])


@pytest.mark.parametrize(
    "logs, rows, error, words",
    [
        ((np.zeros((5, 6)), np.zeros((5, 2))), (np.ones(6), np.ones(3)), ValueError, "row 1: expected a float64 vector of 2 values"),
        ((np.zeros((5, 6)),), (np.ones(6, dtype=np.int64),), ValueError, "row 0: expected a float64 vector of 6 values"),
        ((np.zeros((5, 6)),), ([1.0] * 6,), ValueError, "row: expected a float64 vector"),
        ((np.zeros((5, 6))[:, ::2],), (np.ones(3),), ValueError, "log: expected a contiguous float64 matrix"),
        ((np.zeros((2, 6)),), (np.ones(6),), IndexError, "k: row 3 of 2"),
    ],
)
def test_a_pair_that_does_not_fit_is_refused_and_nothing_is_written(logs, rows, error, words):
    with pytest.raises(error) as info:
        put(3, logs, rows)
    assert words in str(info.value)
    assert not any(log.any() for log in logs)


def test_the_run_log_takes_lists_and_other_dtypes_as_numpy_does():
    log = RunLog(4)
    log.command(2, [1, 2], np.array([3, 4], dtype=np.int32), 1e-6)
    assert log.u[2].tolist() == [1.0, 2.0] and log.d_hat[2].tolist() == [3.0, 4.0] and log.compute[2] == 1e-6
    log.command(1, np.array([0.5, -0.5]), np.zeros(2), 0.0)
    assert log.u[1].tolist() == [0.5, -0.5]


def test_a_kernel_that_was_not_built_says_so_and_how(monkeypatch):
    import importlib

    import twir_mj.kernels as kernels

    def missing(name: str) -> object:
        raise ModuleNotFoundError(f"No module named {name!r}")

    monkeypatch.setattr(importlib, "import_module", missing)
    with pytest.raises(ImportError, match=r"C kernel _rk4 \(twir_mj/kernels/_rk4.c\) is not built: run `bash scripts/setup.sh`"):
        kernels.__getattr__("_rk4")
    with pytest.raises(AttributeError):
        kernels.__getattr__("_nothing")
