"""The MuJoCo plant for n robots at once, on MuJoCo's own batch (`mujoco.batch.Batch`).

`MujocoBatch` takes n `MujocoPlant`s (reset, with `physics_steps` set) and advances a subset of
them by one control period with what `MujocoPlant.advance` computes. The plant's call sequence
per physics step i of the period is: write the controls u + d(t0 + i h) (and the push, on the
chassis' xfrc_applied), mj_step2 (actuation, acceleration, constraints and noslip, the
acceleration sensors, integration), mj_step1 (positions, velocities and their sensors of the new
state). Here each robot is one simulation of a persistent Batch (its own MjData and warm start);
its row starts as the plant's state after reset (mjSTATE_INTEGRATION) and `Batch.forward`
recomputes the plant's reset mj_forward. Physics step i is `Batch.step(ids, 1, mjSTAGE_VEL)` after
the controls and pushes of step i are written into the rows: a persistent batch continues from the
velocity stage of its last call, so each step is mj_step2 then mj_step1, as in the plant, and
qpos, qvel, the warm start and sensordata stay the single run's bit for bit (tests/test_batch.py;
the integrator is implicitfast, whose mj_step2 integrates as mj_step). The Batch runs its C
threads (`threads`, the calling one included), so no Python runs per robot and physics step.

After a period the sensordata (`Batch.bind("sensordata")`) holds the paper state's sensors of the
new state and the wheels' contact sensors of the period's last physics step (mj_step1 leaves
acceleration-stage sensors alone): `advance` reads the paper state of the robots it did not
return, all together (`sensing.StateSensor.read`, the heading unwrapped from each robot's last reading; before the first period, the plants'
own sensed states after their reset), and the forces of `MujocoPlant.contact_forces`, by the
plant's own C kernel (`twir_mj.kernels._sensordata`, one call for all of them), which `sense` and `contacts` give (`plants.api.BatchPlant`). A robot whose MuJoCo counted
a simulation-changing warning (`mujoco_plant.SIMULATION_CHANGING_WARNINGS`, from the batch's
warning counters) or raised an error (`mujoco.batch.SimulationError`) is returned by `advance`:
the caller re-runs it alone, where the plant says why (its reason in summary.json).

`MujocoPoolBatch` is the previous engine (one MjData per robot, mj_step1/mj_step2 from Python on
a thread pool), kept for the side-by-side figure of benchmarks/bench_batch.py; it gives the same
bits.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor

import mujoco
import mujoco.batch
import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.api import MUJOCO_ENGINES as ENGINES
from twir_mj.plants.mujoco_plant import SIMULATION_CHANGING_WARNINGS, MujocoPlant
from twir_mj.plants.sensing import SensorLayout, contact_index, state_index
from twir_mj.kernels import _sensordata  # type: ignore[attr-defined]  # the C kernel (kernels/_sensordata.c)
from twir_mj.model.state import NU, NX, S

__all__ = ["ENGINES", "MujocoBatch", "MujocoPoolBatch"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]

_CHANGING_LIST = [int(w) for w in SIMULATION_CHANGING_WARNINGS]
_WARNING_COUNT = 1  # mjWarningStat as Batch.warning's last axis: (lastinfo, number)
_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
_STAGE_ACC = int(mujoco.mjtStage.mjSTAGE_ACC)
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


def _robots(rows: Rows | slice, n: int) -> Rows | None:
    """The kernel's robots argument of n robots: None for every robot (slice(None)), else the rows."""
    if isinstance(rows, slice):
        return None if rows == slice(None) else np.arange(n, dtype=np.intp)[rows]
    return np.ascontiguousarray(rows, dtype=np.intp)


