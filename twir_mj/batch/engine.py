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
- plants: `batch_analytic.AnalyticBatch` (vectorised RK4) or `batch_mujoco.MujocoBatch` (every
  robot a simulation of one persistent `mujoco.batch.Batch`, stepped on its C threads; robots with
  equal parameters, friction and control period share one compiled MjModel, which nothing of
  theirs changes; `mujoco_engine="pool"` selects the previous engine, one MjData per robot on a
  Python thread pool, for benchmarks);
- controllers: `batch_control.batch_controller` per group of robots with the same controller
  spec and control period (laws 31/33/39 with or without the observer as array operations, other
  kinds one object per robot);
- d(t), pushes and x_d(t), and the sensor noise (each robot's default_rng(seed), drawn in the
  order of the single run), as tables computed per block of periods (`batch_signals`);
- logs preallocated as (N, rows, …) arrays.
Scenarios with what the fast path does not model — a slope, a payload, a friction change, the imu
sensor model, a motor — are stepped as their own `env.Environment` with their own controller
inside the same loop (`_Single`: `sim.LoopStepper`, run_loop's body, one period per call). A robot whose plant
stops being finite in the fast path (MuJoCo's simulation-changing warning, a non-finite analytic
state) is re-run alone with `simulate`, which says why in the scalar plant's words.

Timing fields differ by nature: `wall_time` is the batch's wall time divided by the number of
robots, and `compute_per_step_*` the controller time of the robot's group per robot.
"""

from __future__ import annotations

import numbers
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.analytic_batch import STAGES, AnalyticBatch, stage_times
from twir_mj.controllers.batched import batch_controller
from twir_mj.signals.sampling import sample_inputs, sample_reference
from twir_mj.sim.conditions import Actuator, TractionLog
from twir_mj.controllers.registry import build_controller
from twir_mj.sim.environment import FALL_PITCH, Environment
from twir_mj.errors import UsageError
from twir_mj.plants.api import PLANTS
from twir_mj.plants import make_plant
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.loop import LoopStepper, SimResult, Status, log_arrays, run_result, simulate
from twir_mj.model.state import NU, NX, S

__all__ = ["BLOCK_PERIODS", "MUJOCO_ENGINES", "fast_path_reason", "simulate_batch"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]

MUJOCO_ENGINES = ("batch", "pool")
"""simulate_batch's MuJoCo engines (`batch_mujoco.ENGINES`; named here so that the analytic path
imports no MuJoCo)."""

BLOCK_PERIODS = 256
"""Control periods whose input, reference and noise tables are computed at once (bounds memory)."""


def fast_path_reason(scenario: Scenario) -> str:
    """Why `scenario` is stepped as its own Environment instead of on arrays ("" if it is not)."""
    env = scenario.environment
    for present, why in (
        (env.slope is not None, "environment.slope"),
        (env.payload is not None, "environment.payload"),
        (env.friction_change is not None, "environment.friction_change"),
        (scenario.sensor.model != "ideal", f"sensor.model {scenario.sensor.model}"),
        (scenario.actuator.motor is not None, "actuator.motor"),
    ):
        if present:
            return why
    return ""


def _hashable(obj: object) -> object:
    """obj as a dict key: itself where it hashes (equal signals compare equal), else its identity."""
    try:
        hash(obj)
    except TypeError:
        return ("id", id(obj))
    return obj


class _Single:
    """One robot as its own Environment and controller, stepped by `sim.LoopStepper` (run_loop's
    body, one period per call) inside the batch's loop."""

    def __init__(self, scenario: Scenario, plant: str) -> None:
        self.scenario = scenario
        self.env = Environment(scenario, plant)  # raises ScenarioError here, as simulate
        self.controller = build_controller(scenario.controller, scenario.control_period)
        self.n = self.env.n_periods + 1  # rows at t_0 … t_N
        self.stepper: LoopStepper | None = None

    @property
    def done(self) -> bool:
        return self.stepper is not None and self.stepper.done

    def start(self) -> None:
        self.stepper = LoopStepper(self.env, self.controller)

    def period(self) -> None:
        assert self.stepper is not None, "start() first"
        self.stepper.period()

    def result(self, wall: float) -> SimResult:
        st, env = self.stepper, self.env
        assert st is not None, "start() first"
        return run_result(self.scenario, env.plant_name, env.times, log_arrays(st.log), st.log.compute, st.k, st.status, st.reason, wall, env.traction)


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
    tables: dict[str, Array] = field(default_factory=dict)


