"""The paper's analytic plant: the nonlinear model of eq. (5) integrated with fixed-step RK4.

Input torques d(t) and pushes are evaluated at every RK4 stage, on the half-open interval of each
step (the last stage takes the value just before the step's end); the heading-frame kinematics give
the floor path (x_w, y_w). Conditions, as far as the contact-free model can express them:
- push(t): its component along the heading F_h enters as the generalized forces
  (Q_x, Q_θ) = (F_h, F_h l cos θ) (virtual work on the CoM at x + l sin θ); the lateral component
  would only roll the robot, which the model excludes.
- set_slope(angle, direction): g → g cos α in eq. (5), plus the along-floor gravity
  a_t = −g sin α cos(ψ − direction) as (Q_x, Q_θ) = ((M + 2m) a_t, M l a_t cos θ).
- set_friction: not representable (the model rolls without slip): ConditionError.
- add_payload(mass, height): the body becomes plant_api.payload_params'.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from twir_mj.signals import disturbances
from twir_mj.signals.disturbances import no_disturbance, pair_sampler
from twir_mj.model.equations import coefficients
from twir_mj.model.params import Params
from twir_mj.plants.api import ConditionError, DisturbanceFn, PushFn, payload_params
from twir_mj.model.state import NX, S
from twir_mj.kernels import _rk4  # type: ignore[attr-defined]  # the C kernel of the period (kernels/_rk4.c)

__all__ = ["AnalyticPlant"]

Vector = NDArray[np.float64]

_KERNEL_ERRORS = {1: "math domain error", 2: "float division by zero"}
"""What Python's math and float division said where `_rk4.advance` stopped (its codes)."""
_NUMPY_FREE = (disturbances.Sinusoid, disturbances.Constant, disturbances.Step, disturbances.Ramp)


def _samples_without_numpy(d: object) -> bool:
    """Whether `pair_sampler(d)` runs on Python floats alone (no numpy overflow flags to silence)."""
    if type(d) is disturbances.Sum and isinstance(d.parts, tuple):
        return all(_samples_without_numpy(part) for part in d.parts)
    return type(d) in _NUMPY_FREE


STAGES = 3
"""Distinct input times per RK4 step: its start (k1), its midpoint (k2, k3), just before its end (k4)."""


def stage_times(t0: Vector, duration: float, substeps: int) -> Vector:
    """The input times of `AnalyticPlant.advance` over [t0, t0 + duration] for each t0 (m,):
    (m, substeps, STAGES) [s] — t = t0 + j h, t + h/2, t0 + (j + 1) h − 10⁻⁹ h, h = duration/substeps.
    Inputs act on the half-open [t, t + h), as MuJoCo samples them at the start of each physics
    step: the last stage takes their value just before the step's end (by 10⁻⁹ h, far above the
    rounding of t0 + (j + 1) h, far below any input's time scale), so a step switching at a control
    instant acts from that instant."""
    h = duration / substeps
    out = np.empty((len(t0), substeps, STAGES))
    for j in range(substeps):
        t = t0 + j * h
        out[:, j, 0] = t
        out[:, j, 1] = t + h / 2
        out[:, j, 2] = t0 + (j + 1) * h - 1e-9 * h
    return out


def kernel_constants(p: Params, slope: tuple[float, float] = (0.0, 0.0)) -> tuple[Vector, Vector]:
    """What `_rk4` reads of a robot with parameters p on a floor inclined by slope = (angle, uphill
    heading) [rad]: k (15,), eq. (5)'s coefficients with g → g cos α and the products of parameters
    alone that it forms (a·c of det, 2·k_i of the Coriolis term); k_push (9,), the push / slope
    mass-matrix groups (−g sin α, the uphill heading, M + 2m, M, l, Ml, a, c, a·c) of the generalized
    forces. The one source of both for the single plant and the batch (`analytic_batch`)."""
    angle, direction = slope
    k = coefficients(p.changed(g=p.g * math.cos(angle)))
    a = p.M + 2 * p.m + 2 * p.J / p.r**2
    c = p.M * p.l**2 + p.I2
    return (np.array([k.r, k.two_C, k.Ml, k.Mgl, k.k_i, k.k_yaw, k.a, k.c_, k.i_psi0, k.d, k.two_r, k.C_d2,
                      k.two_r2, k.a * k.c_, 2 * k.k_i]),
            np.array([-p.g * math.sin(angle), direction, p.M + 2 * p.m, p.M, p.l, p.M * p.l, a, c, a * c]))


