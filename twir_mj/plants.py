"""The two plants the closed loop can drive: MuJoCo (default) and the paper's analytic ODE.

Both take, over one control period, a held torque command u [N·m] plus an input disturbance
d(t) [N·m] that the controller does not see, and report the paper state afterwards.
- MujocoPlant evaluates d(t) at the start of every physics step (timestep in models/twir.xml).
- AnalyticPlant integrates eq. (5) with classical RK4 at `substeps` steps per period, evaluating
  d(t) at each RK4 stage; the heading-frame kinematics give the floor path (x_w, y_w).

Conditions (issue 5), the same on both plants where the analytic model can express them:
- push(t): a horizontal world-frame force (F_x, F_y) [N] on the body's centre of mass, sampled
  like d(t). MuJoCo: data.xfrc_applied on the chassis. Analytic: its component along the heading
  F_h enters as the generalized forces (Q_x, Q_θ) = (F_h, F_h l cos θ) (virtual work on the CoM at
  x + l sin θ); the lateral component would only roll the robot, which the model excludes.
- set_slope(angle, direction): an inclined floor, uphill towards world heading `direction`.
  MuJoCo: gravity tilted by `angle` (the floor stays the world's xy plane, so θ is measured from
  the floor normal). Analytic: g → g cos α in eq. (5), plus the along-floor gravity
  a_t = −g sin α cos(ψ − direction) as (Q_x, Q_θ) = ((M + 2m) a_t, M l a_t cos θ).
- set_friction(mu): wheel–floor friction (MuJoCo only; the analytic plant never slips).
- add_payload(mass, height): a mass fixed to the body at `height` above the axle; the body becomes
  the paper's body of mass M + m_p with CoM at (M l + m_p h)/(M + m_p) and the paper's derived
  inertias (I1 = I3 = M d²/2, I2 = M l²/2 of the new M, l) on both plants.
"""

from __future__ import annotations

import logging
import math
from typing import Callable, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.mjcf import DEFAULT_FRICTION, NAMES, build_model
from dataclasses import replace

from twir_mj.model import dynamics
from twir_mj.params import Params
from twir_mj.sensing import StateSensor, embed_state
from twir_mj.state import NX, S

__all__ = [
    "Plant",
    "MujocoPlant",
    "AnalyticPlant",
    "DisturbanceFn",
    "PushFn",
    "make_plant",
    "PLANTS",
    "payload_params",
    "ConditionError",
]

Vector = NDArray[np.float64]
DisturbanceFn = Callable[[float], Vector]
"""Input disturbance at time t [s] → [d_L, d_R] [N·m], added to the wheel torques."""


PushFn = Callable[[float], Vector]
"""Horizontal force on the body at time t [s] → world (F_x, F_y) [N], at the body's CoM."""


class ConditionError(ValueError):
    """A condition (friction change, …) this plant cannot represent; says which plant can."""


def no_disturbance(t: float) -> Vector:
    return np.zeros(2)


def payload_params(p: Params, mass: float, height: float) -> Params:
    """The body with a payload of `mass` [kg] at `height` [m] above the axle (see module docstring)."""
    M = p.M + mass
    return replace(p, M=M, l=(p.M * p.l + mass * height) / M)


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


_log = logging.getLogger("twir_mj.mujoco")
_last_mujoco_warning: list[str] = [""]


def _on_mujoco_warning(message: str) -> None:
    """MuJoCo's warnings go to the `twir_mj.mujoco` logger instead of stderr and MUJOCO_LOG.TXT;
    a diverged run reports the last one as its reason."""
    _last_mujoco_warning[0] = message.strip()
    _log.info("%s", message.strip())