class _Fast:
    """The fast path's robots on (N, …) arrays (see the module docstring)."""

    def __init__(self, scenarios: list[Scenario], plant: str, threads: int, mujoco_engine: str = "batch") -> None:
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
        self._build_controllers()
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
        self._block = -1
        self._groups_of_signals: list[tuple[tuple[Any, ...], list[int]]] | None = None

    # ------------------------------------------------------------------------------------------
    def _build_plants(self, scenarios: list[Scenario], plant: str, threads: int) -> None:
        x0 = [sc.initial_state.vector() for sc in scenarios]
        if plant == "analytic":
            single = [make_plant("analytic", sc.plant.params()) for sc in scenarios]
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
        from twir_mj.plants.mjcf import build_model
        from twir_mj.plants.mujoco_plant import MujocoPlant

        models: dict[tuple[Any, float, float], Any] = {}
        plants = []
        for sc in scenarios:  # as Environment: the plant as built, then reset, then physics_steps
            params, friction = sc.plant.params(), sc.plant.friction
            key = (params, friction, sc.control_period)
            if key not in models:
                models[key] = build_model(params, friction=friction)
            plants.append(MujocoPlant(params, models[key], friction=friction))
        for p, x in zip(plants, x0):
            p.reset(x)
        for i, (p, r) in enumerate(zip(plants, self.robots)):
            r.substeps = p.physics_steps(r.Ts)
            r.h = float(p.model.opt.timestep)
            self.x_true[i], self.pos_xy[i] = p.sense(), p.position_xy()
        engine = MujocoPoolBatch if self.mujoco_engine == "pool" else MujocoBatch
        self.mujoco = engine(plants, threads)  # "batch": the plants' MjData are not kept
        self.substeps = max(r.substeps for r in self.robots)

    def _build_controllers(self) -> None:
        groups: dict[tuple[str, float], list[int]] = {}
        for i, r in enumerate(self.robots):
            groups.setdefault((r.scenario.controller.model_dump_json(), r.Ts), []).append(i)
        self.groups = []
        for gi, members in enumerate(groups.values()):
            first = self.robots[members[0]]
            ctrl = batch_controller(first.scenario.controller, first.Ts, len(members))
            self.groups.append((ctrl, np.array(members, dtype=np.intp)))
            for j, i in enumerate(members):
                self.robots[i].group, self.robots[i].member = gi, j
        self.member = np.array([r.member for r in self.robots], dtype=np.intp)
        self.group_of = np.array([r.group for r in self.robots], dtype=np.intp)

    # ------------------------------------------------------------------------------------------
    def _tables(self, k: int) -> None:
        """The tables of the block holding period k (module docstring), each robot's own."""
        b = k // BLOCK_PERIODS
        if b == self._block:
            return
        self._block = b
        k0 = b * BLOCK_PERIODS
        K = BLOCK_PERIODS
        n, S_ = self.n, self.substeps
        self.k0 = k0
        # period-major (K, robots, …); the analytic inputs (K, substeps, STAGES, 2, robots), so
        # that each RK4 stage reads a contiguous (robots,) row
        self.t_ref = np.zeros((K, n, NX))
        self.t_dref = np.zeros((K, n, NX))
        self.t_d = np.zeros((K, n, NU))
        self.t_push = np.zeros((K, n, 2))
        self.t_noise = np.zeros((K, n, NX))
        shape = (K, S_, STAGES, NU, n) if self.plant == "analytic" else (K, n, S_, NU)
        self.t_in = np.zeros(shape)
        self.t_in_push = np.zeros(shape) if self.pushed.any() else None
        cache: dict[Any, Any] = {}
        analytic = self.plant == "analytic"
        for (reference, disturbance, pushes, Ts, substeps, h, n_rows), members in self._signal_groups():
            m = max(0, min(K, n_rows - k0))
            idx = np.array([i for i in members if not 0 <= self.robots[i].last < k0], dtype=np.intp)  # not ended
            if m == 0 or not len(idx):
                continue
            t = np.arange(k0, k0 + m) * Ts  # t_k as Environment.times
            key = ("ref", _hashable(reference), Ts, m)
            if key not in cache:
                cache[key] = sample_reference(reference, t)
            xd, dxd = cache[key]
            self.t_ref[:m, idx], self.t_dref[:m, idx] = xd[:, None], dxd[:, None]
            key = ("d", _hashable(disturbance), Ts, m)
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
            key = ("in", _hashable(disturbance), Ts, substeps, h, m)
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

    def _signal_groups(self) -> list[tuple[tuple[Any, ...], list[int]]]:
        """The robots grouped by what their tables depend on besides noise (reference, d(t),
        pushes, control period, physics steps, rows), made once: equal signals are sampled once
        per block and written to every member's column."""
        if self._groups_of_signals is None:
            groups: dict[tuple[Any, ...], list[int]] = {}
            first: dict[tuple[Any, ...], tuple[Any, ...]] = {}
            for i, r in enumerate(self.robots):
                key = (_hashable(r.reference), _hashable(r.disturbance), _hashable(r.pushes), r.Ts, r.substeps, r.h, r.n_rows)
                first.setdefault(key, (r.reference, r.disturbance, r.pushes, r.Ts, r.substeps, r.h, r.n_rows))
                groups.setdefault(key, []).append(i)
            self._groups_of_signals = [(first[key], members) for key, members in groups.items()]
        return self._groups_of_signals

    # ------------------------------------------------------------------------------------------
    def run(self, progress: Callable[[int, int], None] | None, others: list[_Single]) -> None:
        """The lockstep loop over every robot (fast ones here, `others` one period each)."""
        n = self.n
        live = np.arange(n, dtype=np.intp)
        # t_0: the first sensed state resets each controller (run_loop: controller.reset(obs.x))
        self._tables(0)
        x0 = self.x_true + self.bias + self.t_noise[0]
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
        self._tables(k)
        kb = k - self.k0
        log = self.log
        every = len(live) == self.n
        ix: Any = slice(None) if every else live  # basic indexing while every robot runs
        x_true = self.x_true[ix]
        x = x_true + self.bias[ix] + self.t_noise[kb, ix]
        x_ref, dx_ref = self.t_ref[kb, ix], self.t_dref[kb, ix]
        log["x"][k, ix], log["x_true"][k, ix] = x, x_true
        log["x_ref"][k, ix], log["dx_ref"][k, ix] = x_ref, dx_ref
        log["d_true"][k, ix], log["f_push"][k, ix] = self.t_d[kb, ix], self.t_push[kb, ix]
        log["pos_xy"][k, ix] = self.pos_xy[ix]
        if self.contact is not None:
            self.contact[k, ix] = self.mujoco.contact[ix]
        finite = np.isfinite(x_true).all(axis=1)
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
        fell = finite & (np.abs(x_true[:, S.THETA]) > FALL_PITCH)
        bad_u = finite & ~fell & ~np.isfinite(u).all(axis=1)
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
                if not finite[j]:
                    r.status, r.reason = "diverged", "the plant's state is not finite"
                elif fell[j]:
                    r.status, r.reason = "fell", f"|θ| = {abs(x_true[j, S.THETA]):.4g} rad > π/2"
                elif bad_u[j]:
                    r.status, r.reason = "diverged", f"{self.groups[r.group][0].name} returned a non-finite torque"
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
        kb = k - self.k0
        ix: Any = slice(None) if every else live
        pushed = self.pushed[ix]
        with_push = self.t_in_push is not None and bool(pushed.any())
        if self.plant == "analytic":
            d = self.t_in[kb] if every else self.t_in[kb][..., live]
            push = None
            if with_push:
                push = self.t_in_push[kb] if every else self.t_in_push[kb][..., live]  # type: ignore[index]
            return self.analytic.advance(live, every, u_applied, d, push, pushed, self.h[ix]).tolist()
        push = self.t_in_push[kb, ix] if with_push else None  # type: ignore[index]
        cmd = u_applied[:, None, :] + self.t_in[kb, ix]  # u + d(t0 + i h), as MujocoPlant.advance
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


