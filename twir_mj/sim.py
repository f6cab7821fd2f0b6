"""The closed loop: plant ↔ controller at T_s with zero-order hold, one logged row per period.

At each control instant t_k = k T_s (k = 0 … N): sense x_k, evaluate the reference, let the
controller compute u_k, log the row, check for a fall or divergence, then hold u_k (plus the
unknown disturbance d(t)) on the plant over [t_k, t_{k+1}). The run ends early, and says so,
when the robot falls (|θ| > π/2) or the state stops being finite.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Literal

import numpy as np
from numpy.typing import NDArray

from twir_mj.plants import Plant, make_plant
from twir_mj.scenario import Scenario, build_controller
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
    t_end: float = 0.0  # time of the last logged row [s]
    wall_time: float = 0.0  # [s]
    extras: dict[str, float] = field(default_factory=dict)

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
        }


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
    controller = build_controller(scenario.controller, Ts)

    t = np.arange(n) * Ts
    x = np.full((n, NX), np.nan)
    x_ref = np.zeros((n, NX))
    dx_ref = np.zeros((n, NX))
    u = np.zeros((n, NU))
    d_true = np.zeros((n, NU))
    d_hat = np.zeros((n, NU))
    pos_xy = np.zeros((n, 2))

    x0 = scenario.initial_state.vector()
    plant_obj.reset(x0)
    controller.reset(plant_obj.sense())
    status: Status = "completed"
    last = n - 1
    start = time.perf_counter()
    for k in range(n):
        tk = float(t[k])
        xk = plant_obj.sense()
        ref = reference(tk)
        x[k], x_ref[k], dx_ref[k] = xk, ref.x, ref.dx
        d_true[k] = disturbance(tk)
        pos_xy[k] = plant_obj.position_xy()
        if not np.all(np.isfinite(xk)):
            status, last = "diverged", k
            break
        uk = controller.step(tk, xk, ref)
        u[k], d_hat[k] = uk, controller.d_hat
        if abs(xk[S.THETA]) > FALL_PITCH:
            status, last = "fell", k
            break
        if not np.all(np.isfinite(uk)):
            status, last = "diverged", k
            break
        if k + 1 < n:
            plant_obj.advance(uk, disturbance, tk, Ts)
        if progress is not None and (k % 500 == 0 or k == n - 1):
            progress(k + 1, n)
    wall = time.perf_counter() - start
    rows = slice(0, last + 1)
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
        t_end=float(t[last]),
        wall_time=wall,
    )
