"""Contact recording and the contact figures (section 5), used by the open- and closed-loop sections.

ContactRecorder is a MujocoPlant that fills the plant's per-step and per-period hooks
(`_after_step`, `_after_period` in twir_mj/plants/mujoco_plant.py) with contact diagnostics; it steps
exactly as MujocoPlant. The functions below turn its log into the report's figures: a summary,
contact events (lift-off, saturated friction), odometry against the axle's true path, and the
predicted load transfer on a circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.mjcf import NAMES
from twir_mj.plants.mujoco_plant import MujocoPlant
from twir_mj.model.params import DEFAULT_FRICTION, Params
from twir_mj.model.state import S
from twir_mj.studies.validation.checks import LIFTOFF_FRACTION, SATURATION_FRACTION, Vector

__all__ = [
    "COLUMNS",
    "ContactRecorder",
    "ContactLog",
    "ContactSummary",
    "contact_summary",
    "ContactEvents",
    "contact_events",
    "Odometry",
    "odometry_vs_path",
    "LoadShare",
    "circle_load_share",
]

_WHEELS = (NAMES.left_wheel, NAMES.right_wheel)
"""The wheels in recording order: left (suffix _L), right (suffix _R)."""

COLUMNS: tuple[str, ...] = (
    "t", "ncon", "slip_L", "slip_R", "pen_L", "pen_R", "fn_L", "fn_R", "ft_L", "ft_R", "ratio_L", "ratio_R",
    "fnmin_L", "fnmin_R",
)
"""Columns of a recorder row: time [s], contacts, slip speed [m/s], penetration [m], normal and
tangential force [N], |F_t|/F_n, per wheel (L, R); maxima over the period, except the time and the
forces (at its end) and fnmin (the smallest normal force within the period, for lift-off)."""
_COL = {name: i for i, name in enumerate(COLUMNS)}
_AT_PERIOD_END = [_COL[c] for c in ("t", "fn_L", "fn_R", "ft_L", "ft_R")]
_MIN_OVER_PERIOD = [_COL[c] for c in ("fnmin_L", "fnmin_R")]


@dataclass(frozen=True)
class ContactLog:
    """ContactRecorder's diagnostics, one entry per control period (see COLUMNS for the units)."""

    t: Vector
    ncon: Vector
    slip_L: Vector
    slip_R: Vector
    pen_L: Vector
    pen_R: Vector
    fn_L: Vector
    fn_R: Vector
    ft_L: Vector
    ft_R: Vector
    ratio_L: Vector
    ratio_R: Vector
    fnmin_L: Vector
    fnmin_R: Vector

    @classmethod
    def from_rows(cls, rows: NDArray[np.float64]) -> ContactLog:
        """From an (N, len(COLUMNS)) array of recorder rows."""
        return cls(**{name: rows[:, i] for i, name in enumerate(COLUMNS)})

    @property
    def slip(self) -> Vector:
        """Larger slip speed of the two wheels [m/s]."""
        return np.maximum(self.slip_L, self.slip_R)

    @property
    def ratio(self) -> Vector:
        """Larger friction ratio |F_t|/F_n of the two wheels."""
        return np.maximum(self.ratio_L, self.ratio_R)

    @property
    def penetration(self) -> Vector:
        """Larger penetration of the two wheels [m]."""
        return np.maximum(self.pen_L, self.pen_R)


