"""`ArrayFleet`: the batched engine's robots on (N, …) arrays, a `sim.period.Fleet`.

Plants: `plants.analytic_batch.AnalyticBatch` (vectorised RK4) or `plants.mujoco_batch.MujocoBatch`
(every robot a simulation of one persistent `mujoco.batch.Batch`; robots with equal parameters,
friction and control period share one compiled MjModel; `mujoco_engine="pool"`: `MujocoPoolBatch`,
one MjData per robot on a thread pool), built from the robots' single plants reset to their
initial states and, once built, used only through `plants.api.BatchPlant` (advance, sense,
contacts, measures_contact, close). d(t), pushes, x_d(t) and the sensor noise (each robot's
default_rng(seed), drawn in the order of the single run) come from per-block tables
(`sim.tables`). The arithmetic is the single run's, operation for operation: the sensed state
x_true + bias + noise, u + d(t) at each physics step / RK4 stage, the batch's sensing of the same
sensor layout. What the arrays do not model (slope, payload, friction change, IMU, motor) is not
given to this fleet (`sim.build.fast_path_reason`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from twir_mj.sim.tables import BlockTables
from twir_mj.model.state import NX
from twir_mj.plants.analytic_batch import AnalyticBatch
from twir_mj.plants.api import BatchPlant
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.build import actuator, array_parts, sensor_errors
from twir_mj.sim.conditions import Actuator, TractionLog
from twir_mj.sim.loop import SimResult, run_result
from twir_mj.sim.period import Index, Log
from twir_mj.sim.robot import model_key, scenario_model, scenario_plant
from twir_mj.sim.termination import Status

__all__ = ["ArrayFleet"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]


@dataclass
class _Robot:
    """What the array fleet keeps of one robot besides its rows of the (N, …) arrays."""

    scenario: Scenario
    n_rows: int
    Ts: float
    reference: Any
    disturbance: Any
    pushes: Any
    bias: Array
    noise_std: Array
    rng: np.random.Generator | None  # None: no sensor noise
    actuator: Actuator | None  # None: the command is applied as it is
    h: float = 0.0  # physics step (MuJoCo) or RK4 step (analytic) [s]
    substeps: int = 0
    last: int = -1  # the last row logged; −1 while it runs (the tables stop preparing its rows)


class ArrayFleet:
    """The batched engine's robots on (N, …) arrays, a `sim.period.Fleet` (module docstring)."""

    def __init__(self, scenarios: list[Scenario], plant: str, threads: int, mujoco_engine: str = "batch") -> None:
        self.plant = plant
        self.mujoco_engine = mujoco_engine
        n = self.n = len(scenarios)
        self.robots: list[_Robot] = []
        for sc in scenarios:  # the parts the arrays run, by sim.build's builders
            reference, disturbance, pushes = array_parts(sc)
            noise_std, bias = sensor_errors(sc)
            held = sc.actuator.latency_periods or sc.actuator.torque_limit is not None
            self.robots.append(
                _Robot(
                    scenario=sc,
                    n_rows=sc.steps + 1,
                    Ts=sc.control_period,
                    reference=reference,
                    disturbance=disturbance,
                    pushes=pushes,
                    bias=bias,
                    noise_std=noise_std,
                    rng=np.random.default_rng(sc.seed) if bool(np.any(noise_std > 0)) else None,
                    actuator=actuator(sc, with_motor=False) if held else None,
                )
            )
        self.rows_max = max(r.n_rows for r in self.robots)
        self.bias = np.array([r.bias for r in self.robots])
        self.pushed = np.array([r.pushes is not None for r in self.robots])
        self.Ts = np.array([r.Ts for r in self.robots])
        self.n_rows = np.array([r.n_rows for r in self.robots], dtype=np.intp)
        self.has_actuator = np.array([r.actuator is not None for r in self.robots])
        self.x_true = np.zeros((n, NX))
        self.pos_xy = np.zeros((n, 2))
        self.batch: BatchPlant = self._build_plants(scenarios, plant, threads)
        self.batch.sense(slice(None), self.x_true, self.pos_xy)  # the state after the plants' reset
        # the input tables in the plant's own layout: at the RK4 stages' times (analytic) or physics steps
        self.tables = BlockTables(self.robots, plant == "analytic", self.substeps, bool(self.pushed.any()))

    def new_log(self) -> Log:
        """The log of these robots: rows up to the longest run's, contact forces where measured."""
        return Log(self.rows_max, self.n, contact=self.batch.measures_contact)

    # ------------------------------------------------------------------------------------------
    def _build_plants(self, scenarios: list[Scenario], plant: str, threads: int) -> BatchPlant:
        """The robots' batch plant, built from their single plants reset to their initial states
        (what it is built of is each plant's own; afterwards the fleet uses only `BatchPlant`)."""
        x0 = [sc.initial_state.vector() for sc in scenarios]
        if plant == "analytic":
            single = [scenario_plant(sc, "analytic") for sc in scenarios]
            self.substeps = single[0].substeps  # type: ignore[attr-defined]
            for i, (p, x) in enumerate(zip(single, x0)):
                p.reset(x)
                self.robots[i].h, self.robots[i].substeps = self.Ts[i] / self.substeps, self.substeps
            return AnalyticBatch.from_plants(single, self.substeps, self.Ts / self.substeps)
        from twir_mj.plants.mujoco_batch import MujocoBatch, MujocoPoolBatch

        models: dict[tuple[Any, float, float], Any] = {}
        plants = []
        for sc in scenarios:  # as Environment: the plant as built, then reset, then physics_steps
            key = (model_key(sc), sc.control_period)
            if key not in models:
                models[key] = scenario_model(sc)
            plants.append(scenario_plant(sc, "mujoco", models[key]))
        for p, x in zip(plants, x0):
            p.reset(x)
        for p, r in zip(plants, self.robots):
            r.substeps = p.physics_steps(r.Ts)
            r.h = float(p.model.opt.timestep)
        self.substeps = max(r.substeps for r in self.robots)
        engine = MujocoPoolBatch if self.mujoco_engine == "pool" else MujocoBatch
        return engine(plants, threads)  # "batch": the plants' MjData are not kept


    # -- the Fleet protocol ----------------------------------------------------------------------
    def observe(self, k: int, rows: Rows, ix: Index, log: Log) -> None:
        """Row k: x = x_true + bias + noise (Sensor.measure's order), x_d, ẋ_d, d(t_k), the push,
        the floor position and, on MuJoCo, the contact forces of the last physics step."""
        tab = self.tables
        tab.load(k)
        kb = k - tab.k0
        x_true = self.x_true[ix]
        log.x[k, ix], log.x_true[k, ix] = x_true + self.bias[ix] + tab.t_noise[kb, ix], x_true
        log.x_ref[k, ix], log.dx_ref[k, ix] = tab.t_ref[kb, ix], tab.t_dref[kb, ix]
        log.d_true[k, ix], log.f_push[k, ix] = tab.t_d[kb, ix], tab.t_push[kb, ix]
        log.pos_xy[k, ix] = self.pos_xy[ix]
        if log.contact is not None:
            if isinstance(ix, slice):  # a view: written in place
                self.batch.contacts(ix, log.contact[k, ix])
            else:
                contact = np.empty((len(ix), 2, 3))
                self.batch.contacts(ix, contact)
                log.contact[k, ix] = contact

    def actuate(self, rows: Rows, u: Array) -> Array:
        """The latency and torque limit of the robots that have them (no motor on this fleet)."""
        acting = np.flatnonzero(self.has_actuator[rows])
        if not len(acting):
            return u
        u_applied = u.copy()
        for j in acting.tolist():
            u_applied[j] = self.robots[int(rows[j])].actuator(u[j])  # type: ignore[misc]
        return u_applied

    def advance(self, k: int, rows: Rows, ix: Index, u_applied: Array) -> list[int]:
        """Hold u_applied (m, 2) over [t_k, t_{k+1}) and sense; the robots to re-run alone (a
        state no longer finite, a MuJoCo warning or error)."""
        every = len(rows) == self.n
        bad = self._advance(k, rows, u_applied)
        if bad:
            rows = rows[~np.isin(rows, bad)]
            if not len(rows):
                return bad
            every = False
        if every:
            self.batch.sense(slice(None), self.x_true, self.pos_xy)
        else:
            x_new, xy = np.empty((len(rows), NX)), np.empty((len(rows), 2))
            self.batch.sense(rows, x_new, xy)
            self.x_true[rows], self.pos_xy[rows] = x_new, xy
        return bad

    def failure_reason(self, i: int) -> str:
        """None of its own: a plant that fails here is re-run alone, where it says why."""
        return ""

    def finish(self, i: int, k: int) -> None:
        self.robots[i].last = k

    def _advance(self, k: int, live: Rows, u_applied: Array) -> list[int]:
        """The period's input tables, every robot's, in the plant's own layout; the plant takes its rows."""
        tab = self.tables
        kb = k - tab.k0
        push = tab.t_in_push[kb] if tab.t_in_push is not None else None
        return list(self.batch.advance(live, u_applied, tab.t_in[kb], push, self.pushed))

    def close(self) -> None:
        self.batch.close()


    def result(self, i: int, log: Log, last: int, status: Status, reason: str, wall: float) -> SimResult:
        """Robot i's SimResult from `log` (views: no second copy of the logs)."""
        r = self.robots[i]
        times = np.arange(r.n_rows) * r.Ts  # Environment.times
        rows = slice(0, r.n_rows)
        traction = None
        if log.contact is not None:
            traction = TractionLog(r.n_rows)
            traction.fill(log.contact[: last + 1, i])
        return run_result(r.scenario, self.plant, times, log.arrays(i, rows), log.compute[rows, i], last, status, reason, wall, traction)