def _type_name(value: object) -> str:
    return type(value).__qualname__


def _checked_arguments(
    scenarios: object, plant: object, threads: object, progress: object, mujoco_engine: object
) -> list[Scenario]:
    """simulate_batch's arguments checked, types first (TypeError naming the argument, and for a
    scenario its index and type), then values (UsageError); the scenarios as a list."""
    if isinstance(scenarios, (Scenario, str, bytes)) or not isinstance(scenarios, Iterable):
        raise TypeError(f"scenarios: expected a sequence of twir_mj.scenario.Scenario (got {_type_name(scenarios)})")
    listed = list(scenarios)
    for i, sc in enumerate(listed):
        if not isinstance(sc, Scenario):
            raise TypeError(f"scenarios[{i}]: expected a twir_mj.scenario.Scenario (got {_type_name(sc)})")
    for name, value in (("plant", plant), ("mujoco_engine", mujoco_engine)):
        if not isinstance(value, str):
            raise TypeError(f"{name}: expected a str (got {_type_name(value)})")
    if isinstance(threads, bool) or not isinstance(threads, numbers.Integral):
        raise TypeError(f"threads: expected an int (got {_type_name(threads)})")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress: expected a callable progress(done, total) or None (got {_type_name(progress)})")
    if plant not in PLANTS:
        raise UsageError(f"plant: expected one of {', '.join(PLANTS)} (got {plant!r})")
    if mujoco_engine not in MUJOCO_ENGINES:
        raise UsageError(f"mujoco_engine: expected one of {', '.join(MUJOCO_ENGINES)} (got {mujoco_engine!r})")
    if threads < 1:
        raise UsageError(f"threads: expected at least 1 (got {threads})")
    return listed


def simulate_batch(
    scenarios: Sequence[Scenario],
    plant: str = "mujoco",
    *,
    threads: int = 2,
    progress: Callable[[int, int], None] | None = None,
    mujoco_engine: str = "batch",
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

    Raises:
        TypeError: an argument of the wrong type (a scenario that is not a `Scenario`: its index
            and type are named), before anything is built.
        UsageError: an unknown plant or engine, or threads < 1.
        ScenarioError: a condition the plant cannot represent (before anything runs), as simulate.
    """
    scenarios = _checked_arguments(scenarios, plant, threads, progress, mujoco_engine)
    if not scenarios:
        return []
    slow = [i for i, sc in enumerate(scenarios) if fast_path_reason(sc)]
    slow_set = set(slow)
    fast = [i for i in range(len(scenarios)) if i not in slow_set]
    singles = {i: _Single(scenarios[i], plant) for i in slow}  # raises ScenarioError, as simulate
    start = time.perf_counter()
    engine = _Fast([scenarios[i] for i in fast], plant, threads, mujoco_engine) if fast else None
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
                results[i] = simulate(scenarios[i], plant)
            else:
                results[i] = engine.result(j, wall)
    return [r for r in results if r is not None]