mujoco.set_mju_user_warning(_on_mujoco_warning)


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
        self._chassis = int(self.model.body(NAMES.chassis).id)
        self.diverged = False
        self.failure_reason = ""

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""
        g = self.params.g
        self.model.opt.gravity[:] = (
            -g * math.sin(angle) * math.cos(direction),
            -g * math.sin(angle) * math.sin(direction),
            -g * math.cos(angle),
        )

    def set_friction(self, mu: float) -> None:
        """Wheel–floor sliding friction coefficient, from now on (MuJoCo takes the larger of the pair)."""
        for name in (NAMES.wheel_collision(NAMES.left_wheel), NAMES.wheel_collision(NAMES.right_wheel), NAMES.floor):
            self.model.geom_friction[self.model.geom(name).id, 0] = mu

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload to the body from now on (see the module docstring)."""
        p = payload_params(self.params, mass, height)
        b = self._chassis
        self.model.body_mass[b] = p.M
        self.model.body_ipos[b] = (0.0, 0.0, p.l)
        self.model.body_inertia[b] = (p.I1, p.I2, p.I3)
        self.params = p
        mujoco.mj_forward(self.model, self.data)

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
        self.failure_reason = ""

    def sense(self) -> Vector:
        """Paper state; all NaN once MuJoCo reported an unstable (non-finite) acceleration."""
        if self.diverged:
            return np.full(NX, np.nan)
        return self.sensor.read(self.data)

    def position_xy(self) -> Vector:
        return self.sensor.axle_xy(self.data)

    def advance(
        self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float, push: PushFn | None = None
    ) -> None:
        n = max(1, round(duration / self.timestep))
        ctrl = self.data.ctrl
        xfrc = self.data.xfrc_applied[self._chassis]
        for i in range(n):
            ti = t0 + i * self.timestep
            d = disturbance(ti)
            ctrl[self._ctrl_l] = u[0] + d[0]
            ctrl[self._ctrl_r] = u[1] + d[1]
            if push is not None:
                xfrc[:2] = push(ti)
            mujoco.mj_step(self.model, self.data)
            self._after_step()
        if push is not None:
            xfrc[:] = 0.0
        # MuJoCo resets the state to qpos0 when an acceleration is non-finite and counts a warning.
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0 and not self.diverged:
            self.diverged = True
            self.failure_reason = f"MuJoCo: {_last_mujoco_warning[0]}"
        # Sensors are computed at the start of mj_step; refresh them for the state after the step.
        mujoco.mj_forward(self.model, self.data)
        self._after_period()

    def _after_step(self) -> None:
        """Hook called after every physics step, with data as that step left it (none here)."""

    def _after_period(self) -> None:
        """Hook called at the end of every advance(), after the sensors are refreshed (none here)."""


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
        self._slope = (0.0, 0.0)  # (angle, uphill direction) [rad]
        self._p_eff = params  # params with g → g cos(slope)

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""
        self._slope = (float(angle), float(direction))
        self._p_eff = replace(self.params, g=self.params.g * math.cos(angle))

    def set_friction(self, mu: float) -> None:
        raise ConditionError("the analytic plant rolls without slip: a friction change needs --plant mujoco")

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload to the body from now on (see the module docstring)."""
        self.params = payload_params(self.params, mass, height)
        self.set_slope(*self._slope)

    def _generalized_accel(self, x: Vector, f_heading: float) -> tuple[float, float]:
        """(ẍ, θ̈) [m/s², rad/s²] of the extra generalized forces of a push / slope (mass matrix of eq. 5)."""
        p = self.params
        th = x[S.THETA]
        a_t = -p.g * math.sin(self._slope[0]) * math.cos(x[S.PSI] - self._slope[1])  # along-floor gravity
        q_x = f_heading + (p.M + 2 * p.m) * a_t
        q_th = (f_heading + p.M * a_t) * p.l * math.cos(th)
        a = p.M + 2 * p.m + 2 * p.J / p.r**2
        b = p.M * p.l * math.cos(th)
        c = p.M * p.l**2 + p.I2
        det = a * c - b * b
        return (c * q_x - b * q_th) / det, (a * q_th - b * q_x) / det

    def reset(self, x0: Vector) -> None:
        self._x = np.array(x0, dtype=float)
        psi = float(x0[S.PSI])
        self._xy = float(x0[S.X]) * np.array([math.cos(psi), math.sin(psi)])

    def sense(self) -> Vector:
        return self._x.copy()

    def position_xy(self) -> Vector:
        return self._xy.copy()

    def _rhs(self, t: float, y: Vector, u: Vector, disturbance: DisturbanceFn, push: PushFn | None = None) -> Vector:
        x = y[:NX]
        dx = dynamics(x, u + disturbance(t), self._p_eff)
        speed, psi = x[S.DX], x[S.PSI]
        if push is not None or self._slope[0] != 0.0:
            f = push(t) if push is not None else np.zeros(2)
            ddx, ddth = self._generalized_accel(x, float(f[0] * math.cos(psi) + f[1] * math.sin(psi)))
            dx[S.DX] += ddx
            dx[S.DTHETA] += ddth
        return np.concatenate((dx, (speed * math.cos(psi), speed * math.sin(psi))))

    def advance(
        self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float, push: PushFn | None = None
    ) -> None:
        h = duration / self.substeps
        y = np.concatenate((self._x, self._xy))
        t = t0
        for _ in range(self.substeps):
            k1 = self._rhs(t, y, u, disturbance, push)
            k2 = self._rhs(t + h / 2, y + h / 2 * k1, u, disturbance, push)
            k3 = self._rhs(t + h / 2, y + h / 2 * k2, u, disturbance, push)
            k4 = self._rhs(t + h, y + h * k3, u, disturbance, push)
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
