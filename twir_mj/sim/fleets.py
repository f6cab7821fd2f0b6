"""`EnvironmentFleet`: n robots, each its own `sim.environment.Environment` (every condition of
the scenario: slope, payload, friction change, IMU, motor), as a `sim.period.Fleet`.

Used by `simulate` (n = 1), by the batched engine for the robots its arrays do not model, and by
the Gymnasium engine (`envs.core`). The Environment calls, and their order, are those of the
period (`sim.period`): reset → observe t_0; actuate; advance → observe t_{k+1}.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.sim.environment import Environment, Observation
from twir_mj.sim.period import Index, Log

__all__ = ["EnvironmentFleet"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]


class EnvironmentFleet:
    """Robots as Environments (`envs[i]` is robot i); `obs[i]` its last observation.

    Args:
        envs: the robots' environments (reset by `reset`, not before).
        pool: advance the robots on this thread pool (None: in the calling thread).
    """

    def __init__(self, envs: Sequence[Any], pool: ThreadPoolExecutor | None = None) -> None:
        self.envs = list(envs)
        self.n = len(self.envs)
        self.n_rows = np.array([e.n_periods + 1 for e in self.envs], dtype=np.intp)
        self.Ts = np.array([e.control_period for e in self.envs], dtype=np.float64)
        self.obs: list[Observation | None] = [None] * self.n
        self.pool = pool

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: all but the thread pool (its owner gives the copy its own)."""
        return self.__dict__ | {"pool": None}

    def reset(self, rows: Sequence[int], seeds: Sequence[int | None]) -> None:
        """Start robots `rows` anew (`Environment.reset(seed)`): their observation of t_0."""
        for i, seed in zip(rows, seeds):
            self.obs[i] = self.envs[i].reset(seed)

    def observe(self, k: int, rows: Rows, ix: Index, log: Log, row: int | None = None) -> None:
        """Write the robots' current observations into log row `row` (default k); their first
        observation is made by `reset` (robots never reset are reset here, with their scenario's seed)."""
        r = k if row is None else row
        for i in rows.tolist():
            obs = self.obs[i]
            if obs is None:
                obs = self.obs[i] = self.envs[i].reset(None)
            log.x[r, i], log.x_true[r, i], log.x_ref[r, i], log.dx_ref[r, i] = obs.x, obs.x_true, obs.ref.x, obs.ref.dx
            log.d_true[r, i], log.f_push[r, i], log.pos_xy[r, i] = obs.d_true, obs.f_push, obs.pos_xy

    def actuate(self, rows: Rows, u: Array) -> Array:
        envs = self.envs
        return np.array([envs[i].actuate(u[j]) for j, i in enumerate(rows.tolist())], dtype=np.float64).reshape(len(rows), 2)

    def advance(self, k: int, rows: Rows, ix: Index, u_applied: Array) -> list[int]:
        """Each robot's environment advanced (a plant that diverges says so through its state)."""
        envs, obs, robots = self.envs, self.obs, rows.tolist()
        if self.pool is None or len(robots) < 2:
            for j, i in enumerate(robots):
                obs[i] = envs[i].advance(u_applied[j])
        else:
            for i, o in zip(robots, self.pool.map(lambda j: envs[robots[j]].advance(u_applied[j]), range(len(robots)))):
                obs[i] = o
        return []

    def failure_reason(self, i: int) -> str:
        return str(self.envs[i].plant.failure_reason)

    def finish(self, i: int, k: int) -> None:
        """Nothing to stop: an Environment prepares nothing ahead."""