class ContactRecorder(MujocoPlant):
    """A MujocoPlant that records contact diagnostics at every physics step.

    It steps exactly as MujocoPlant (it only fills the plant's per-step and per-period hooks; the
    tests check the trajectories are identical); after each mj_step it reads the contacts the step
    was solved with. Per control period it keeps, per wheel: the largest tangential speed of the
    wheel's material point at the contact, the largest penetration, the normal force, the friction
    ratio |F_t|/F_n, and the number of active contacts (COLUMNS).
    """

    def __init__(
        self, params: Params, model: mujoco.MjModel | None = None, *, friction: float = DEFAULT_FRICTION
    ) -> None:
        super().__init__(params, model, friction=friction)
        self._wheel_geoms = {int(self.model.geom(NAMES.wheel_collision(w)).id): k for k, w in enumerate(_WHEELS)}
        self._wheel_bodies = [int(self.model.body(w).id) for w in _WHEELS]
        self._jacp = np.zeros((3, self.model.nv))
        self._force = np.zeros(6)
        self.rows: list[list[float]] = []
        self._period_samples: list[list[float]] = []

    def reset(self, x0: Vector) -> None:
        super().reset(x0)
        self.rows = []
        self._period_samples = []

    def _sample(self) -> list[float]:
        """One row of COLUMNS for the contacts of the step just taken."""
        m, d = self.model, self.data
        slip = [0.0, 0.0]
        pen = [0.0, 0.0]
        fn = [0.0, 0.0]
        ft = [0.0, 0.0]
        for i in range(d.ncon):
            c = d.contact[i]
            k = self._wheel_geoms.get(int(c.geom[0]), self._wheel_geoms.get(int(c.geom[1])))
            if k is None:
                continue
            # Contact frame: normal first, then the two tangential directions.
            mujoco.mj_contactForce(m, d, i, self._force)
            fn[k] += self._force[0]
            ft[k] += math.hypot(self._force[1], self._force[2])
            pen[k] = max(pen[k], -float(c.dist))
            mujoco.mj_jac(m, d, self._jacp, None, c.pos, self._wheel_bodies[k])
            v = self._jacp @ d.qvel
            n = c.frame[:3]
            slip[k] = max(slip[k], float(np.linalg.norm(v - (v @ n) * n)))
        ratio = [ft[k] / fn[k] if fn[k] > 1e-9 else 0.0 for k in range(len(_WHEELS))]
        return [float(d.time), float(d.ncon), *slip, *pen, *fn, *ft, *ratio, *fn]

    def _after_step(self) -> None:
        self._period_samples.append(self._sample())

    def _after_period(self) -> None:
        arr = np.array(self._period_samples)
        self._period_samples = []
        row = np.max(arr, axis=0)
        row[_AT_PERIOD_END] = arr[-1, _AT_PERIOD_END]
        row[_MIN_OVER_PERIOD] = np.min(arr[:, _MIN_OVER_PERIOD], axis=0)
        self.rows.append(row.tolist())

    def log(self) -> ContactLog:
        """The recorded diagnostics, one entry per control period."""
        arr = np.array(self.rows) if self.rows else np.zeros((0, len(COLUMNS)))
        return ContactLog.from_rows(arr)


# ---------------------------------------------------------------------------------------------
# Figures from a contact log
# ---------------------------------------------------------------------------------------------


def _rms(v: Vector) -> float:
    return float(np.sqrt(np.mean(v**2))) if v.size else math.nan


@dataclass(frozen=True)
class ContactSummary:
    """Extremes and means of a ContactLog (NaN for an empty log)."""

    max_slip_speed: float  # [m/s]
    rms_slip_speed: float  # [m/s]
    max_slip_speed_after_50ms: float  # [m/s]
    max_penetration: float  # [m]
    mean_penetration: float  # [m]
    ncon_min: int
    ncon_max: int
    left_share_min: float  # left wheel's share of the total normal force
    left_share_max: float
    left_share_mean: float
    max_friction_ratio: float  # |F_t|/F_n
    t_max_friction_ratio: float  # [s]
    max_friction_ratio_after_50ms: float


def contact_summary(log: ContactLog) -> ContactSummary:
    """ContactSummary of `log` ("after 50 ms": once the very first compensation is over)."""
    total = log.fn_L + log.fn_R
    share = np.where(total > 1e-9, log.fn_L / np.where(total > 1e-9, total, 1.0), 0.5)
    ratio, slip, pen = log.ratio, log.slip, log.penetration
    k_ratio = int(np.argmax(ratio)) if ratio.size else 0
    after = log.t > 0.05
    return ContactSummary(
        max_slip_speed=float(np.max(slip)) if slip.size else math.nan,
        rms_slip_speed=_rms(slip),
        max_slip_speed_after_50ms=float(np.max(slip[after])) if after.any() else math.nan,
        max_penetration=float(np.max(pen)) if pen.size else math.nan,
        mean_penetration=float(np.mean(pen)) if pen.size else math.nan,
        ncon_min=int(np.min(log.ncon)) if log.ncon.size else 0,
        ncon_max=int(np.max(log.ncon)) if log.ncon.size else 0,
        left_share_min=float(np.min(share)) if share.size else math.nan,
        left_share_max=float(np.max(share)) if share.size else math.nan,
        left_share_mean=float(np.mean(share)) if share.size else math.nan,
        max_friction_ratio=float(ratio[k_ratio]) if ratio.size else math.nan,
        t_max_friction_ratio=float(log.t[k_ratio]) if ratio.size else math.nan,
        max_friction_ratio_after_50ms=float(np.max(ratio[after])) if after.any() else math.nan,
    )


