"""The closed loop: plant ↔ controller at T_s with zero-order hold, one logged row per period.

At each control instant t_k = k T_s (k = 0 … N): sense x_k, evaluate the reference, let the
controller compute u_k, log the row, check for a fall or divergence, then hold u_k (plus the
unknown disturbance d(t)) on the plant over [t_k, t_{k+1}). The run ends early, and says so,
when the robot falls (|θ| > π/2) or the state stops being finite.

Conditions of the scenario (issue 5), and when they act:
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
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np
from numpy.typing import NDArray

from twir_mj.plants import AnalyticPlant, Plant, make_plant
from twir_mj.scenario import Scenario, ScenarioError, build_controller
from twir_mj.state import NU, NX, S

__all__ = ["SimResult", "simulate", "FALL_PITCH", "Status"]

FALL_PITCH = math.pi / 2
"""|θ| beyond which the robot has fallen over [rad]."""

Status = Literal["completed", "fell", "diverged"]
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
        """The arrays of log.npz (DESIGN.md contract: t, x, x_ref, u, d_true, d_hat, and more)."""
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


def simulate(
    scenario: Scenario,
    plant: str | Plant = "mujoco",
    *,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run `scenario` on a plant ("mujoco", "analytic", or a Plant object).

    Args:
        scenario: the validated scenario.
        plant: plant name or an already built plant (its parameters are the plant's truth).
        progress: called as progress(done_steps, total_steps) every few hundred steps.
    """
    params = scenario.plant.params()
    plant_obj = make_plant(plant, params, friction=scenario.plant.friction) if isinstance(plant, str) else plant
    plant_name = plant if isinstance(plant, str) else type(plant).__name__
    Ts = scenario.control_period
    n = scenario.steps + 1  # rows at t_0 … t_N
    reference = scenario.reference.build()
    disturbance = scenario.disturbance()
    pushes = scenario.pushes()
    controller = build_controller(scenario.controller, Ts)
    env, sensor_spec, act = scenario.environment, scenario.sensor, scenario.actuator
    noise_std, bias = sensor_spec.noise_std.vector(), sensor_spec.bias.vector()
    noisy = bool(np.any(noise_std > 0))
    rng = np.random.default_rng(scenario.seed)
    limit = act.torque_limit
    pending: deque[Array] = deque(np.zeros(NU) for _ in range(act.latency_periods))
    tell_applied = getattr(controller, "note_applied", None)

    t = np.arange(n) * Ts
    x = np.full((n, NX), np.nan)
    x_true = np.full((n, NX), np.nan)
    x_ref = np.zeros((n, NX))
    dx_ref = np.zeros((n, NX))
    u = np.zeros((n, NU))
    u_applied = np.zeros((n, NU))
    d_true = np.zeros((n, NU))
    d_hat = np.zeros((n, NU))
    f_push = np.zeros((n, 2))
    pos_xy = np.zeros((n, 2))
    compute = np.zeros(n)

    if env.friction_change is not None and isinstance(plant_obj, AnalyticPlant):
        raise ScenarioError(
            scenario.name, "environment.friction_change", "expected --plant mujoco (the analytic plant never slips)"
        )
    x0 = scenario.initial_state.vector()
    plant_obj.reset(x0)
    if env.slope is not None:
        plant_obj.set_slope(env.slope.angle, env.slope.direction)
    payload_done = friction_done = False

    def measure(xt: Array) -> Array:
        return xt + bias + (noise_std * rng.standard_normal(NX) if noisy else 0.0)

    x_meas0 = measure(plant_obj.sense())
    controller.reset(x_meas0)
    status: Status = "completed"
    reason = ""
    last = n - 1
    start = time.perf_counter()
    for k in range(n):
        tk = float(t[k])
        if env.payload is not None and not payload_done and tk >= env.payload.t - 1e-12:
            plant_obj.add_payload(env.payload.mass, env.payload.height)
            payload_done = True
        if env.friction_change is not None and not friction_done and tk >= env.friction_change.t - 1e-12:
            plant_obj.set_friction(env.friction_change.friction)
            friction_done = True
        xt = plant_obj.sense()
        xk = x_meas0 if k == 0 else measure(xt)
        ref = reference(tk)
        x[k], x_true[k], x_ref[k], dx_ref[k] = xk, xt, ref.x, ref.dx
        d_true[k] = disturbance(tk)
        if pushes is not None:
            f_push[k] = pushes(tk)
        pos_xy[k] = plant_obj.position_xy()
        if not np.all(np.isfinite(xt)):
            status, last = "diverged", k
            reason = getattr(plant_obj, "failure_reason", "") or "the plant's state is not finite"
            break
        c0 = time.perf_counter()
        uk = controller.step(tk, xk, ref)
        compute[k] = time.perf_counter() - c0
        u[k], d_hat[k] = uk, controller.d_hat
        if abs(xt[S.THETA]) > FALL_PITCH:
            status, last = "fell", k
            reason = f"|θ| = {abs(xt[S.THETA]):.3f} rad > π/2"
            break
        if not np.all(np.isfinite(uk)):
            status, last = "diverged", k
            reason = f"{controller.name} returned a non-finite torque"
            break
        if pending:
            pending.append(np.array(uk, dtype=float))
            ua = pending.popleft()
        else:
            ua = uk
        if limit is not None:
            ua = np.clip(ua, -limit, limit)
        u_applied[k] = ua
        if tell_applied is not None and (pending or limit is not None):
            tell_applied(ua)
        if k + 1 < n:
            if pushes is None:
                plant_obj.advance(ua, disturbance, tk, Ts)
            else:
                plant_obj.advance(ua, disturbance, tk, Ts, push=pushes)
        if progress is not None and (k % 500 == 0 or k == n - 1):
            progress(k + 1, n)
    wall = time.perf_counter() - start
    rows = slice(0, last + 1)
    steps_run = compute[: last + 1]
    logs = {"x_true": x_true[rows], "u_applied": u_applied[rows], "f_push": f_push[rows]}
    return SimResult(
        scenario=scenario,
        plant=plant_name,
        t=t[rows],
        x=x[rows],
        x_ref=x_ref[rows],
        dx_ref=dx_ref[rows],
        u=u[rows],
        d_true=d_true[rows],
        d_hat=d_hat[rows],
        pos_xy=pos_xy[rows],
        status=status,
        reason=reason,
        t_end=float(t[last]),
        wall_time=wall,
        extras={
            "compute_per_step_mean_s": float(np.mean(steps_run)),
            "compute_per_step_max_s": float(np.max(steps_run)),
        },
        logs=logs,
    )
