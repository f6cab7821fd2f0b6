"""The closed loop: a controller driving an `Environment` at T_s with zero-order hold, one logged
row per control period.

At each control instant t_k = k T_s (k = 0 … N): the environment observes (events, true and
sensed state, reference, disturbance); a diverged state ends the run; the controller computes
u_k; the row is logged; a fall or a non-finite torque ends the run; the actuator turns u_k into
the applied torque, which the controller is told (`note_applied`) and the plant holds over
[t_k, t_{k+1}). The run ends early, and says so, when the robot falls (|θ| > π/2) or the state
or the torque stops being finite.

Conditions of the scenario, and when they act:
- input torques d(t) (sinusoid, constant, step, ramp) and pushes (forces on the body): functions
  of continuous time, sampled by the plant at every physics step (MuJoCo) / RK4 stage (analytic);
  logged at t_k as d_true and f_push.
- sensor bias and Gaussian noise: once per control period, on what the controller reads (x in the
  log); the true state is logged as x_true; the noise comes from default_rng(scenario.seed), so
  the same seed gives the same log. Falls are detected on the true state.
- actuator latency (whole periods) and torque limit: once per control period; the log keeps the
  command as u and the torque actually applied as u_applied, and the controller is told the
  applied torque (note_applied) so that its observer integrates it.
- slope: the whole run; payload and friction change: at the first control instant t_k ≥ t.
Each of these is a part of `twir_mj.sim.conditions`, composed by `twir_mj.sim.environment.Environment`;
when a run ends, and the reason it gives, is `twir_mj.sim.termination`'s rule.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from twir_mj.kernels import _rows  # type: ignore[attr-defined]  # the C row kernel (kernels/_rows.c)
from twir_mj.sim.conditions import TractionLog
from twir_mj.controllers.paper import Controller
from twir_mj.sim.environment import Environment, Observation
from twir_mj.sim.termination import FALL_PITCH, Status
from twir_mj.sim.period import Log, Loop
from twir_mj.sim.fleets import EnvironmentFleet
from twir_mj.controllers.batched import PerRobotControllers
from twir_mj.plants.api import Plant
from twir_mj.scenario.schema import Scenario
from twir_mj.controllers.python import as_controller
from twir_mj.sim.robot import scenario_controller

__all__ = ["SimResult", "simulate", "run_loop", "LoopStepper", "RunLog", "run_result", "log_arrays", "LOG_ARRAYS", "FALL_PITCH", "Status"]

Array = NDArray[np.float64]


@dataclass
class SimResult:
    """Everything logged in one run; arrays hold one row per control period (N rows)."""

    scenario: Scenario
    plant: str
    t: Array  # (N,) [s]
    x: Array  # (N, 6) sensed paper state
    x_ref: Array  # (N, 6) desired state
    dx_ref: Array  # (N, 6) desired state derivative
    u: Array  # (N, 2) torque commanded by the controller [N·m]
    d_true: Array  # (N, 2) injected input disturbance at t_k [N·m]
    d_hat: Array  # (N, 2) observer estimate (zeros without an observer) [N·m]
    pos_xy: Array  # (N, 2) axle midpoint on the floor [m]
    status: Status = "completed"
    reason: str = ""  # why a run that fell or diverged ended, in words
    t_end: float = 0.0  # time of the last logged row [s]
    wall_time: float = 0.0  # [s]
    extras: dict[str, float] = field(default_factory=dict)
    logs: dict[str, Array] = field(default_factory=dict)  # further (N, …) arrays: x_true, u_applied, …

    @property
    def fell(self) -> bool:
        return self.status == "fell"

    def arrays(self) -> dict[str, Array]:
        """The arrays of log.npz (t, x, x_ref, dx_ref, u, d_true, d_hat, pos_xy, and `logs`)."""
        return {
            "t": self.t,
            "x": self.x,
            "x_ref": self.x_ref,
            "dx_ref": self.dx_ref,
            "u": self.u,
            "d_true": self.d_true,
            "d_hat": self.d_hat,
            "pos_xy": self.pos_xy,
        } | self.logs


class RunLog:
    """Preallocated arrays for the rows t_0 … t_N of one run, filled one control instant at a
    time: 2-D (rows, …) views of robot 0 of a `sim.period.Log` (`rows`)."""

    def __init__(self, n_rows: int) -> None:
        self.n_rows = n_rows
        self.rows = Log(n_rows, 1)
        for name in Log.ARRAYS:
            setattr(self, name, getattr(self.rows, name)[:, 0])
        self.compute = self.rows.compute[:, 0]  # controller time per step [s]
        self._observed = (self.x, self.x_true, self.x_ref, self.dx_ref, self.d_true, self.f_push, self.pos_xy)
        self._commanded = (self.u, self.d_hat)

    x: Array
    x_true: Array
    x_ref: Array
    dx_ref: Array
    u: Array
    u_applied: Array
    d_true: Array
    d_hat: Array
    f_push: Array
    pos_xy: Array

    def observe(self, obs: Observation) -> None:
        """The environment's side of row k (one call of the row kernel, `kernels._rows.put`, where
        every part is a float64 vector; numpy's assignment for anything else)."""
        k = obs.k
        try:
            _rows.put(k, self._observed, (obs.x, obs.x_true, obs.ref.x, obs.ref.dx, obs.d_true, obs.f_push, obs.pos_xy))
        except (TypeError, ValueError):  # lists, other dtypes: numpy converts them as it assigns
            self.x[k], self.x_true[k], self.x_ref[k], self.dx_ref[k] = obs.x, obs.x_true, obs.ref.x, obs.ref.dx
            self.d_true[k], self.f_push[k], self.pos_xy[k] = obs.d_true, obs.f_push, obs.pos_xy

    def command(self, k: int, u: NDArray[np.float64], d_hat: NDArray[np.float64], compute: float) -> None:
        """The controller's side of row k: torque commanded, its estimate d̂, its compute time [s]."""
        try:
            _rows.put(k, self._commanded, (u, d_hat))
        except (TypeError, ValueError):  # as observe
            self.u[k], self.d_hat[k] = u, d_hat
        self.compute[k] = compute


