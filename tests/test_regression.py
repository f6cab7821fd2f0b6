"""The paper-case logs are the regression oracle: every restructuring keeps them.

tests/golden/paper_cases.npz holds every 500th row (0.5 s) of the logs of the seven paper
scenarios on both plants, as recorded before the step-level environment, the controller registry
and the lean MuJoCo loop were introduced. Restructuring that keeps the arithmetic reproduces them
bit for bit on the machine that recorded them; elsewhere floating-point libraries may differ in
the last digit, and the stable closed loops keep such differences near 1e-15, so the tolerance
is PAPER_LOG_TOL, far below any physical effect and far above rounding.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).resolve().parent / "golden" / "paper_cases.npz"
STRIDE = 500
"""Rows between two recorded rows (0.5 s at T_s = 1 ms)."""
PAPER_LOG_TOL = 1e-10
"""Absolute tolerance [SI units of each array] between a run and the recorded log."""
ARRAYS = ("x", "x_true", "u", "u_applied", "d_hat", "d_true", "pos_xy")
with np.load(GOLDEN) as _golden:
    CASES = sorted({key.split("__")[0] for key in _golden.files})
    """The recorded scenarios (the seven paper cases): whatever the golden file holds is checked."""


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
@pytest.mark.parametrize("name", CASES)
def test_paper_case_log_is_unchanged(run_case, name: str, plant: str) -> None:
    result = run_case(name, plant)
    arrays = result.arrays()
    with np.load(GOLDEN) as golden:
        key = f"{name}__{plant}"
        assert result.status == str(golden[f"{key}__status"])
        assert len(result.t) == int(golden[f"{key}__n_rows"])
        for arr in ARRAYS:
            np.testing.assert_allclose(arrays[arr][::STRIDE], golden[f"{key}__{arr}"], rtol=0, atol=PAPER_LOG_TOL, err_msg=arr)
