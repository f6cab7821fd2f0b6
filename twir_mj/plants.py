"""The two plants the closed loop can drive: MuJoCo (default) and the paper's analytic ODE.

Both take, over one control period, a held torque command u [N·m] plus an input disturbance
d(t) [N·m] that the controller does not see, and report the paper state afterwards.
- MujocoPlant evaluates d(t) at the start of every physics step (timestep in models/twir.xml).
- AnalyticPlant integrates eq. (5) with classical RK4 at `substeps` steps per period, evaluating
  d(t) at each RK4 stage; the heading-frame kinematics give the floor path (x_w, y_w).
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.mjcf import DEFAULT_FRICTION, NAMES, build_model
from twir_mj.model import dynamics
from twir_mj.params import Params
from twir_mj.sensing import StateSensor, embed_state
from twir_mj.state import NX, S

__all__ = ["Plant", "MujocoPlant", "AnalyticPlant", "DisturbanceFn", "make_plant", "PLANTS"]

Vector = NDArray[np.float64]
DisturbanceFn = Callable[[float], Vector]
"""Input disturbance at time t [s] → [d_L, d_R] [N·m], added to the wheel torques."""


def no_disturbance(t: float) -> Vector:
    return np.zeros(2)


class Plant(Protocol):
    """What the closed loop needs from a plant."""

    params: Params

    def reset(self, x0: Vector) -> None:
        """Place the robot at paper state x0 (rolling without slip) at t = 0."""

    def sense(self) -> Vector:
        """The current paper state [x, θ, ψ, ẋ, θ̇, ψ̇], shape (6,)."""

    def position_xy(self) -> Vector:
        """World position of the axle midpoint on the floor [m], shape (2,)."""

    def advance(self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float) -> None:
        """Hold torque u over [t0, t0 + duration], adding disturbance(t) to it."""


class MujocoPlant:
    """The MJCF robot (models/twir.xml) in MuJoCo, built for parameter set `params`."""

    def __init__(
        self, params: Params, model: mujoco.MjModel | None = None, *, friction: float = DEFAULT_FRICTION
    ) -> None:
        self.params = params
        self.model = build_model(params, friction=friction) if model is None else model
        self.data = mujoco.MjData(self.model)
        self.sensor = StateSensor(self.model, params)
        self.rest_height = rest_height(self.model, params)
        self._ctrl_l = int(self.model.actuator(NAMES.left_wheel).id)
        self._ctrl_r = int(self.model.actuator(NAMES.right_wheel).id)
        self.diverged = False

    @property
    def timestep(self) -> float:
        """Physics timestep [s]."""
        return float(self.model.opt.timestep)

    def reset(self, x0: Vector) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:], self.data.qvel[:] = embed_state(self.model, self.params, x0, self.rest_height)
        mujoco.mj_forward(self.model, self.data)
        self.sensor.reset(float(x0[S.PSI]))
        self.diverged = False

    def sense(self) -> Vector:
        """Paper state; all NaN once MuJoCo reported an unstable (non-finite) acceleration."""
        if self.diverged:
            return np.full(NX, np.nan)
        return self.sensor.read(self.data)

    def position_xy(self) -> Vector:
        return self.sensor.axle_xy(self.data)

    def advance(self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float) -> None:
        n = max(1, round(duration / self.timestep))
        ctrl = self.data.ctrl
        for i in range(n):
            d = disturbance(t0 + i * self.timestep)
            ctrl[self._ctrl_l] = u[0] + d[0]
            ctrl[self._ctrl_r] = u[1] + d[1]
            mujoco.mj_step(self.model, self.data)
        # MuJoCo resets the state to qpos0 when an acceleration is non-finite and counts a warning.
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            self.diverged = True
        # Sensors are computed at the start of mj_step; refresh them for the state after the step.
        mujoco.mj_forward(self.model, self.data)


def rest_height(model: mujoco.MjModel, params: Params, iterations: int = 60) -> float:
    """Axle height [m] at which the soft wheel contacts carry the robot's weight (upright, at rest).

    MuJoCo's contacts are soft, so at rest the wheels sink slightly below the floor; starting
    there avoids a drop transient. Found by bisection on the vertical acceleration of the chassis.
    """
    data = mujoco.MjData(model)
    vz = int(model.joint(NAMES.root_joint).dofadr[0]) + 2
    lo, hi = params.r - 0.05 * params.r, params.r + 0.01 * params.r
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        data.qpos[:], data.qvel[:] = embed_state(model, params, np.zeros(NX), mid)
        mujoco.mj_forward(model, data)
        if data.qacc[vz] > 0:  # pushed up: too deep
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


class AnalyticPlant:
    """The paper's nonlinear model, eq. (5), integrated with fixed-step RK4."""

    def __init__(self, params: Params, substeps: int = 2) -> None:
        if substeps < 1:
            raise ValueError("substeps must be ≥ 1")
        self.params = params
        self.substeps = substeps
        self._x = np.zeros(NX)
        self._xy = np.zeros(2)

    def reset(self, x0: Vector) -> None:
        self._x = np.array(x0, dtype=float)
        psi = float(x0[S.PSI])
        self._xy = float(x0[S.X]) * np.array([math.cos(psi), math.sin(psi)])

    def sense(self) -> Vector:
        return self._x.copy()

    def position_xy(self) -> Vector:
        return self._xy.copy()

    def _rhs(self, t: float, y: Vector, u: Vector, disturbance: DisturbanceFn) -> Vector:
        x = y[:NX]
        dx = dynamics(x, u + disturbance(t), self.params)
        speed, psi = x[S.DX], x[S.PSI]
        return np.concatenate((dx, (speed * math.cos(psi), speed * math.sin(psi))))

    def advance(self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float) -> None:
        h = duration / self.substeps
        y = np.concatenate((self._x, self._xy))
        t = t0
        for _ in range(self.substeps):
            k1 = self._rhs(t, y, u, disturbance)
            k2 = self._rhs(t + h / 2, y + h / 2 * k1, u, disturbance)
            k3 = self._rhs(t + h / 2, y + h / 2 * k2, u, disturbance)
            k4 = self._rhs(t + h, y + h * k3, u, disturbance)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        self._x, self._xy = y[:NX], y[NX:]


PLANTS = ("mujoco", "analytic")


def make_plant(kind: str, params: Params, *, friction: float = DEFAULT_FRICTION) -> Plant:
    """A plant by name: "mujoco" or "analytic" (which has no contact, so ignores `friction`)."""
    if kind == "mujoco":
        return MujocoPlant(params, friction=friction)
    if kind == "analytic":
        return AnalyticPlant(params)
    raise ValueError(f"unknown plant {kind!r}; expected one of {', '.join(PLANTS)}")
