"""The step-level seam: one robot in one scenario, stepped one control period at a time.

`Environment(scenario, plant)` composes a plant (`twir_mj.plants.api.Plant`) with the scenario's
reference, input disturbances and pushes, sensor errors, actuator and timed events
(`twir_mj.sim.conditions`). It knows nothing of controllers: the closed loop (`twir_mj.sim.loop.simulate`),
a batched engine or a Gymnasium environment drive it the same way:

    obs = env.reset(seed)                      # t_0: sensed state, reference, d(t_0), …
    while True:
        u = controller.step(obs.t, obs.x, obs.ref)
        obs, info = env.step(u)                # hold u (after the actuator) over [t_k, t_{k+1})
        if info.termination or obs.k == env.n_periods: break

`step(u)` is `actuate(u)` (latency, torque limit) then `advance(u_applied)`; both are public so
that a caller can log the applied torque of the last instant without stepping past the run.
At every control instant t_k = k T_s the timed events due are applied, then the plant is sensed
(x_true) and measured (x, what a controller reads: x_true, or with `sensor.model: imu` the
on-board estimate of `conditions.ImuSensor` from the plant's IMU and encoders, plus the sensor's
bias and noise). A robot has fallen when |θ_true| > π/2; a run has diverged when the true state is
not finite. A motor model (`actuator.motor`) bounds the torque by the torque–speed line at the
wheel speeds of x_true (`actuate`). Where the plant measures contact forces (MuJoCo) they are
recorded at every instant into `traction` (`conditions.TractionLog`; its figures go to summary.json).
When a run ends early, and why, is `twir_mj.sim.termination`'s rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from twir_mj.sim.tables import BLOCK_PERIODS, BlockTables
from twir_mj.signals import disturbances as dist
from twir_mj.signals import references as refs
from twir_mj.signals.disturbances import no_disturbance, pair_sampler
from twir_mj.sim.build import build_parts
from twir_mj.sim.conditions import TractionLog, wheel_speeds
from twir_mj.controllers.paper import RefSample
from twir_mj.plants.api import Plant, check_plant_conditions
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.robot import scenario_plant
from twir_mj.sim.termination import FALL_PITCH, Termination, termination

__all__ = ["Environment", "Observation", "StepInfo", "Termination", "FALL_PITCH"]

Vector = NDArray[np.float64]

class Observation(NamedTuple):
    """Everything known at control instant t_k; arrays in the paper's state and input order
    (immutable; a NamedTuple, made every control period: a third of a frozen dataclass's cost)."""

    k: int  # index of the control instant
    t: float  # t_k = k T_s [s]
    x: Vector  # (6,) sensed paper state: what a controller reads
    x_true: Vector  # (6,) the state before sensor bias and noise
    ref: RefSample  # the reference x_d(t_k), ẋ_d(t_k)
    d_true: Vector  # (2,) input disturbance at t_k [N·m] (unknown to a controller)
    f_push: Vector  # (2,) horizontal push on the body at t_k, world frame [N]
    pos_xy: Vector  # (2,) axle midpoint on the floor [m]


@dataclass(frozen=True, slots=True)
class StepInfo:
    """What `step` did besides observing: the torque the motors held, and a termination, if any."""

    u_applied: Vector  # (2,) [N·m]
    termination: Termination | None


class Environment:
    """One robot in one scenario, stepped one control period at a time (see the module docstring).

    Args:
        scenario: the validated scenario.
        plant: "mujoco", "analytic" or a built Plant (its parameters are the plant's truth).

    Raises:
        ScenarioError: a condition the plant cannot represent (`twir_mj.plants.api.check_plant_conditions`:
            a friction change or a friction without slip, an IMU on a plant without one).
    """

    def __init__(self, scenario: Scenario, plant: str | Plant = "mujoco") -> None:
        self.scenario = scenario
        if isinstance(plant, str):
            self.plant_name = plant
            check_plant_conditions(scenario, plant)  # before a MuJoCo plant is built
            self.plant: Plant = scenario_plant(scenario, plant)
        else:
            self.plant_name, self.plant = type(plant).__name__, plant
            check_plant_conditions(scenario, plant, self.plant_name)
        env = scenario.environment
        self.control_period = scenario.control_period
        self.n_periods = scenario.steps
        self.times = np.arange(self.n_periods + 1) * self.control_period  # t_0 … t_N [s]
        self._times = self.times.tolist()  # the same instants as Python floats (no numpy scalar per period)
        parts = build_parts(scenario, self.plant)  # sim.build: the one builder of running parts
        self.reference, self.disturbance, self.pushes = parts.reference, parts.disturbance, parts.pushes
        self.sensor, self.imu, self.actuator = parts.sensor, parts.imu, parts.actuator
        # Contact forces, where the plant measures them (MuJoCo): one row per control instant.
        self.traction: TractionLog | None = None
        self._x_true = np.zeros(6)
        self.events = parts.events
        self._k = 0
        self._d_src: object = None  # the disturbance that _d_pair samples (rebuilt if it is replaced)
        self._d_pair = pair_sampler(self.disturbance)
        self._tables: BlockTables | None = None  # the run's known functions of time (reset)
        self._tab_mujoco = False
        self._tab_stages = False  # the plant reads d and the push at its RK4 stages from the tables
        self._tab_block = -1  # the block whose stage inputs _tab_in / _tab_in_push hold
        self._tab_in: NDArray[np.float64] | None = None  # (periods, substeps, 3, 2) of robot 0
        self._tab_in_push: NDArray[np.float64] | None = None
        self._tab_src: tuple[object, object, object] = (None, None, None)

    def __getstate__(self) -> dict[str, object]:
        """For pickle and deepcopy: everything but the cached d(t) sampler (a closure of
        `disturbances.pair_sampler`), rebuilt from the disturbance on its next use."""
        state = self.__dict__.copy()
        state["_d_src"], state["_d_pair"] = None, no_disturbance
        state["_tables"], state["_tab_src"] = None, (None, None, None)  # made anew at the next reset
        state["_tab_block"], state["_tab_in"], state["_tab_in_push"] = -1, None, None
        return state

    def time(self, k: int) -> float:
        """t_k [s]."""
        return self._times[k] if 0 <= k <= self.n_periods else k * self.control_period

    def _d_true(self, t: float) -> Vector:
        """d(t) [N·m] (2,) for the log: `self.disturbance(t)` bit for bit, through
        `disturbances.pair_sampler` (no array per part of a sum)."""
        if self.disturbance is not self._d_src:
            self._d_src, self._d_pair = self.disturbance, pair_sampler(self.disturbance)
        return np.array(self._d_pair(t))

    def reset(self, seed: int | None = None) -> Observation:
        """Start the run: the initial state on the scenario's floor, sensor noise from `seed`
        (default: the scenario's seed). Returns the observation at t_0."""
        self.plant.reset(self.scenario.initial_state.vector())
        slope = self.scenario.environment.slope
        if slope is not None:
            self.plant.set_slope(slope.angle, slope.direction)
        rng = np.random.default_rng(self.scenario.seed if seed is None else seed)
        self.sensor.reset(rng)
        if self.imu is not None:
            self.imu.reset(rng, self.scenario.initial_state.vector())
        self.actuator.reset()
        self.events.reset()
        self.traction = TractionLog(self.n_periods + 1) if self.plant.measures_contact else None
        self._tables = self._make_tables()
        self._k = 0
        return self._observe()

    def _make_tables(self) -> BlockTables | None:
        """x_d(t_k), ẋ_d(t_k), d(t_k), the push at t_k and (MuJoCo) d and the push at every
        physics step t_k + i h, as tables of blocks of periods: the batched engine's
        `sim.tables.BlockTables` (one implementation, `signals.sampling`'s arithmetic, the
        scalar calls' bits) for this one robot. None where a signal is not one of the kinds
        sampled on arrays (or was replaced by a live one, as the viewer's pushes): then each is
        called at its instants."""
        reference, disturbance, pushes = self.reference, self.disturbance, self.pushes
        known = (
            isinstance(reference, (refs.Setpoint, refs.Circle))
            and isinstance(disturbance, dist.Sum)
            and all(isinstance(p, (dist.Sinusoid, dist.Constant, dist.Step, dist.Ramp)) for p in disturbance.parts)
            and (pushes is None or (isinstance(pushes, dist.PushSum) and all(isinstance(p, dist.Push) for p in pushes.parts)))
        )
        if not known:
            return None
        mujoco = self.plant.steps_physics  # d and pushes tabled at its physics steps, not RK4 stages
        # the analytic plant: d and pushes at its RK4 stage times (the batch's analytic layout)
        stages = not mujoco and getattr(self.plant, "stage_inputs", False)
        if mujoco:
            substeps = self.plant.physics_steps(self.control_period)
        else:
            substeps = self.plant.substeps if stages else 1  # type: ignore[attr-defined]
        robot = _TableRobot(reference, disturbance, pushes, self.control_period, substeps,
                            self.plant.timestep if mujoco else 0.0, self.n_periods + 1)
        self._tab_src = (reference, disturbance, pushes)
        self._tab_mujoco, self._tab_stages, self._tab_block = mujoco, stages, -1
        return BlockTables([robot], stages, substeps, pushes is not None)

    def _table(self, k: int) -> BlockTables | None:
        """The tables holding period k, loaded; None where the signals are called (see _make_tables)."""
        T = self._tables
        if T is None or not 0 <= k <= self.n_periods:
            return None
        src = self._tab_src
        if self.reference is not src[0] or self.disturbance is not src[1] or self.pushes is not src[2]:
            T = self._tables = self._make_tables()
            if T is None:
                return None
        if k // BLOCK_PERIODS != T.block:
            T.load(k)
        return T

    def actuate(self, u: Vector) -> Vector:
        """The torque the motors hold over the coming period when `u` [N·m] is commanded now.

        A motor model bounds it by the torque–speed line at the wheel speeds of the instant,
        taken from the plant's true state (`conditions.wheel_speeds` of x_true with the plant's
        r and d: what the motor shafts turn at, as the motor's own physics sees it)."""
        if self.actuator.motor is None:
            return self.actuator(u)
        p = self.plant.params
        return self.actuator(u, wheel_speeds(self._x_true, p.r, p.d))

    def advance(self, u_applied: Vector) -> Observation:
        """Hold `u_applied` (plus d(t) and pushes) over [t_k, t_{k+1}); the observation at t_{k+1}."""
        k = self._k
        T = self._table(k) if self._tab_mujoco or self._tab_stages else None
        if T is not None and self._tab_stages:  # d(t) and the push at the RK4 stages from the tables
            if T.block != self._tab_block:  # the block of robot 0, [period][substep][stage][L, R]
                self._tab_block = T.block
                self._tab_in = np.ascontiguousarray(T.t_in[..., 0])
                self._tab_in_push = None if T.t_in_push is None else np.ascontiguousarray(T.t_in_push[..., 0])
            kb = k - T.k0
            p_in = self._tab_in_push
            inputs = (self._tab_in[kb], None if p_in is None else p_in[kb])  # type: ignore[index]
            self.plant.advance(u_applied, self.disturbance, self.time(k), self.control_period, push=self.pushes, inputs=inputs)  # type: ignore[call-arg]
        elif T is not None:  # d(t) and the push at the physics steps from the tables
            kb = k - T.k0
            inputs = (T.t_in[kb, 0], None if T.t_in_push is None else T.t_in_push[kb, 0])
            self.plant.advance(u_applied, self.disturbance, self.time(k), self.control_period, push=self.pushes, inputs=inputs)  # type: ignore[call-arg]
        else:
            self.plant.advance(u_applied, self.disturbance, self.time(k), self.control_period, push=self.pushes)
        self._k = k + 1
        return self._observe()

    def step(self, u: Vector) -> tuple[Observation, StepInfo]:
        """actuate(u), then advance: the observation at t_{k+1} and what happened."""
        u_applied = self.actuate(u)
        obs = self.advance(u_applied)
        return obs, StepInfo(u_applied, self.termination(obs))

    def termination(self, obs: Observation) -> Termination | None:
        """Diverged (the true state is not finite: the plant's failure_reason) or fell
        (|θ| > π/2), else None (`twir_mj.sim.termination.termination`)."""
        return termination(obs.x_true, self.plant.failure_reason)

    def _observe(self) -> Observation:
        t = self.time(self._k)
        self.events.apply_due(self.plant, t)
        x_true = self.plant.sense()
        self._x_true = x_true
        if self.traction is not None:
            self.traction.record(self._k, self.plant.contact_forces())
        x = self.sensor.measure(x_true if self.imu is None else self.imu.measure(*self.plant.imu_reading()))
        T = self._table(self._k)
        if T is not None:
            kb = self._k - T.k0
            ref, d_true, f_push = RefSample(T.t_ref[kb, 0], T.t_dref[kb, 0]), T.t_d[kb, 0], T.t_push[kb, 0]
        else:
            ref, d_true = self.reference(t), self._d_true(t)
            f_push = self.pushes(t) if self.pushes is not None else np.zeros(2)
        # positional: a keyword NamedTuple call costs 0.2 µs more, every control period
        return Observation(self._k, t, x, x_true, ref, d_true, f_push, self.plant.position_xy())


@dataclass(frozen=True, slots=True)
class _TableRobot:
    """What `sim.tables.BlockTables` reads of one robot (its `TableRobot`): signals, periods, no noise."""

    reference: object
    disturbance: object
    pushes: object
    Ts: float
    substeps: int
    h: float
    n_rows: int
    last: int = -1
    rng: None = None
    noise_std: object = None