class LoopStepper:
    """Deprecated (use `sim.period.Loop`): `run_loop`'s body, one control period per `period()`
    call, on `Loop.step_one`. From `env.reset(seed)` on construction."""

    def __init__(
        self,
        env: Environment,
        controller: Controller,
        *,
        seed: int | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self.env, self.controller = env, controller
        self.n = env.n_periods + 1  # rows at t_0 … t_N
        self.log = RunLog(self.n)
        self.fleet = EnvironmentFleet([env])
        self.loop = Loop(self.fleet, [(PerRobotControllers.of([controller]), np.zeros(1, dtype=np.intp))], self.log.rows, progress)
        self.done = False
        self.fleet.reset([0], [seed])
        controller.reset(self.fleet.obs[0].x)  # type: ignore[union-attr]

    @property
    def status(self) -> Status:
        return self.loop.status[0]

    @property
    def reason(self) -> str:
        return self.loop.reason[0]

    @property
    def k(self) -> int:
        """The last row logged."""
        return self.loop.k

    def period(self) -> bool:
        """One control period (`Loop.step_one`); True once the run has ended (`status`,
        `reason`, `k` then say how and where)."""
        self.done = not self.loop.step_one(self.env, self.controller, self.log)
        return self.done


def run_loop(
    env: Environment,
    controller: Controller,
    *,
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[RunLog, int, Status, str]:
    """Drive `env` with `controller` from reset to the end of the run or a termination
    (`sim.period.Loop`'s period, one robot on its own controller object).

    Returns the log, the index of its last row, the status and the reason (see module docstring).
    """
    # A run that diverges overflows on the way (a torque −K x of a huge sensed x, noise of 1e308
    # times a normal sample): the loop finds the non-finite value and ends the run `diverged`,
    # which summary.json says; numpy's RuntimeWarnings would only say it again, on stderr.
    with np.errstate(over="ignore", invalid="ignore"):
        stepper = LoopStepper(env, controller, seed=seed, progress=progress)
        step, log = stepper.loop.step_one, stepper.log
        while step(env, controller, log):
            pass
    return stepper.log, stepper.k, stepper.status, stepper.reason


LOG_ARRAYS = ("x", "x_true", "x_ref", "dx_ref", "u", "u_applied", "d_true", "d_hat", "f_push", "pos_xy")
"""The per-row arrays of a run's log (`RunLog`'s attributes), by name."""


def run_result(
    scenario: Scenario,
    plant: str,
    times: Array,
    arrays: Mapping[str, Array],
    compute: Array,
    last: int,
    status: Status,
    reason: str,
    wall: float,
    traction: TractionLog | None,
) -> SimResult:
    """The SimResult of a run whose log rows 0…last are `arrays` (LOG_ARRAYS by name) and
    `compute` (controller seconds per row), at instants `times` [s]; `traction`: the contact
    forces recorded, where the plant measures them."""
    rows = slice(0, last + 1)
    steps_run = compute[rows]
    figures = traction.figures(times, last, scenario.control_period) if traction is not None else {}
    return SimResult(
        scenario=scenario,
        plant=plant,
        t=times[rows],
        x=arrays["x"][rows],
        x_ref=arrays["x_ref"][rows],
        dx_ref=arrays["dx_ref"][rows],
        u=arrays["u"][rows],
        d_true=arrays["d_true"][rows],
        d_hat=arrays["d_hat"][rows],
        pos_xy=arrays["pos_xy"][rows],
        status=status,
        reason=reason,
        t_end=float(times[last]),
        wall_time=wall,
        extras={
            "compute_per_step_mean_s": float(np.mean(steps_run)),
            "compute_per_step_max_s": float(np.max(steps_run)),
        }
        | figures,  # traction figures, where the plant measures contact forces
        logs={"x_true": arrays["x_true"][rows], "u_applied": arrays["u_applied"][rows], "f_push": arrays["f_push"][rows]}
        | ({"wheel_contact": traction.forces[rows]} if traction is not None else {}),
    )


def log_arrays(log: RunLog) -> dict[str, Array]:
    """A RunLog's per-row arrays by name (LOG_ARRAYS)."""
    return {name: getattr(log, name) for name in LOG_ARRAYS}


def simulate(
    scenario: Scenario,
    plant: str | Plant = "mujoco",
    *,
    controller: Controller | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run `scenario` on a plant ("mujoco", "analytic", or a Plant object).

    Args:
        scenario: the validated scenario.
        plant: plant name or an already built plant (its parameters are the plant's truth).
        controller: a controller object to run instead of the one the scenario names (which the
            result's scenario, hence summary.json, still records); it is reset at t_0.
        progress: called as progress(done_steps, total_steps) every few hundred steps.

    Raises:
        ScenarioError: a condition the plant cannot represent (before anything runs).
    """
    env = Environment(scenario, plant)
    controller = scenario_controller(scenario) if controller is None else as_controller(controller)
    start = time.perf_counter()
    log, last, status, reason = run_loop(env, controller, progress=progress)
    wall = time.perf_counter() - start
    return run_result(scenario, env.plant_name, env.times, log_arrays(log), log.compute, last, status, reason, wall, env.traction)
