"""The batched engine: N robots in lockstep, one control period at a time, each robot's result
equal to its own `twir_mj.sim.loop.simulate` run.

`simulate_batch(scenarios, plant)` runs every scenario of the list at once (different scenarios,
perturbations, disturbances, durations, control periods and controller kinds may be mixed) and
returns one `SimResult` per scenario, in order, whose log arrays are `simulate(scenario, plant)`'s
bit for bit. At every control instant t_k each robot follows `sim.run_loop`'s order: observe
(sensed and true state, reference, d(t_k), push, floor position), stop if diverged, controller,
log, stop if fallen or the torque is not finite, actuator, `note_applied`, and advance the plant
over [t_k, t_{k+1}), unless t_k was its last instant. A robot that ends stops being stepped; its
log ends where simulate's does.

The fast path does this on (N, …) arrays:
- plants: `plants.analytic_batch.AnalyticBatch` (vectorised RK4) or `plants.mujoco_batch.MujocoBatch`
  (every robot a simulation of one persistent `mujoco.batch.Batch`, stepped on its C threads; robots with
  equal parameters, friction and control period share one compiled MjModel, which nothing of
  theirs changes; `mujoco_engine="pool"` selects the previous engine, one MjData per robot on a
  Python thread pool, for benchmarks);
- controllers: `controllers.batched.batch_controller` per group of robots with the same controller
  spec and control period (laws 31/33/39 with or without the observer as array operations, other
  kinds one object per robot);
- d(t), pushes and x_d(t), and the sensor noise (each robot's default_rng(seed), drawn in the
  order of the single run), as tables computed per block of periods (`batch.tables`);
- logs preallocated as (N, rows, …) arrays.
Scenarios with what the fast path does not model — a slope, a payload, a friction change, the imu
sensor model, a motor — are stepped as their own `sim.environment.Environment` with their own
controller inside the same loop (`batch.single.SingleRobot`: `sim.loop.LoopStepper`, run_loop's
body, one period per call). A robot whose plant stops being finite in the fast path (MuJoCo's
simulation-changing warning, a non-finite analytic state) is re-run alone with `simulate`, which
says why in the scalar plant's words. When a robot ends, and why, is `twir_mj.sim.termination`'s
rule, as in the single run.

Timing fields differ by nature: `wall_time` is the batch's wall time divided by the number of
robots, and `compute_per_step_*` the controller time of the robot's group per robot.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.batch.arguments import MUJOCO_ENGINES, checked_arguments, checked_controllers
from twir_mj.batch.single import SingleRobot, fast_path_reason
from twir_mj.batch.tables import BLOCK_PERIODS, BlockTables
from twir_mj.plants.analytic_batch import AnalyticBatch
from twir_mj.controllers.batched import PerRobotControllers, batch_controller
from twir_mj.controllers.paper import Controller
from twir_mj.sim.conditions import Actuator, TractionLog
from twir_mj.plants.api import check_plant_conditions
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.loop import SimResult, run_result, simulate
from twir_mj.sim.robot import model_key, nominal_params, scenario_model, scenario_plant
from twir_mj.sim.termination import Status, non_finite_torque, state_checks, termination, torques_finite
from twir_mj.model.state import NU, NX, S

__all__ = ["BLOCK_PERIODS", "MUJOCO_ENGINES", "fast_path_reason", "simulate_batch"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]

@dataclass
class _Robot:
    """What the fast path keeps of one robot besides its rows of the (N, …) arrays."""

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
    status: Status = "completed"
    reason: str = ""
    last: int = -1
    rerun: bool = False
    group: int = 0
    member: int = 0  # index within its controller group


class _Fast:
    """The fast path's robots on (N, …) arrays (see the module docstring)."""

    def __init__(
        self, scenarios: list[Scenario], plant: str, threads: int, mujoco_engine: str = "batch",
        controllers: Sequence[Controller | None] | None = None,
    ) -> None:
        self.plant = plant
        self.mujoco_engine = mujoco_engine
        n = self.n = len(scenarios)
        self.robots: list[_Robot] = []
        for sc in scenarios:
            noise_std = sc.sensor.noise_std.vector().astype(float)
            lat, lim = sc.actuator.latency_periods, sc.actuator.torque_limit
            self.robots.append(
                _Robot(
                    scenario=sc,
                    n_rows=sc.steps + 1,
                    Ts=sc.control_period,
                    reference=sc.reference.build(),
                    disturbance=sc.disturbance(),
                    pushes=sc.pushes(),
                    bias=sc.sensor.bias.vector().astype(float),
                    noise_std=noise_std,
                    rng=np.random.default_rng(sc.seed) if bool(np.any(noise_std > 0)) else None,
                    actuator=Actuator(lim, lat, None) if (lat or lim is not None) else None,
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
        self._build_plants(scenarios, plant, threads)
        self._build_controllers(controllers or [None] * n)
        self.tables = BlockTables(self.robots, plant == "analytic", self.substeps, bool(self.pushed.any()))
        R = self.rows_max
        # time-major (rows, robots, …): a period writes one contiguous block per array
        self.log = {
            "x": np.full((R, n, NX), np.nan),
            "x_true": np.full((R, n, NX), np.nan),
            "x_ref": np.zeros((R, n, NX)),
            "dx_ref": np.zeros((R, n, NX)),
            "u": np.zeros((R, n, NU)),
            "u_applied": np.zeros((R, n, NU)),
            "d_true": np.zeros((R, n, NU)),
            "d_hat": np.zeros((R, n, NU)),
            "f_push": np.zeros((R, n, 2)),
            "pos_xy": np.zeros((R, n, 2)),
        }
        self.compute = np.zeros((R, n))
        self.contact = np.full((R, n, 2, 2), np.nan) if plant == "mujoco" else None

    # ------------------------------------------------------------------------------------------
    def _build_plants(self, scenarios: list[Scenario], plant: str, threads: int) -> None:
        x0 = [sc.initial_state.vector() for sc in scenarios]
        if plant == "analytic":
            single = [scenario_plant(sc, "analytic") for sc in scenarios]
            self.substeps = single[0].substeps  # type: ignore[attr-defined]
            self.analytic = AnalyticBatch([p.params for p in single], self.substeps)
            for i, (p, x) in enumerate(zip(single, x0)):
                p.reset(x)
                self.x_true[i], self.pos_xy[i] = p.sense(), p.position_xy()
                self.analytic.set_state(i, self.x_true[i], self.pos_xy[i])
                self.robots[i].h, self.robots[i].substeps = self.Ts[i] / self.substeps, self.substeps
            self.h = self.Ts / self.substeps
            return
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
        for i, (p, r) in enumerate(zip(plants, self.robots)):
            r.substeps = p.physics_steps(r.Ts)
            r.h = float(p.model.opt.timestep)
            self.x_true[i], self.pos_xy[i] = p.sense(), p.position_xy()
        engine = MujocoPoolBatch if self.mujoco_engine == "pool" else MujocoBatch
        self.mujoco = engine(plants, threads)  # "batch": the plants' MjData are not kept
        self.substeps = max(r.substeps for r in self.robots)

    def _build_controllers(self, given: Sequence[Controller | None]) -> None:
        """One group per controller spec, control period and nominal robot (vectorised where
        `batch_controller` can); a given controller object is a group of its own robot."""
        groups: dict[tuple[Any, ...], list[int]] = {}
        for i, r in enumerate(self.robots):
            key = ("given", i) if given[i] is not None else (r.scenario.controller.model_dump_json(), r.Ts, nominal_params(r.scenario))
            groups.setdefault(key, []).append(i)
        self.groups = []
        for gi, members in enumerate(groups.values()):
            first = self.robots[members[0]]
            obj = given[members[0]]
            ctrl = (
                PerRobotControllers.of([obj]) if obj is not None
                else batch_controller(first.scenario.controller, first.Ts, len(members), nominal_params(first.scenario))
            )
            self.groups.append((ctrl, np.array(members, dtype=np.intp)))
            for j, i in enumerate(members):
                self.robots[i].group, self.robots[i].member = gi, j
        self.member = np.array([r.member for r in self.robots], dtype=np.intp)
        self.group_of = np.array([r.group for r in self.robots], dtype=np.intp)

    # ------------------------------------------------------------------------------------------
    def run(self, progress: Callable[[int, int], None] | None, others: list[SingleRobot]) -> None:
        """The lockstep loop over every robot (fast ones here, `others` one period each)."""
        n = self.n
        live = np.arange(n, dtype=np.intp)
        # t_0: the first sensed state resets each controller (run_loop: controller.reset(obs.x))
        self.tables.load(0)
        x0 = self.x_true + self.bias + self.tables.t_noise[0]
        for ctrl, members in self.groups:
            ctrl.reset(np.arange(len(members), dtype=np.intp), x0[members])
        for s in others:
            s.start()
        psi_prev = self.x_true[:, S.PSI].copy()
        k = 0
        R = max([self.rows_max] + [s.n for s in others])
        pending_others = [s for s in others]
        while len(live) or pending_others:
            if len(live):
                live = self._period(k, live, psi_prev)
            for s in pending_others:
                s.period()
            pending_others = [s for s in pending_others if not s.done]
            if progress is not None and (k % 500 == 0 or k == R - 1):
                progress(k + 1, R)
            k += 1

    def _period(self, k: int, live: Rows, psi_prev: Array) -> Rows:
        """Row k of the robots `live` (sorted): observe, command, actuate, advance (run_loop's
        order). Returns the robots still running."""
        tab = self.tables
        tab.load(k)
        kb = k - tab.k0
        log = self.log
        every = len(live) == self.n
        ix: Any = slice(None) if every else live  # basic indexing while every robot runs
        x_true = self.x_true[ix]
        x = x_true + self.bias[ix] + tab.t_noise[kb, ix]
        x_ref, dx_ref = tab.t_ref[kb, ix], tab.t_dref[kb, ix]
        log["x"][k, ix], log["x_true"][k, ix] = x, x_true
        log["x_ref"][k, ix], log["dx_ref"][k, ix] = x_ref, dx_ref
        log["d_true"][k, ix], log["f_push"][k, ix] = tab.t_d[kb, ix], tab.t_push[kb, ix]
        log["pos_xy"][k, ix] = self.pos_xy[ix]
        if self.contact is not None:
            self.contact[k, ix] = self.mujoco.contact[ix]
        finite, fell = state_checks(x_true)  # the termination rule (sim.termination) on the rows
        all_finite = bool(finite.all())
        # the controller of each group, on its robots that have not diverged
        u = np.zeros((len(live), NU))
        for gi, (ctrl, members) in enumerate(self.groups):
            if every and all_finite and len(self.groups) == 1:
                sel: Any = slice(None)
                robots: Any = slice(None)
                mem: Any = slice(None)
                count = self.n
            else:
                sel = np.flatnonzero((self.group_of[live] == gi) & finite)
                if not len(sel):
                    continue
                robots = live[sel]
                mem = self.member[robots]
                count = len(sel)
            c0 = time.perf_counter()
            ug = ctrl.step(mem, k * self.Ts[robots], x[sel], x_ref[sel], dx_ref[sel])
            dt = (time.perf_counter() - c0) / count
            u[sel] = ug
            log["u"][k, robots] = ug
            log["d_hat"][k, robots] = ctrl.d_hat[mem]
            self.compute[k, robots] = dt
        bad_u = finite & ~fell & ~torques_finite(u)
        stop = ~finite | fell | bad_u
        go = ~stop
        # the actuator, then the controller is told the applied torque
        u_applied = u
        acting = np.flatnonzero(go & self.has_actuator[live])
        if len(acting):
            u_applied = u.copy()
            for j in acting.tolist():
                u_applied[j] = self.robots[int(live[j])].actuator(u[j])  # type: ignore[misc]
        all_go = bool(go.all())
        if all_go:
            log["u_applied"][k, ix] = u_applied
        else:
            log["u_applied"][k, live[go]] = u_applied[go]
        for gi, (ctrl, members) in enumerate(self.groups):
            if all_go and every and len(self.groups) == 1:
                ctrl.note_applied(slice(None), u_applied)
                continue
            g = np.flatnonzero(go & (self.group_of[live] == gi))
            if len(g):
                ctrl.note_applied(self.member[live[g]], u_applied[g])
        done = go & (k + 1 >= self.n_rows[live])
        end = stop | done
        if end.any():
            for j in np.flatnonzero(end).tolist():
                r = self.robots[int(live[j])]
                r.last = k
                if stop[j]:  # diverged or fell (termination's precedence), else the torque
                    why = termination(x_true[j]) or non_finite_torque(self.groups[r.group][0].name, k * r.Ts)
                    r.status, r.reason = why.status, why.reason
            keep = ~end
            live, u_applied = live[keep], u_applied[keep]
            every = False
            if not len(live):
                return live
        bad = self._advance(k, live, every, u_applied)
        if len(bad):
            for i in bad:
                r = self.robots[i]
                r.rerun, r.last = True, k
            live = live[~np.isin(live, bad)]
            every = False
            if not len(live):
                return live
        ix = slice(None) if every else live
        if self.plant == "analytic":
            y = self.analytic.y
            self.x_true[ix] = y[:NX, ix].T
            self.pos_xy[ix] = y[NX:, ix].T
        else:
            x_new, xy = self.mujoco.sense(ix, psi_prev[ix])
            self.x_true[ix], self.pos_xy[ix] = x_new, xy
            psi_prev[ix] = x_new[:, S.PSI]
        return live

    def _advance(self, k: int, live: Rows, every: bool, u_applied: Array) -> list[int]:
        """Hold u_applied (m, 2) over [t_k, t_{k+1}) on robots `live` (every robot if `every`);
        the robots to re-run alone."""
        tab = self.tables
        kb = k - tab.k0
        ix: Any = slice(None) if every else live
        pushed = self.pushed[ix]
        with_push = tab.t_in_push is not None and bool(pushed.any())
        if self.plant == "analytic":
            d = tab.t_in[kb] if every else tab.t_in[kb][..., live]
            push = None
            if with_push:
                push = tab.t_in_push[kb] if every else tab.t_in_push[kb][..., live]  # type: ignore[index]
            return self.analytic.advance(live, every, u_applied, d, push, pushed, self.h[ix]).tolist()
        push = tab.t_in_push[kb, ix] if with_push else None  # type: ignore[index]
        cmd = u_applied[:, None, :] + tab.t_in[kb, ix]  # u + d(t0 + i h), as MujocoPlant.advance
        return self.mujoco.advance(live, cmd, push, pushed)

    def close(self) -> None:
        if self.plant == "mujoco":
            self.mujoco.close()

    def result(self, i: int, wall: float) -> SimResult:
        r = self.robots[i]
        times = np.arange(r.n_rows) * r.Ts  # Environment.times
        rows = slice(0, r.n_rows)
        arrays = {name: a[rows, i] for name, a in self.log.items()}  # views: no second copy of the logs
        traction = None
        if self.contact is not None:
            traction = TractionLog(r.n_rows)
            traction.forces[: r.last + 1] = self.contact[: r.last + 1, i]
        return run_result(r.scenario, self.plant, times, arrays, self.compute[rows, i], r.last, r.status, r.reason, wall, traction)


def simulate_batch(
    scenarios: Sequence[Scenario],
    plant: str = "mujoco",
    *,
    threads: int = 2,
    progress: Callable[[int, int], None] | None = None,
    mujoco_engine: str = "batch",
    controllers: Sequence[Controller | None] | None = None,
) -> list[SimResult]:
    """Run every scenario on `plant` ("mujoco" or "analytic") in lockstep; the results in order,
    each equal to `simulate(scenario, plant)`'s (see the module docstring).

    Args:
        scenarios: validated scenarios (any mix).
        plant: plant name.
        threads: threads stepping the MuJoCo robots (the calling one included).
        progress: called as progress(done_periods, total_periods) every 500 periods.
        mujoco_engine: "batch" (`mujoco.batch.Batch`) or "pool" (the previous engine, one MjData
            per robot on a Python thread pool); the same results bit for bit.
        controllers: None, or per scenario a controller object to run instead of the one the
            scenario names (None: the scenario's; its built-in kinds keep the vectorised laws). A
            given object is stepped on its own (`PerRobotControllers.of`), as `simulate(...,
            controller=...)` would; the result's scenario still names the scenario's controller.

    Raises:
        TypeError: an argument of the wrong type (a scenario that is not a `Scenario`: its index
            and type are named), before anything is built.
        UsageError: an unknown plant or engine, or threads < 1.
        ScenarioError: a condition the plant cannot represent (before anything runs), as simulate.
    """
    scenarios = checked_arguments(scenarios, plant, threads, progress, mujoco_engine)
    given = checked_controllers(controllers, len(scenarios))
    if not scenarios:
        return []
    for sc in scenarios:  # every robot, fast path included, before anything is built (as Environment)
        check_plant_conditions(sc, plant)
    slow = [i for i, sc in enumerate(scenarios) if fast_path_reason(sc)]
    slow_set = set(slow)
    fast = [i for i in range(len(scenarios)) if i not in slow_set]
    singles = {i: SingleRobot(scenarios[i], plant, given[i]) for i in slow}
    start = time.perf_counter()
    # As run_loop: a robot that diverges overflows on the way, which its status says; numpy's
    # RuntimeWarnings would only say it again, on stderr (once around the whole loop).
    with np.errstate(over="ignore", invalid="ignore"):
        engine = _Fast([scenarios[i] for i in fast], plant, threads, mujoco_engine, [given[i] for i in fast]) if fast else None
        try:
            if engine is not None:
                engine.run(progress, list(singles.values()))
            else:
                others = list(singles.values())
                for s in others:
                    s.start()
                while any(not s.done for s in others):
                    for s in others:
                        if not s.done:
                            s.period()
        finally:
            if engine is not None:
                engine.close()
    wall = (time.perf_counter() - start) / len(scenarios)
    results: list[SimResult | None] = [None] * len(scenarios)
    for i, s in singles.items():
        results[i] = s.result(wall)
    if engine is not None:
        for j, i in enumerate(fast):
            if engine.robots[j].rerun:
                results[i] = simulate(scenarios[i], plant, controller=given[i])
            else:
                results[i] = engine.result(j, wall)
    return [r for r in results if r is not None]
