"""The closed-loop control period, once, for N robots (N = 1 for `simulate`).

At every control instant t_k = k T_s, for each robot still running (docs/one_loop.md §1–2):

    observe(k)  the fleet writes row k: sensed and true state, reference, d(t_k), push, position
    decide(k)   the termination rule's state checks (`sim.termination`); each controller group
                steps on its robots whose state is finite (u, d̂, compute logged); the ended
                robots and why: diverged state (the plant's words) > fell (after the controller:
                row k has u and d̂) > a non-finite torque
    act(k)      the actuator (latency, limit, motor) turns u into u_applied; logged; the
                controllers are told (`note_applied`)
    advance(k)  unless t_k was the robot's last instant (row N is actuated, never advanced):
                hold u_applied over [t_k, t_{k+1}); then observe(k + 1)

Where the robots' state comes from is a `Fleet`: `sim.fleets.EnvironmentFleet` (each robot its
own `sim.environment.Environment`, every condition) or `batch.fleet.ArrayFleet` (the batched
engine's (N, …) arrays). `Loop.step` is the period of `simulate` and `simulate_batch`; the
Gymnasium engine calls `decide` and `act` around its own advance (the action enters between
them). `Loop.step_one` is the same period for one robot of an EnvironmentFleet on its own
controller object, on Python floats and fresh arrays: the scalar driver of `simulate`, kept
because a numpy call per period costs a single run more than the physics (docs/one_loop.md §2.5).
"""

from __future__ import annotations

import time
from typing import Any, Callable, Protocol, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from twir_mj.model.state import NU, NX
from twir_mj.sim.termination import (
    COMPLETED,
    DIVERGED,
    Status,
    non_finite_torque,
    state_checks,
    termination,
    torque_finite,
    torques_finite,
)

__all__ = ["Fleet", "BatchController", "Log", "Loop", "index_of"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]
Index = Union[slice, Rows]


def index_of(rows: Rows, n: int) -> Index:
    """Sorted distinct rows as an index: slice(None) for all n, a slice for one run, else rows."""
    m = len(rows)
    if m == n:
        return slice(None)
    if m and int(rows[-1]) - int(rows[0]) == m - 1:
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows


class BatchController(Protocol):
    """A controller of n robots on arrays (`controllers.batched`: BatchLinearController,
    PerRobotControllers); robots by member index within the group."""

    name: str
    d_hat: Array  # (n, 2) [N·m]

    def reset(self, rows: Rows, x0: Array) -> None: ...
    def step(self, ix: Index, t: Array, x: Array, x_ref: Array, dx_ref: Array) -> Array: ...
    def note_applied(self, ix: Index, u_applied: Array) -> None: ...


class Log:
    """Time-major (rows, n, …) arrays of n robots' rows t_0 … t_{rows−1} (one block per period)."""

    ARRAYS = ("x", "x_true", "x_ref", "dx_ref", "u", "u_applied", "d_true", "d_hat", "f_push", "pos_xy")

    def __init__(self, n_rows: int, n: int, contact: bool = False) -> None:
        R = self.n_rows = n_rows
        self.x = np.full((R, n, NX), np.nan)
        self.x_true = np.full((R, n, NX), np.nan)
        self.x_ref = np.zeros((R, n, NX))
        self.dx_ref = np.zeros((R, n, NX))
        self.u = np.zeros((R, n, NU))
        self.u_applied = np.zeros((R, n, NU))
        self.d_true = np.zeros((R, n, NU))
        self.d_hat = np.zeros((R, n, NU))
        self.f_push = np.zeros((R, n, 2))
        self.pos_xy = np.zeros((R, n, 2))
        self.compute = np.zeros((R, n))  # controller time per robot and row [s]
        self.contact = np.full((R, n, 2, 3), np.nan) if contact else None  # each wheel's normal, |tangential| [N], sliding [m/s]

    def arrays(self, i: int, rows: slice) -> dict[str, Array]:
        """Robot i's rows as views (no copy), by name (ARRAYS)."""
        return {name: getattr(self, name)[rows, i] for name in self.ARRAYS}


class Fleet(Protocol):
    """Where n robots' state comes from, one control instant at a time; robots by index 0 … n−1,
    `rows` sorted indices and `ix` the same as an index (`index_of`)."""

    n: int
    n_rows: NDArray[np.intp]  # rows t_0 … t_N per robot
    Ts: Array  # control period per robot [s]

    def observe(self, k: int, rows: Rows, ix: Index, log: Log) -> None:
        """Write row k of robots `rows`: x, x_true, x_ref, dx_ref, d_true, f_push, pos_xy (, contact)."""
    def actuate(self, rows: Rows, u: Array) -> Array:
        """The torques (m, 2) the motors hold when `u` (m, 2) is commanded now."""
        ...
    def advance(self, k: int, rows: Rows, ix: Index, u_applied: Array) -> list[int]:
        """Hold u_applied over [t_k, t_{k+1}); the robots of `rows` that cannot go on (re-run alone)."""
        ...
    def failure_reason(self, i: int) -> str:
        """Why robot i's plant stopped being finite in its own words ("" if it has none)."""
        ...
    def finish(self, i: int, k: int) -> None:
        """Robot i ended at row k (the fleet stops preparing its rows)."""


