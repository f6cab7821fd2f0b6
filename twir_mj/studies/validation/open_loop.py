"""Section 3: identical torque inputs on both plants over their valid horizon.

Zero torque from a tilt, torque pulses, a sinusoidal yaw input; compared until |θ| passes
OPEN_LOOP_PITCH_LIMIT on either plant (from there the unstable pole amplifies any difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np

from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.sim.environment import FALL_PITCH
from twir_mj.model.params import Params
from twir_mj.plants.api import zero_disturbance
from twir_mj.model.state import NU, S, U
from twir_mj.studies.validation.checks import (
    CAUSES,
    OPEN_LOOP_ANGLE_TOL,
    OPEN_LOOP_PITCH_LIMIT,
    OPEN_LOOP_TFALL_TOL,
    OPEN_LOOP_X_TOL,
    ByPlant,
    Check,
    Matrix,
    Vector,
)
from twir_mj.studies.validation.contacts import ContactLog, ContactRecorder, ContactSummary, contact_summary

__all__ = ["OpenLoopInput", "OPEN_LOOP_INPUTS", "AngleDiffs", "OpenLoopRun", "open_loop"]


@dataclass(frozen=True)
class OpenLoopInput:
    """An open-loop experiment: initial state (eq. 4), torque program u(t) [N·m], maximum duration [s]."""

    name: str
    description: str
    x0: tuple[float, ...]
    torque: Callable[[float], Vector]
    duration: float


def _state(theta: float = 0.0) -> tuple[float, ...]:
    """A paper state at rest with pitch θ [rad]."""
    return tuple(theta if i == S.THETA else 0.0 for i in S)


def _zero_torque(t: float) -> Vector:
    return np.zeros(NU)


def _pulses(t: float) -> Vector:
    """+0.02 N·m on both wheels for 50 ms, −0.03 N·m at 100–150 ms."""
    if t < 0.05:
        return np.full(NU, 0.02)
    if 0.1 <= t < 0.15:
        return np.full(NU, -0.03)
    return np.zeros(NU)


def _yaw_sine(t: float) -> Vector:
    """τ_R = −τ_L = 0.02 sin(2π t) N·m."""
    a = 0.02 * math.sin(2 * math.pi * 1.0 * t)
    u = np.zeros(NU)
    u[U.LEFT], u[U.RIGHT] = -a, a
    return u


OPEN_LOOP_INPUTS: tuple[OpenLoopInput, ...] = (
    OpenLoopInput("tilt_zero_torque", "θ0 = 0.05 rad, u = 0: the robot falls forward", _state(0.05), _zero_torque, 2.0),
    OpenLoopInput(
        "torque_pulses",
        "from upright: τ = +0.02 N·m on both wheels for 50 ms, −0.03 N·m at 100–150 ms",
        _state(),
        _pulses,
        2.0,
    ),
    OpenLoopInput("yaw_sine", "from upright: τ_R = −τ_L = 0.02 sin(2π t) N·m (pure yaw)", _state(), _yaw_sine, 2.0),
)
"""The open-loop experiments of the report (identical torque on both plants)."""


@dataclass(frozen=True)
class AngleDiffs:
    """Largest |MuJoCo − analytic| of x [m], θ [rad], ψ [rad]."""

    x: float
    theta: float
    psi: float


@dataclass(frozen=True)
class OpenLoopRun:
    """One open-loop experiment on both plants (trajectories N×6, paper state eq. 4)."""

    name: str
    description: str
    case: str
    t: Vector  # [s], the valid horizon
    x_mujoco: Matrix
    x_analytic: Matrix
    t_full: Vector  # [s], until both passed the limit (for the plots)
    x_mujoco_full: Matrix
    x_analytic_full: Matrix
    horizon: float  # [s]
    t_fall: ByPlant[float]  # time |θ| passed OPEN_LOOP_PITCH_LIMIT [s]; NaN if it did not
    contact: ContactLog
    contact_summary: ContactSummary
    checks: tuple[Check, ...]

    @property
    def max_abs_diff(self) -> AngleDiffs:
        """Largest differences over the valid horizon."""
        diff = np.abs(self.x_mujoco - self.x_analytic)
        return AngleDiffs(
            x=float(np.max(diff[:, S.X])), theta=float(np.max(diff[:, S.THETA])), psi=float(np.max(diff[:, S.PSI]))
        )


def open_loop(
    p: Params,
    experiment: OpenLoopInput,
    *,
    model: mujoco.MjModel | None = None,
    Ts: float = 0.001,
    case: str = "",
) -> OpenLoopRun:
    """Drive MujocoPlant and AnalyticPlant with the same torque, held over each period Ts [s].

    Both run until either |θ| exceeds OPEN_LOOP_PITCH_LIMIT (the valid horizon) or the duration
    ends.
    """
    mj = ContactRecorder(p, model)
    an = AnalyticPlant(p)
    x0 = np.array(experiment.x0, dtype=float)
    mj.reset(x0)
    an.reset(x0)
    n = round(experiment.duration / Ts)
    t, xm, xa = [], [], []
    fall_mj = fall_an = math.nan
    for k in range(n + 1):
        tk = k * Ts
        a, b = mj.sense(), an.sense()
        t.append(tk)
        xm.append(a)
        xa.append(b)
        if math.isnan(fall_mj) and abs(a[S.THETA]) > OPEN_LOOP_PITCH_LIMIT:
            fall_mj = tk
        if math.isnan(fall_an) and abs(b[S.THETA]) > OPEN_LOOP_PITCH_LIMIT:
            fall_an = tk
        both = not (math.isnan(fall_mj) or math.isnan(fall_an))
        if both or k == n or abs(a[S.THETA]) > FALL_PITCH or abs(b[S.THETA]) > FALL_PITCH:
            break
        u = experiment.torque(tk)
        mj.advance(u, zero_disturbance, tk, Ts)
        an.advance(u, zero_disturbance, tk, Ts)
    t_all, xm_all, xa_all = np.array(t), np.array(xm), np.array(xa)
    # The valid horizon: until the first of the two plants passes the pitch limit.
    first = min((v for v in (fall_mj, fall_an) if not math.isnan(v)), default=t_all[-1])
    keep = t_all <= first + 1e-12
    t_arr, xm_arr, xa_arr = t_all[keep], xm_all[keep], xa_all[keep]
    diff = xm_arr - xa_arr
    cause = CAUSES["open_loop"]
    name = experiment.name
    checks = [
        Check("open_loop", f"{name}: max |Δθ|", 0.0, float(np.max(np.abs(diff[:, S.THETA]))), OPEN_LOOP_ANGLE_TOL,
              "max", "rad", cause, case),
        Check("open_loop", f"{name}: max |Δx|", 0.0, float(np.max(np.abs(diff[:, S.X]))), OPEN_LOOP_X_TOL,
              "max", "m", cause, case),
        Check("open_loop", f"{name}: max |Δψ|", 0.0, float(np.max(np.abs(diff[:, S.PSI]))), OPEN_LOOP_ANGLE_TOL,
              "max", "rad", cause, case),
    ]
    if experiment.x0[S.THETA] != 0 or name == "torque_pulses":
        tm = fall_mj if not math.isnan(fall_mj) else t_arr[-1]
        ta = fall_an if not math.isnan(fall_an) else t_arr[-1]
        checks.append(Check("open_loop", f"{name}: time to |θ| = {OPEN_LOOP_PITCH_LIMIT} rad", ta, tm,
                            OPEN_LOOP_TFALL_TOL, "rel", "s", cause, case))
    log = mj.log()
    return OpenLoopRun(
        name=name,
        description=experiment.description,
        case=case,
        t=t_arr,
        x_mujoco=xm_arr,
        x_analytic=xa_arr,
        t_full=t_all,
        x_mujoco_full=xm_all,
        x_analytic_full=xa_all,
        horizon=float(t_arr[-1]),
        t_fall=ByPlant(mujoco=fall_mj, analytic=fall_an),
        contact=log,
        contact_summary=contact_summary(log),
        checks=tuple(checks),
    )
