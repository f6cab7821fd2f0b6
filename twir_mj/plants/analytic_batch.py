"""The analytic plant for n robots at once: eq. (5) integrated with classical RK4, robot by robot.

`AnalyticBatch` holds robot i's state y_i = [paper state (6), x_w, y_w] (component-major, (8, n))
and its own parameter set, and advances a subset of the robots by one control period with the
single plant's own C kernel (`twir_mj.kernels._rk4`, `AnalyticPlant.advance`: level floor, no
payload), one call for all of them: each robot's state is its single run's bit for bit. The inputs
d(t) and pushes come as tables sampled at the RK4 stages' times (`stage_times`), laid out
(substeps, 3 stages, 2, robots).

A robot whose state stops being finite is flagged (`advance` returns it); the caller re-runs it
alone, where the scalar plant says why (the reason of summary.json). This module imports no MuJoCo.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from twir_mj.kernels import _rk4  # type: ignore[attr-defined]  # the C kernel of the period (kernels/_rk4.c)
from twir_mj.model.params import Params
from twir_mj.model.state import NX
from twir_mj.plants.analytic import kernel_constants, stage_times

__all__ = ["NY", "XW", "YW", "AnalyticBatch", "stage_times"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]

XW, YW = NX, NX + 1
"""Rows of the floor path (x_w, y_w) [m] in the batch's state."""
NY = NX + 2


class AnalyticBatch:
    """n analytic plants (module docstring); robot i has parameters params[i] and timestep
    duration / substeps per control period."""

    measures_contact = False
    """No contact forces: `contacts` writes NaN (`plants.api.BatchPlant`)."""

    def __init__(self, params: list[Params], substeps: int = 2, h: Array | None = None) -> None:
        self.n = len(params)
        self.substeps = substeps
        self.h = np.zeros(self.n) if h is None else h  # each robot's RK4 step [s] (control period / substeps)
        self.y = np.zeros((NY, self.n))  # component-major: y[S.THETA] is every robot's θ
        constants = [kernel_constants(p) for p in params]  # the single plant's, level floor
        self._k = np.array([k for k, _ in constants]).reshape(self.n, -1)  # (n, 15)
        self._k_push = np.array([kp for _, kp in constants]).reshape(self.n, -1)  # (n, 9)

    def set_state(self, i: int, x: Array, xy: Array) -> None:
        """Robot i's paper state x (6,) and floor position (x_w, y_w) (2,) [m]."""
        self.y[:NX, i] = x
        self.y[XW:, i] = xy

    @classmethod
    def from_plants(cls, plants: list[Any], substeps: int, h: Array) -> AnalyticBatch:
        """The batch of analytic plants `plants` (reset), each robot at its plant's sensed state
        and floor position, RK4 steps of h (n,) [s]."""
        batch = cls([p.params for p in plants], substeps, h)
        for i, p in enumerate(plants):
            batch.set_state(i, p.sense(), p.position_xy())
        return batch

    def sense(self, rows: Rows | slice, x_out: Array, xy_out: Array) -> None:
        """Paper states (m, 6) and floor positions (m, 2) [m] of robots `rows` into x_out, xy_out."""
        y = self.y
        x_out[...] = y[:NX, rows].T
        xy_out[...] = y[NX:, rows].T

    def contacts(self, rows: Rows | slice, out: Array) -> None:
        """None measured: NaN into out (m, 2, 3)."""
        out[...] = np.nan

    def close(self) -> None:
        """Nothing to stop."""

    def advance(self, rows: Rows, u: Array, d: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        """Hold torques u (m, 2) [N·m] on robots `rows` (m,; sorted) over one control period of
        `substeps` RK4 steps of `h` each: each robot by the single plant's C kernel
        (`_rk4.advance_rows`, `AnalyticPlant.advance`'s arithmetic, so its bits).

        d: (substeps, analytic.STAGES, 2, n) every robot's input disturbance at the stage times
        (`stage_times`) [N·m]; push: None, or the same of the pushes [N], acting on the
        robots `pushed` (n,) bool. Returns the robots (of `rows`) whose state is no longer finite."""
        with_push = push is not None and bool(pushed.any())
        return _rk4.advance_rows(self.y, self._k, self._k_push, np.ascontiguousarray(u, dtype=np.float64),
                                 np.ascontiguousarray(d), np.ascontiguousarray(push) if with_push else None,
                                 np.ascontiguousarray(pushed, dtype=np.bool_), np.ascontiguousarray(rows, dtype=np.intp),
                                 self.h)