@dataclass(frozen=True)
class ContactEvents:
    """Periods in which the paper's rolling assumptions were broken (times [s]; None if none)."""

    liftoff_periods: int
    saturated_periods: int
    event_periods: int
    t_first_event: float | None
    t_last_event: float | None
    event_duration: float  # T_e [s], first event's start to last event's end


def contact_events(log: ContactLog, static_load: float, mu: float) -> tuple[ContactEvents, NDArray[np.bool_]]:
    """Periods in which a wheel lifts off or slides (the paper's rolling assumptions broken).

    Args:
        log: ContactRecorder.log().
        static_load: each wheel's normal force at rest [N].
        mu: the wheel–floor friction coefficient.

    Returns:
        The events, and the mask of the periods with an event (one entry per log entry).
    """
    lift = (log.fnmin_L < LIFTOFF_FRACTION * static_load) | (log.fnmin_R < LIFTOFF_FRACTION * static_load)
    sat = log.ratio >= SATURATION_FRACTION * mu
    event = lift | sat
    idx = np.nonzero(event)[0]
    dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 0.0
    events = ContactEvents(
        liftoff_periods=int(np.sum(lift)),
        saturated_periods=int(np.sum(sat)),
        event_periods=int(idx.size),
        t_first_event=float(log.t[idx[0]] - dt) if idx.size else None,
        t_last_event=float(log.t[idx[-1]]) if idx.size else None,
        event_duration=float(log.t[idx[-1]] - log.t[idx[0]] + dt) if idx.size else 0.0,
    )
    return events, event


@dataclass(frozen=True)
class Odometry:
    """Odometry x − x0 against the axle's true path along the heading."""

    t: Vector  # [s]
    path: Vector  # signed path length [m]
    odometry: Vector  # x − x0 [m]
    error: Vector  # odometry − path [m]
    max_abs_error: float  # [m]
    final_error: float  # [m]
    path_length: float  # unsigned length travelled [m]
    rel_error: float  # |final_error| / path_length (0 below 5 cm of travel)


def odometry_vs_path(t: Vector, x: Vector, pos_xy: Vector) -> Odometry:
    """Odometry x − x0 against the signed length of the axle's true path along the heading.

    The path is Σ Δp·(cos ψ, sin ψ) with ψ at the middle of each period, from the axle site's
    world position [m]; rolling without slip makes them equal.
    """
    dp = np.diff(pos_xy, axis=0)
    psi_mid = 0.5 * (x[1:, S.PSI] + x[:-1, S.PSI])
    ds = dp[:, 0] * np.cos(psi_mid) + dp[:, 1] * np.sin(psi_mid)
    path = np.concatenate(([0.0], np.cumsum(ds)))
    odo = x[:, S.X] - x[0, S.X]
    err = odo - path
    travelled = float(np.sum(np.abs(ds)))
    return Odometry(
        t=t,
        path=path,
        odometry=odo,
        error=err,
        max_abs_error=float(np.max(np.abs(err))),
        final_error=float(err[-1]),
        path_length=travelled,
        rel_error=float(abs(err[-1]) / travelled) if travelled > 0.05 else 0.0,
    )


@dataclass(frozen=True)
class LoadShare:
    """Steady load transfer in a turn."""

    share_left: float  # inner (left) wheel's share of the normal force
    centrifugal_moment: float  # M_tot a h [N·m]
    gyroscopic_moment: float  # 2 J (v/r) ψ̇ [N·m]


def circle_load_share(p: Params, speed: float, yaw_rate: float) -> LoadShare:
    """Inner (left, for ψ̇ > 0) wheel's share of the normal force in a steady turn.

    Moments about the combined CoM: the floor's centripetal friction M_tot a at the CoM height h
    and the wheels' gyroscopic torque 2 J (v/r) ψ̇ (both about the forward axis, both unloading
    the inner wheel) are balanced by the normal-force difference over the track d. The planar
    paper model has neither (both wheels always carry half). speed [m/s], yaw_rate [rad/s].
    """
    m_tot = p.M + 2 * p.m
    h = (p.M * (p.r + p.l) + 2 * p.m * p.r) / m_tot
    a = speed * yaw_rate
    centrifugal = m_tot * a * h
    gyroscopic = 2 * p.J * (speed / p.r) * yaw_rate
    weight = m_tot * p.g
    return LoadShare(
        share_left=0.5 - (centrifugal + gyroscopic) / (p.d * weight),
        centrifugal_moment=centrifugal,
        gyroscopic_moment=gyroscopic,
    )