class Loop:
    """The control period of `fleet`'s robots under `groups` (each a BatchController and the
    fleet's robots it drives, member j = robot groups[g][1][j]), logged into `log`."""

    def __init__(self, fleet: Fleet, groups: Sequence[tuple[BatchController, Rows]], log: Log,
                 progress: Callable[[int, int], None] | None = None, *, ring: bool = False) -> None:
        self.fleet, self.groups, self.log, self.progress = fleet, list(groups), log, progress
        self.ring = ring  # the log holds only the current instant (row 0), as the Gymnasium engine needs
        n = self.n = fleet.n
        self.group_of = np.zeros(n, dtype=np.intp)
        self.member = np.zeros(n, dtype=np.intp)
        for g, (_, members) in enumerate(self.groups):
            self.group_of[members] = g
            self.member[members] = np.arange(len(members))
        self.status: list[Status] = [COMPLETED] * n
        self.reason = [""] * n
        self.last = np.full(n, -1, dtype=np.intp)  # each robot's last logged row
        self.rerun = np.zeros(n, dtype=bool)  # ended by its plant in the fleet: re-run alone
        self.live = np.arange(n, dtype=np.intp)
        self.k = 0

    # -- the period on arrays ------------------------------------------------------------------
    def start(self, k: int = 0) -> None:
        """Observe row k (t_0) of every robot and reset each controller on its first sensed state."""
        everyone = np.arange(self.n, dtype=np.intp)
        self.fleet.observe(k, everyone, slice(None), self.log)
        x0 = self.log.x[k]
        for ctrl, members in self.groups:
            ctrl.reset(np.arange(len(members), dtype=np.intp), x0[members])

    def restart(self, rows: Rows) -> None:
        """Robots `rows` begin a new run (the Gymnasium engine's reset): no status, no reason."""
        for i in rows.tolist():
            self.status[i], self.reason[i], self.last[i] = COMPLETED, "", -1

    def decide(self, k: int, rows: Rows, ix: Index, t: Array | None = None) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
        """Row k of robots `rows` (observed): the controllers on the finite ones (u, d̂, compute
        logged). Returns u (m, 2), whether each robot stops here (diverged, fell, a non-finite
        torque: status and reason recorded) and whether its state was finite (it was commanded).
        t: the robots' instants [s] (m,) where they differ (default k T_s)."""
        log, fleet = self.log, self.fleet
        r = 0 if self.ring else k
        x_true = log.x_true[r, ix]
        x, x_ref, dx_ref = log.x[r, ix], log.x_ref[r, ix], log.dx_ref[r, ix]
        times = k * fleet.Ts[rows] if t is None else t
        finite, fell = state_checks(x_true)
        every = isinstance(ix, slice) and ix == slice(None)
        u = np.zeros((len(rows), NU))
        one_group = len(self.groups) == 1
        all_finite = bool(finite.all())
        for gi, (ctrl, _members) in enumerate(self.groups):
            if every and all_finite and one_group:
                sel: Any = slice(None)
                robots: Any = slice(None)
                mem: Any = slice(None)
                count = self.n
            else:
                sel = np.flatnonzero((self.group_of[rows] == gi) & finite)
                if not len(sel):
                    continue
                robots = rows[sel]
                mem = self.member[robots]
                count = len(sel)
            c0 = time.perf_counter()
            ug = ctrl.step(mem, times[sel], x[sel], x_ref[sel], dx_ref[sel])
            dt = (time.perf_counter() - c0) / count
            u[sel] = ug
            log.u[r, robots] = ug
            log.d_hat[r, robots] = ctrl.d_hat[mem]
            log.compute[r, robots] = dt
        stop = ~finite | fell | (finite & ~fell & ~torques_finite(u))
        if stop.any():
            for j in np.flatnonzero(stop).tolist():
                i = int(rows[j])
                why = termination(x_true[j], fleet.failure_reason(i)) or non_finite_torque(
                    self.groups[self.group_of[i]][0].name, float(times[j]))
                self.status[i], self.reason[i] = why.status, why.reason
        return u, stop, finite

    def act(self, k: int, rows: Rows, ix: Index, u: Array) -> Array:
        """The actuator on robots `rows` commanded u (m, 2): u_applied logged, the controllers told."""
        u_applied = self.fleet.actuate(rows, u)
        self.log.u_applied[0 if self.ring else k, ix] = u_applied
        every = isinstance(ix, slice) and ix == slice(None)
        for gi, (ctrl, _members) in enumerate(self.groups):
            if every and len(self.groups) == 1:
                ctrl.note_applied(slice(None), u_applied)
                continue
            g = np.flatnonzero(self.group_of[rows] == gi)
            if len(g):
                ctrl.note_applied(self.member[rows[g]], u_applied[g])
        return u_applied

    def _end(self, rows: Rows, k: int) -> None:
        for i in rows.tolist():
            self.last[i] = k
            self.fleet.finish(i, k)

    def step(self) -> bool:
        """Period k of every running robot: decide, end the stopped ones, act, complete those at
        their last row, advance the others, observe k + 1. True while a robot runs."""
        k, live, fleet = self.k, self.live, self.fleet
        if not len(live):
            return False
        ix = index_of(live, self.n)
        u, stop, _ = self.decide(k, live, ix)
        if stop.any():
            self._end(live[stop], k)
            live, u = live[~stop], u[~stop]
            ix = index_of(live, self.n)
        if len(live):
            u_applied = self.act(k, live, ix, u)
            done = k + 1 >= fleet.n_rows[live]
            if done.any():
                self._end(live[done], k)
                live, u_applied = live[~done], u_applied[~done]
                ix = index_of(live, self.n)
        if len(live):
            bad = fleet.advance(k, live, ix, u_applied)
            if bad:
                self.rerun[bad] = True
                self._end(np.array(bad, dtype=np.intp), k)
                live = live[~np.isin(live, bad)]
                ix = index_of(live, self.n)
            if len(live):
                fleet.observe(k + 1, live, ix, self.log)
        self.live, self.k = live, k + 1
        return bool(len(live))

    # -- the same period for one robot on its own controller object (simulate, BalanceEnv) -----
    # decide_one / act_one are decide / act for robot 0 of an EnvironmentFleet driven by the
    # controller object itself, on its Observation (Python floats, fresh arrays: no numpy call
    # on (1, …) arrays, which would cost a single robot more than the physics). The rules and
    # their order are decide's and act's; step_one is step's period on them (simulate), and the
    # Gymnasium engine of one robot (envs.core.Robot) calls them around its own advance.
    def decide_one(self, env: Any, controller: Any, obs: Any, run_log: Any = None) -> tuple[Any, bool]:
        """Row obs.k of robot 0 (`env`'s observation `obs`): the termination rule's state checks,
        the controller unless the state is not finite (u, d̂, compute into `run_log` when given),
        the stop and why (status and reason recorded: diverged state > fell > non-finite torque).
        Returns u (None when the controller was not run) and whether the robot stops here."""
        ended = env.termination(obs)
        if ended is not None and ended.status == DIVERGED:
            self.status[0], self.reason[0] = ended.status, ended.reason
            return None, True
        c0 = time.perf_counter()
        u = controller.step(obs.t, obs.x, obs.ref)
        if run_log is not None:
            run_log.command(obs.k, u, controller.d_hat, time.perf_counter() - c0)
        if ended is None and not torque_finite(u):
            ended = non_finite_torque(controller.name, obs.t)
        if ended is not None:
            self.status[0], self.reason[0] = ended.status, ended.reason
            return u, True
        return u, False

    def act_one(self, env: Any, controller: Any, u: Any) -> Any:
        """The actuator on robot 0 commanded u (2,): u_applied (2,), the controller told."""
        u_applied = env.actuate(u)
        controller.note_applied(u_applied)
        return u_applied

    def step_one(self, env: Any, controller: Any, run_log: Any) -> bool:
        """Period k of robot 0, an Environment (`fleet.obs[0]` its observation of t_k) driven by
        the controller object itself (`decide_one`, `act_one`); logged into `run_log` (a
        `sim.loop.RunLog`, 2-D views of this loop's log). The rules and their order are
        `step`'s. True while it runs."""
        obs = self.fleet.obs[0]  # type: ignore[attr-defined]
        k = self.k = obs.k
        run_log.observe(obs)
        u, stop = self.decide_one(env, controller, obs, run_log)
        if stop:
            return self._end_one(k)
        u_applied = self.act_one(env, controller, u)
        run_log.u_applied[k] = u_applied
        n = run_log.n_rows
        if self.progress is not None and (k % 500 == 0 or k == n - 1):
            self.progress(k + 1, n)
        if k + 1 >= n:
            self.status[0], self.reason[0] = COMPLETED, ""
            return self._end_one(k)
        self.fleet.obs[0] = env.advance(u_applied)  # type: ignore[attr-defined]
        return True

    def _end_one(self, k: int) -> bool:
        self.last[0] = k
        self.live = self.live[:0]
        return False