class AnalyticPlant:
    """The paper's nonlinear model, eq. (5), integrated with fixed-step RK4."""

    def __init__(self, params: Params, substeps: int = 2) -> None:
        if substeps < 1:
            raise ValueError("substeps must be ≥ 1")
        self.params = params
        self._params0 = params
        self.substeps = substeps
        self._y = np.zeros(NX + 2)  # [paper state (6), x_w, y_w]: what the C kernel integrates in place
        self._slope = (0.0, 0.0)  # (angle, uphill direction) [rad]
        self._d_src: object = None  # the disturbance whose sampler _d_pair is
        self._d_pair: Callable[[float], tuple[float, float]] = no_disturbance
        self._d_numpy = False
        self._refresh_constants()
        self.failure_reason = ""

    can_slip = False
    """The model rolls without slip."""
    measures_contact = False
    """A contact-free model: no contact forces to measure."""
    has_imu = False
    """No sensor model: the state itself is what it reports."""
    steps_physics = False
    """RK4 of the model itself: d(t) sampled at the stages (no physics-step tables)."""
    stage_inputs = True
    """`advance(..., inputs=)` takes d(t) and the push at the RK4 stage times as tables
    (`sim.tables.BlockTables`, analytic layout, one period as nested Python lists)."""

    def contact_forces(self) -> Vector:
        raise ConditionError("the analytic plant has no contacts: contact forces need --plant mujoco")

    def enable_imu(self) -> None:
        raise ConditionError("the analytic plant has no IMU: sensor.model imu needs --plant mujoco")

    def imu_reading(self) -> tuple[Vector, Vector, Vector]:
        raise ConditionError("the analytic plant has no IMU: sensor.model imu needs --plant mujoco")

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""
        self._slope = (float(angle), float(direction))
        self._refresh_constants()

    def _refresh_constants(self) -> None:
        """The kernel's constants of the parameters and the slope (`kernel_constants`)."""
        self._k, self._k_push = kernel_constants(self.params, self._slope)

    def set_friction(self, mu: float) -> None:
        raise ConditionError("the analytic plant rolls without slip: a friction change needs --plant mujoco")

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload to the body from now on (see the module docstring)."""
        self.params = payload_params(self.params, mass, height)
        self.set_slope(*self._slope)

    def reset(self, x0: Vector) -> None:
        """Place the robot at x0 on the plant as built (level floor, no payload)."""
        self.params = self._params0
        self.set_slope(0.0, 0.0)
        self.failure_reason = ""
        x = np.array(x0, dtype=float)
        psi = float(x0[S.PSI])
        xy = float(x0[S.X]) * np.array([math.cos(psi), math.sin(psi)])
        self._y = np.concatenate([x, xy])

    def __getstate__(self) -> dict[str, object]:
        """For pickle and deepcopy: everything but the cached d(t) sampler (a closure of
        `disturbances.pair_sampler`), rebuilt from its disturbance on the next advance()."""
        state = self.__dict__.copy()
        state["_d_src"], state["_d_pair"] = None, no_disturbance
        return state

    def sense(self) -> Vector:
        return self._y[:NX].copy()

    def position_xy(self) -> Vector:
        return self._y[NX:].copy()

    def _sampler(self, disturbance: DisturbanceFn) -> tuple[Callable[[float], tuple[float, float]], bool]:
        """(t → (d_L, d_R) as floats, whether it goes through numpy), built once per disturbance object."""
        if disturbance is not self._d_src:
            self._d_pair = pair_sampler(disturbance)
            self._d_numpy = not _samples_without_numpy(disturbance)
            self._d_src = disturbance
        return self._d_pair, self._d_numpy

    def advance(
        self,
        u: Vector,
        disturbance: DisturbanceFn,
        t0: float,
        duration: float,
        push: PushFn | None = None,
        inputs: tuple[list[list[list[float]]], list[list[list[float]]] | None] | None = None,
    ) -> None:
        """Classical RK4 over [t0, t0 + duration] in `substeps` steps, in C (`_rk4.advance`).

        The stage states are formed only for the components the right-hand side reads (θ, ψ, ẋ,
        θ̇, ψ̇), d(t) (and the push) is sampled once per distinct stage time (k2 and k3 share
        t + h/2, `stage_times`), and eq. (5)'s `model.accelerations` is written out in the kernel
        in the same floating-point operations and order, so the same bits as calling it.

        inputs: None (d(t) and the push called at the stage times), or (d, push) of this period
        at the stage times of `stage_times`, (substeps, 3, 2) arrays or nested
        lists (push None where there is none): the values the calls give, bit for bit."""
        if self.failure_reason:
            return
        extra = push is not None or self._slope[0] != 0.0
        n = self.substeps
        d_rows: object = None if inputs is None else inputs[0]
        p_rows: object = None if inputs is None or not extra else inputs[1]
        if d_rows is None or (p_rows is None and extra and push is not None):
            # d(t) (and the push) at the stage times, as the tables hold them
            d_at, uses_numpy = self._sampler(disturbance)
            # a sampler through numpy, a push: an overflow there is the state's to report, not numpy's
            with np.errstate(all="ignore") if uses_numpy or extra else contextlib.nullcontext():
                times = stage_times(np.array([t0]), duration, n)[0].tolist()  # (t, t + h/2, t + h − ε) per step
                if d_rows is None:
                    d_rows = [[d_at(t), d_at(t_mid), d_at(t_end)] for t, t_mid, t_end in times]
                if p_rows is None and extra and push is not None:
                    p_rows = [[push(t), push(t_mid), push(t_end)] for t, t_mid, t_end in times]
        if type(d_rows) is not np.ndarray or not d_rows.flags.c_contiguous:  # type: ignore[attr-defined]
            d_rows = np.ascontiguousarray(d_rows, dtype=np.float64).reshape(n, STAGES, 2)
        if p_rows is not None and (type(p_rows) is not np.ndarray or not p_rows.flags.c_contiguous):  # type: ignore[attr-defined]
            p_rows = np.ascontiguousarray(p_rows, dtype=np.float64).reshape(n, STAGES, 2)
        u_l, u_r = u.tolist() if type(u) is np.ndarray and u.shape == (2,) else (float(u[0]), float(u[1]))
        failed = _rk4.advance(self._y, self._k, self._k_push, u_l, u_r, d_rows, p_rows, extra, t0, duration)
        if failed is not None:  # Python's math.sin / cos of ±inf, or a division by zero: a state it cannot take
            what, t = failed
            self.failure_reason = f"analytic model: state out of range at t = {t:.4f} s ({_KERNEL_ERRORS[what]})"
            return
        y = self._y.tolist()
        if not math.isfinite(sum(y)) and not all(map(math.isfinite, y)):  # the sum is finite when all are
            self.failure_reason = f"analytic model: state not finite at t = {t0 + duration:.4f} s"
