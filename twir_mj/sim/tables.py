"""The batched engine's per-block signal tables: d(t), pushes, x_d(t) and sensor noise of every
fast-path robot, computed for BLOCK_PERIODS control periods at once (bounds memory).

Robots whose signals are equal (reference, d(t), pushes, control period, physics steps, rows) are
sampled once per block and written to every member's column; each robot's noise comes from its
own default_rng(seed), drawn block after block in the order of the single run.
"""

from __future__ import annotations

from typing import Any, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.state import NU, NX
from twir_mj.plants.analytic import STAGES, stage_times
from twir_mj.signals.sampling import sample_inputs, sample_reference

__all__ = ["BLOCK_PERIODS", "BlockTables", "TableRobot", "hashable"]

Array = NDArray[np.float64]

BLOCK_PERIODS = 256
"""Control periods whose input, reference and noise tables are computed at once (bounds memory)."""


class TableRobot(Protocol):
    """What the tables read of one robot (the engine's `_Robot`)."""

    reference: Any
    disturbance: Any
    pushes: Any
    Ts: float
    substeps: int
    h: float
    n_rows: int
    last: int  # the last row logged; −1 while it runs
    rng: np.random.Generator | None
    noise_std: Array


def hashable(obj: object) -> object:
    """obj as a dict key: itself where it hashes (equal signals compare equal), else its identity."""
    try:
        hash(obj)
    except TypeError:
        return ("id", id(obj))
    return obj


class BlockTables:
    """The tables of the block of periods holding k, after `load(k)`, period-major:
    t_ref, t_dref (K, n, 6) x_d(t_k), ẋ_d(t_k); t_d (K, n, 2) d(t_k); t_push (K, n, 2) the push at
    t_k; t_noise (K, n, 6) the sensor noise; t_in (and t_in_push where a robot is pushed) d(t) and
    the push at the plant's own instants: (K, substeps, STAGES, 2, n) for the analytic plant (each
    RK4 stage reads a contiguous (robots,) row), (K, n, substeps, 2) for MuJoCo. Row k − k0."""

    def __init__(self, robots: Sequence[TableRobot], analytic: bool, substeps: int, pushed: bool) -> None:
        self.robots, self.analytic, self.substeps, self.pushed = robots, analytic, substeps, pushed
        self.n = len(robots)
        self.block = -1
        self.k0 = 0
        self._groups: list[tuple[tuple[Any, ...], list[int]]] | None = None

    def load(self, k: int) -> None:
        """Compute the tables of the block holding period k (nothing if they are loaded)."""
        b = k // BLOCK_PERIODS
        if b == self.block:
            return
        self.block = b
        k0 = self.k0 = b * BLOCK_PERIODS
        K = BLOCK_PERIODS
        n, S_, analytic = self.n, self.substeps, self.analytic
        self.t_ref = np.zeros((K, n, NX))
        self.t_dref = np.zeros((K, n, NX))
        self.t_d = np.zeros((K, n, NU))
        self.t_push = np.zeros((K, n, 2))
        self.t_noise = np.zeros((K, n, NX))
        shape = (K, S_, STAGES, NU, n) if analytic else (K, n, S_, NU)
        self.t_in = np.zeros(shape)
        self.t_in_push = np.zeros(shape) if self.pushed else None
        cache: dict[Any, Any] = {}
        for (reference, disturbance, pushes, Ts, substeps, h, n_rows), members in self.signal_groups():
            m = max(0, min(K, n_rows - k0))
            idx = np.array([i for i in members if not 0 <= self.robots[i].last < k0], dtype=np.intp)  # not ended
            if m == 0 or not len(idx):
                continue
            t = np.arange(k0, k0 + m) * Ts  # t_k as Environment.times
            key = ("ref", hashable(reference), Ts, m)
            if key not in cache:
                cache[key] = sample_reference(reference, t)
            xd, dxd = cache[key]
            self.t_ref[:m, idx], self.t_dref[:m, idx] = xd[:, None], dxd[:, None]
            key = ("d", hashable(disturbance), Ts, m)
            if key not in cache:
                cache[key] = sample_inputs(disturbance, t)
            self.t_d[:m, idx] = cache[key][:, None]
            key = ("ts", Ts, substeps, h, m)
            if key not in cache:
                if analytic:
                    cache[key] = stage_times(t, Ts, substeps)  # (m, substeps, STAGES)
                else:
                    cache[key] = t[:, None] + np.arange(substeps)[None, :] * h  # t0 + i h
            ts = cache[key]
            key = ("in", hashable(disturbance), Ts, substeps, h, m)
            if key not in cache:
                cache[key] = sample_inputs(disturbance, ts)
            if analytic:  # (m, substeps, STAGES, 2) onto every member's column
                self.t_in[:m, :substeps, ..., idx] = cache[key][..., None]
            else:
                self.t_in[:m, idx, :substeps] = cache[key][:, None]
            if pushes is not None:
                self.t_push[:m, idx] = sample_inputs(pushes, t)[:, None]
                if self.t_in_push is not None:
                    p = sample_inputs(pushes, ts)
                    if analytic:
                        self.t_in_push[:m, :substeps, ..., idx] = p[..., None]
                    else:
                        self.t_in_push[:m, idx, :substeps] = p[:, None]
        for i, r in enumerate(self.robots):  # each robot's own noise stream, block after block
            if r.rng is None or 0 <= r.last < k0:
                continue
            m = max(0, min(K, r.n_rows - k0))
            if m:
                self.t_noise[:m, i] = r.noise_std * r.rng.standard_normal((m, NX))

    def signal_groups(self) -> list[tuple[tuple[Any, ...], list[int]]]:
        """The robots grouped by what their tables depend on besides noise (reference, d(t),
        pushes, control period, physics steps, rows), made once: equal signals are sampled once
        per block and written to every member's column."""
        if self._groups is None:
            groups: dict[tuple[Any, ...], list[int]] = {}
            first: dict[tuple[Any, ...], tuple[Any, ...]] = {}
            for i, r in enumerate(self.robots):
                key = (hashable(r.reference), hashable(r.disturbance), hashable(r.pushes), r.Ts, r.substeps, r.h, r.n_rows)
                first.setdefault(key, (r.reference, r.disturbance, r.pushes, r.Ts, r.substeps, r.h, r.n_rows))
                groups.setdefault(key, []).append(i)
            self._groups = [(first[key], members) for key, members in groups.items()]
        return self._groups