class _Sensing:
    """What both engines read from the robots' sensordata rows `self.sd` (n, nsensordata)."""

    sd: Array
    layout: SensorLayout
    radius: Array
    contact: Array

    def _setup(self, plants: list[MujocoPlant]) -> None:
        layouts = {p.sensor_layout for p in plants}
        if len(layouts) != 1:
            raise ValueError("the robots' models have different sensor layouts")
        self.layout = layouts.pop()
        self._state_index, self._contact_index = state_index(self.layout), contact_index(self.layout)
        self.radius = np.array([p.params.r for p in plants])
        self.contact = np.zeros((len(plants), 2, 3))  # per wheel (L, R): normal, |tangential| [N], sliding [m/s]
        # the robots' sensed states: the plants' own after their reset, then the kernel after each period
        self.x = np.array([p.sense() for p in plants]).reshape(len(plants), NX)
        self.xy = np.array([p.position_xy() for p in plants]).reshape(len(plants), 2)
        self.psi_prev = self.x[:, S.PSI].copy()  # ψ unwrapped from the last sensed heading

    def _read_contacts(self, rows: Rows | slice) -> None:
        """contact[rows] from sensordata: `MujocoPlant._measure_contacts`' kernel
        (`_sensordata.contacts`) on both wheels of the robots, in one call."""
        _sensordata.contacts(self.sd, _robots(rows, len(self.contact)), self._contact_index, self.contact)

    measures_contact = True
    """Contact forces: `contacts` (`plants.api.BatchPlant`)."""

    def sense(self, rows: Rows | slice, x_out: Array, xy_out: Array) -> None:
        """Paper states (m, 6) and axle positions (m, 2) [m] of robots `rows` into x_out, xy_out:
        after the plants' reset, or after the robots' last period (`BatchPlant.sense`)."""
        x_out[...] = self.x[rows]
        xy_out[...] = self.xy[rows]

    def contacts(self, rows: Rows | slice, out: Array) -> None:
        """The wheels' contacts (m, 2, 3) of robots `rows` at their last physics step into out:
        normal, |tangential| [N], sliding speed [m/s] (`MujocoPlant.contact_forces`)."""
        out[...] = self.contact[rows]

    def advance(self, rows: Rows, u: Array, d: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        """Hold torques u (m, 2) [N·m] on robots `rows` (m,; sorted) over one control period:
        d (n, substeps, 2) every robot's input disturbance at each physics step [N·m], push None or
        (n, substeps, 2) the pushes [N] of the robots `pushed` (n,) bool. Returns the robots whose
        MuJoCo counted a simulation-changing warning or raised an error (sorted); the others'
        states are sensed (`sense`)."""
        every = len(rows) == self.n
        ix: Rows | slice = slice(None) if every else rows
        pushed = pushed[ix]
        with_push = push is not None and bool(pushed.any())
        push_rows = push[ix] if with_push else None  # type: ignore[index]
        cmd = u[:, None, :] + d[ix]  # u + d(t0 + i h), as MujocoPlant.advance
        bad = self._step(rows, cmd, push_rows, pushed)
        if bad:
            rows = rows[~np.isin(rows, bad)]
            if not len(rows):
                return bad
            every = False
        # the paper states of the robots stepped, their headings unwrapped from psi_prev: the plant's
        # kernel (`sensing.StateSensor.read`) on their rows, in one call
        _sensordata.sense(self.sd, None if every else _robots(rows, len(self.x)), self._state_index, self.radius, self.psi_prev,
                          self.x, self.xy)
        return bad

    def _step(self, rows: Rows, cmd: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        raise NotImplementedError


class MujocoBatch(_Sensing):
    """n MuJoCo robots on one persistent `mujoco.batch.Batch` (module docstring), stepped on
    `threads` C threads (the calling one included)."""

    def __init__(self, plants: list[MujocoPlant], threads: int = 2) -> None:
        self._setup(plants)
        self.n = n = len(plants)
        models = [p.model for p in plants]
        self.batch = mujoco.batch.Batch(models[0], n, max(1, int(threads)), persistent=True)
        self.batch.set_models(models)  # each robot on its plant's model (parameters, timestep)
        state = self.batch.state
        for i, p in enumerate(plants):  # the plant's state after reset, then its mj_forward
            mujoco.mj_getState(p.model, p.data, state[i], _INTEGRATION)
        self.batch.forward(None, _STAGE_ACC)
        self.sd = self.batch.bind("sensordata")  # live, read-only
        self.ctrl = self.batch.bind("ctrl")
        self.xfrc = self.batch.bind("xfrc_applied")
        self.warning = self.batch.warning
        ids = {p.actuator_ids for p in plants}
        chassis = {p.chassis_id for p in plants}
        if len(ids) != 1 or len(chassis) != 1:
            raise ValueError("the robots' models have different actuator or body layouts")
        self.ctrl_ids = list(ids.pop())
        self.ctrl_pair = self.ctrl_ids == [0, 1] and self.ctrl.shape[1] == NU  # ctrl[:] = (u + d)
        self.chassis = chassis.pop()
        self.substeps = np.array([p.steps_per_period for p in plants], dtype=np.intp)
        self.uniform = bool(np.all(self.substeps == self.substeps[0]))
        # a warning the plant counted before (its reset's mj_forward): the batch's own counters start at 0
        self.warned_before = np.array([any(p.data.warning[w].number > 0 for w in _CHANGING_LIST) for p in plants])
        self._read_contacts(slice(None))

    def close(self) -> None:
        """Nothing to stop: the Batch's threads live with it."""

    def _write_ctrl(self, rows: Rows | slice, c: Array) -> None:
        if self.ctrl_pair:
            self.ctrl[rows] = c
        else:
            cl, cr = self.ctrl_ids
            self.ctrl[rows, cl] = c[:, 0]
            self.ctrl[rows, cr] = c[:, 1]

    def _step(self, rows: Rows, cmd: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        """One control period of robots `rows` (m,; sorted): cmd (m, substeps, 2) the wheel
        controls u + d(t0 + i h) [N·m] per physics step, push None or (m, substeps, 2) the pushes
        [N] of the robots `pushed` (m,). Returns the robots whose MuJoCo counted a
        simulation-changing warning or raised an error (sorted)."""
        every = len(rows) == self.n
        failed: set[int] = set()
        pushed_rows = rows[pushed] if push is not None else rows[:0]
        steps = int(self.substeps[0]) if self.uniform else int(self.substeps[rows].max()) if len(rows) else 0
        for s in range(steps):
            if self.uniform:  # every robot of the call takes this step
                j: Rows | slice = slice(None)
                ids = rows
            else:
                j = np.flatnonzero(self.substeps[rows] > s)
                ids = rows[j]
            if failed:
                keep = ~np.isin(ids, list(failed))
                j, ids = np.flatnonzero(keep) if isinstance(j, slice) else j[keep], ids[keep]
            if not len(ids):
                break
            whole = every and len(ids) == self.n
            self._write_ctrl(slice(None) if whole else ids, cmd[j, s])
            if len(pushed_rows):
                on = pushed[j]
                self.xfrc[ids[on], self.chassis, :2] = push[j, s][on]  # type: ignore[index]
            try:
                self.batch.step(None if whole else ids, 1, _STAGE_VEL)
            except mujoco.batch.SimulationError as e:  # those kept their state; the others ran
                failed.update(int(i) for i in e.ids)
        if len(pushed_rows):
            self.xfrc[pushed_rows, self.chassis] = 0.0
        ix: Rows | slice = slice(None) if every else rows
        counts = self.warning[ix, :, _WARNING_COUNT] if every else self.warning[rows, :, _WARNING_COUNT]
        warned = counts[:, _CHANGING_LIST].any(axis=1) | self.warned_before[ix]  # since the plant's reset
        bad = sorted(failed.union(rows[warned].tolist())) if (failed or warned.any()) else []
        self._read_contacts(ix)
        return bad


class MujocoPoolBatch(_Sensing):
    """n MuJoCo robots, one MjData each, stepped with mj_step2/mj_step1 from Python on a pool of
    `threads` threads (1: the calling one only): the previous engine (module docstring)."""

    def __init__(self, plants: list[MujocoPlant], threads: int = 2) -> None:
        self._setup(plants)
        self.n = len(plants)
        self.models = [p.model for p in plants]
        self.datas = [p.data for p in plants]
        self.ctrls = [d.ctrl for d in self.datas]  # live views, made once
        self.xfrcs = [d.xfrc_applied[p.chassis_id] for p, d in zip(plants, self.datas)]
        self.sensordata = [d.sensordata for d in self.datas]
        self.warnings = [d.warning.number for d in self.datas]
        self.ctrl_ids = [p.actuator_ids for p in plants]
        # ctrl[:] = (u + d) in one write where the wheels are the model's only actuators, in order
        self.ctrl_pair = [ids == (0, 1) and m.nu == NU for ids, m in zip(self.ctrl_ids, self.models)]
        self.substeps = np.array([p.steps_per_period for p in plants], dtype=np.intp)
        self.sd = np.array(self.sensordata)  # sensordata after the last period
        self._read_contacts(slice(None))
        self.threads = max(1, int(threads))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None

    def close(self) -> None:
        """Stop the thread pool."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def _work(self, rows: list[tuple[int, int]], cmd: Array, push: Array | None, pushed: list[bool], out: list[int]) -> None:
        """Advance robots `rows` (positions j in the call's arrays, robot ids) by one period."""
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for j, i in rows:
            m, d, ctrl = self.models[i], self.datas[i], self.ctrls[i]
            cl, cr = self.ctrl_ids[i]
            n = int(self.substeps[i])
            c = cmd[j]
            xfrc = self.xfrcs[i] if pushed[j] else None
            pair = self.ctrl_pair[i]
            for s in range(n):
                if pair:
                    ctrl[:] = c[s]
                else:
                    ctrl[cl] = c[s, 0]
                    ctrl[cr] = c[s, 1]
                if xfrc is not None:
                    xfrc[:2] = push[j, s]  # type: ignore[index]
                step2(m, d)
                step1(m, d)
            if xfrc is not None:
                xfrc[:] = 0.0
            counts = self.warnings[i].tolist()
            if any(counts) and any(counts[w] for w in _CHANGING_LIST):
                out.append(i)
            self.sd[i] = self.sensordata[i]

    def _step(self, rows: Rows, cmd: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        """As `MujocoBatch._step`."""
        work = list(zip(range(len(rows)), rows.tolist()))
        flags = pushed.tolist()
        parts = [work[t :: self.threads] for t in range(self.threads)]
        outs: list[list[int]] = [[] for _ in parts]
        futures: list[Future[None]] = []
        if self._pool is not None:
            futures = [self._pool.submit(self._work, parts[t], cmd, push, flags, outs[t]) for t in range(1, len(parts))]
        self._work(parts[0], cmd, push, flags, outs[0])
        for f in futures:
            f.result()
        self._read_contacts(rows)
        return sorted(i for o in outs for i in o)
