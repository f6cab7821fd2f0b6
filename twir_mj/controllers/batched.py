"""The scenario's controller for n robots at once, on (n, …) arrays.

`batch_controller(spec, Ts, n)` builds the controller of `spec` (`build_controller`, on the
nominal model) and, for the paper's laws — state feedback (31) and tracking (33/39), each with or
without the compound observer (§3.2): kinds lqr, lqr_dob, tracking, tracking_dob — runs the single
controllers' own C kernel (`controllers.blas.kernel`) on all robots' rows in one call per part, so
robot i's torques are bit for bit those of its own controller object. Other kinds
(hinf_relin, pd_cascade, pd_cascade_dob) keep one controller object per robot behind the same
interface.

Interface (robots selected by an index array `rows`, or by `ix`: a slice or an index array):
    reset(rows, x0)              forget the past of robots `rows` (x0: (m, 6) first sensed states)
    step(ix, t, x, x_ref, dx_ref) -> u (m, 2)   the torques at t_k (t: (m,) times)
    note_applied(ix, u_applied)  the torques the motors hold over the coming period
    d_hat                        (n, 2) the current estimates (zeros without an observer)
"""

from __future__ import annotations

from typing import Any, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from twir_mj.controllers import paper as control
from twir_mj.controllers.blas import kernel as _kernel  # the single controllers' C kernel (kernels/_linear.c)
from twir_mj.controllers.registry import build_controller
from twir_mj.model.params import PAPER, Params
from twir_mj.model.state import NU, NX

__all__ = ["batch_controller", "BatchLinearController", "PerRobotControllers"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]
Index = Union[slice, Rows]


class BatchLinearController:
    """The paper's laws with or without the compound observer, for n robots (module docstring)."""

    def __init__(self, prototype: Any, n: int) -> None:
        law = prototype.law
        self.name = prototype.name
        self.n = n
        self._neg_K = -law.K  # `-K @ e` in control.py is (−K) @ e
        self._tracking = isinstance(law, control.TrackingLaw)
        if self._tracking:
            self._A, self._pinv_b = law.A, law._pinv_b
        obs = prototype.observer
        self._observer = obs is not None
        if self._observer:
            self._Ad, self._Bd, self._pinv = obs.Ad, obs.Bd, obs._pinv
        self.d_hat = np.zeros((n, NU))
        self._u = np.zeros((n, NU))
        self._x_prev = np.zeros((n, NX))
        self._first = np.ones(n, dtype=bool)

    @staticmethod
    def supports(prototype: Any) -> bool:
        """True for the controllers this class reproduces exactly."""
        law, obs = getattr(prototype, "law", None), getattr(prototype, "observer", None)
        if type(law) not in (control.StateFeedbackLaw, control.TrackingLaw):
            return False
        if type(prototype) is control.WithoutObserver:
            return obs is None
        return type(prototype) is control.WithObserver and type(obs) is control.CompoundDisturbanceObserver

    def reset(self, rows: Rows, x0: Array) -> None:
        self.d_hat[rows] = 0.0
        self._u[rows] = 0.0
        self._x_prev[rows] = x0
        self._first[rows] = True

    def step(self, ix: Index, t: Array, x: Array, x_ref: Array, dx_ref: Array) -> Array:
        """The torques (m, 2) of robots `ix` at t_k: the single controller's C kernel on their rows
        (`blas.kernel`: each row as one robot's, np.dot's bits)."""
        x, x_ref, dx_ref = (np.ascontiguousarray(a, dtype=np.float64) for a in (x, x_ref, dx_ref))
        u = np.empty((len(x), NU))
        if self._tracking:
            _kernel.tracking(self._neg_K, self._pinv_b, self._A, x, x_ref, dx_ref, u)
        else:
            _kernel.feedback(self._neg_K, x, x_ref, u)
        if not self._observer:
            return u
        first = self._first[ix]
        if not first.all():  # the robots past t_0: the observer's update (eq. 16, 24)
            update = ix if not first.any() else np.arange(self.n)[ix][~first]
            xs = x if not first.any() else np.ascontiguousarray(x[~first])
            x_prev = np.ascontiguousarray(self._x_prev[update])
            d_hat = np.empty((len(xs), NU))
            _kernel.observe(self._Ad, self._Bd, self._pinv, x_prev, np.ascontiguousarray(self._u[update]), xs, d_hat)
            self.d_hat[update] = d_hat
            self._x_prev[update] = xs
        self._first[ix] = False
        u = u - self.d_hat[ix]
        self._u[ix] = u
        return u

    def note_applied(self, ix: Index, u_applied: Array) -> None:
        if self._observer:
            self._u[ix] = u_applied


class PerRobotControllers:
    """One controller object per robot, behind the batch interface (any controller kind)."""

    def __init__(self, spec: Any, Ts: float, n: int, first: Any | None = None, nominal: Params = PAPER) -> None:
        self.controllers = [
            first if (i == 0 and first is not None) else build_controller(spec, Ts, nominal) for i in range(n)
        ]
        self.name = self.controllers[0].name
        self.n = n
        self.d_hat = np.zeros((n, NU))

    @classmethod
    def of(cls, controllers: Sequence[control.Controller]) -> "PerRobotControllers":
        """Existing controller objects (robot i: controllers[i]) behind the batch interface."""
        self = cls.__new__(cls)
        self.controllers = list(controllers)
        self.name = self.controllers[0].name
        self.n = len(self.controllers)
        self.d_hat = np.zeros((self.n, NU))
        return self

    def reset(self, rows: Rows, x0: Array) -> None:
        for j, i in enumerate(rows):
            self.controllers[i].reset(x0[j])
            self.d_hat[i] = self.controllers[i].d_hat

    def step(self, ix: Index, t: Array, x: Array, x_ref: Array, dx_ref: Array) -> Array:
        rows = np.arange(self.n)[ix]
        u = np.empty((len(rows), NU))
        for j, i in enumerate(rows):  # fresh arrays, as `simulate` hands its controller
            c = self.controllers[i]
            u[j] = c.step(float(t[j]), x[j].copy(), control.RefSample(x_ref[j].copy(), dx_ref[j].copy()))
            self.d_hat[i] = c.d_hat
        return u

    def note_applied(self, ix: Index, u_applied: Array) -> None:
        for j, i in enumerate(np.arange(self.n)[ix]):
            self.controllers[i].note_applied(u_applied[j].copy())


def batch_controller(
    spec: Any, Ts: float, n: int, nominal: Params = PAPER
) -> BatchLinearController | PerRobotControllers:
    """The controller of `spec` (a scenario's `controller`) for n robots, designed on the robot's
    nominal parameters `nominal` (see the module docstring)."""
    prototype = build_controller(spec, Ts, nominal)
    if BatchLinearController.supports(prototype):
        return BatchLinearController(prototype, n)
    return PerRobotControllers(spec, Ts, n, first=prototype, nominal=nominal)
