"""Sections 4–5: every paper case on both plants, and the contact figures of the MuJoCo runs.

Each scenarios/paper_case*.yaml runs through twir_mj.sim.loop.simulate on the MuJoCo robot (a
ContactRecorder) and on the analytic plant: max and RMS differences of x, θ, ψ and of the
observer's estimate d̂, then the contact checks (slip, odometry, contact events, friction ratio,
load share on the circle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from twir_mj.plants.mjcf import NAMES
from twir_mj.model.equations import linear_ab
from twir_mj.resources import scenarios_dir
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.loop import SimResult, simulate
from twir_mj.sim.robot import scenario_model, true_params
from twir_mj.model.state import S, U
from twir_mj.studies.validation.checks import (
    CAUSES,
    CLOSED_LOOP_DHAT_TOL,
    CLOSED_LOOP_PSI_TOL,
    CLOSED_LOOP_THETA_TOL,
    CLOSED_LOOP_X_TOL,
    CONTACT_EVENT_WINDOW,
    NORMAL_SHARE_SETTLE,
    NORMAL_SHARE_TOL,
    ODOMETRY_REL_TOL,
    SATURATION_FRACTION,
    SLIP_SPEED_TOL,
    ByPlant,
    Check,
    Vector,
)
from twir_mj.studies.validation.contacts import (
    ContactEvents,
    ContactLog,
    ContactRecorder,
    ContactSummary,
    Odometry,
    circle_load_share,
    contact_events,
    contact_summary,
    odometry_vs_path,
)

__all__ = [
    "paper_cases",
    "DiffStats",
    "Differences",
    "ToleranceWidening",
    "CircleShare",
    "ClosedLoopContact",
    "ClosedLoopRun",
    "closed_loop",
]


def paper_cases(directory: Path | None = None) -> list[Path]:
    """The scenario files of the paper's cases (scenarios/paper_case*.yaml), sorted."""
    directory = scenarios_dir() if directory is None else directory
    return sorted(directory.glob("paper_case*.yaml"))


@dataclass(frozen=True)
class DiffStats:
    """max and RMS of |MuJoCo − analytic| over the run (units of the quantity)."""

    max: float
    rms: float


def _stats(diff: Vector) -> DiffStats:
    rms = float(np.sqrt(np.mean(diff**2))) if diff.size else math.nan
    return DiffStats(max=float(np.max(np.abs(diff))), rms=rms)


@dataclass(frozen=True)
class Differences:
    """The plants' differences: x [m], θ [rad], ψ [rad], the observer's d̂ [N·m] (both wheels)."""

    x: DiffStats
    theta: DiffStats
    psi: DiffStats
    d_hat: DiffStats


@dataclass(frozen=True)
class ToleranceWidening:
    """What a contact event of duration T_e adds to the nominal bounds: θ [rad], x [m], d̂ [N·m]."""

    theta: float  # ½ |b5| max|u| T_e²
    x: float  # ½ |b4| max|u| T_e² + slide distance
    d_hat: float  # max|u|


@dataclass(frozen=True)
class CircleShare:
    """Case 4 (circle): the left (inner) wheel's normal-force share, measured and predicted."""

    left_share_after_settle: float  # mean from NORMAL_SHARE_SETTLE on
    left_share_predicted: float  # circle_load_share
    gyroscopic_share_part: float  # the wheels' gyroscopic torque's part of the transfer


@dataclass(frozen=True)
class ClosedLoopContact:
    """Contact figures of one MuJoCo closed-loop run."""

    summary: ContactSummary
    events: ContactEvents
    tolerance_widening: ToleranceWidening
    odometry_max_abs_error: float  # [m]
    odometry_final_error: float  # [m]
    odometry_rel_error: float  # of the path length
    path_length: float  # [m]
    max_friction_ratio_after_window: float  # |F_t|/F_n after CONTACT_EVENT_WINDOW
    circle: CircleShare | None = None  # only for a circle reference


@dataclass(frozen=True)
class ClosedLoopRun:
    """One scenario on both plants: outcome, differences, contact figures, Checks and the runs."""

    scenario: str  # its name
    perturbation: str | dict[str, float]  # its name, or its mapping of Δ (PlantSpec.perturbation_record)
    status: ByPlant[str]
    t_end: ByPlant[float]  # [s]
    wall_time: ByPlant[float]  # [s]
    diffs: Differences
    contact: ClosedLoopContact
    checks: tuple[Check, ...]
    result_mujoco: SimResult
    result_analytic: SimResult
    contact_log: ContactLog
    odometry: Odometry


def closed_loop(
    scenario: Scenario,
    *,
    model: mujoco.MjModel | None = None,
    analytic: SimResult | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ClosedLoopRun:
    """One scenario on both plants through twir_mj.sim.loop.simulate, with contact diagnostics.

    Args:
        scenario: the scenario to run.
        model: the MuJoCo model to use (default: the scenario's robot with its true parameters,
            `sim.robot.scenario_model`: build_model's, or the user's MJCF).
        analytic: an already computed SimResult of the analytic plant, to reuse.
        progress: passed to simulate for the MuJoCo run.
    """
    p = true_params(scenario)
    if model is None:
        model = scenario_model(scenario, p)
    plant = ContactRecorder(p, model)
    res_mj = simulate(scenario, plant, progress=progress)
    res_an = simulate(scenario, "analytic") if analytic is None else analytic
    n = min(len(res_mj.t), len(res_an.t))
    dx = res_mj.x[:n] - res_an.x[:n]
    diffs = Differences(
        x=_stats(dx[:, S.X]),
        theta=_stats(dx[:, S.THETA]),
        psi=_stats(dx[:, S.PSI]),
        d_hat=_stats(res_mj.d_hat[:n] - res_an.d_hat[:n]),
    )
    circle = scenario.reference.kind == "circle"
    cause = CAUSES["closed_loop_circle"] if circle else CAUSES["closed_loop"]
    name = scenario.name
    clog = plant.log()
    mu = float(model.geom_friction[model.geom(NAMES.wheel_collision(NAMES.left_wheel)).id][0])
    ev, mask = contact_events(clog, (p.M + 2 * p.m) * p.g / 2, mu)
    # Tolerances widened by a contact event of duration T_e (a wheel off the floor or sliding):
    # for T_e the floor does not deliver the torque the paper model converts into motion, so the
    # plants can part by up to ½ |b| max|u| T_e² (b = b5 for θ, b4 for x, of the plant's own
    # closed form), the slide distance ∫ slip dt in x, and the undelivered torque max|u| in d̂.
    # Log entry k is taken at t_{k+1}; u[k + 1] is the torque commanded then.
    T_e = ev.event_duration
    _, B_true = linear_ab(p)
    u_ev = float(np.max(np.abs(res_mj.u[1 : len(mask) + 1][mask]))) if mask.any() else 0.0
    slide = float(np.sum(clog.slip[mask]) * scenario.control_period)
    widen = ToleranceWidening(
        theta=0.5 * abs(B_true[S.DTHETA, U.LEFT]) * u_ev * T_e**2,
        x=0.5 * abs(B_true[S.DX, U.LEFT]) * u_ev * T_e**2 + slide,
        d_hat=u_ev,
    )

    def cl_check(label: str, diff: DiffStats, tol: float, widening: float, unit: str, cause_: str) -> Check:
        if T_e > 0:
            ev_cause = cause_ + "; " + CAUSES["contact_event"].format(
                T_e=1e3 * T_e, lift=ev.liftoff_periods, sat=ev.saturated_periods, u=u_ev, slide=1e3 * slide
            )
            return Check("closed_loop", label, 0.0, diff.max, tol + widening, "max", unit, ev_cause, name, nominal_tol=tol)
        return Check("closed_loop", label, 0.0, diff.max, tol, "max", unit, cause_, name)

    both_completed = float(res_mj.status == "completed" and res_an.status == "completed")
    checks = [
        Check("closed_loop", "both completed", 1.0, both_completed, 0.0, "abs", "", cause, name),
        cl_check("max |Δx|", diffs.x, CLOSED_LOOP_X_TOL, widen.x, "m", cause),
        cl_check("max |Δθ|", diffs.theta, CLOSED_LOOP_THETA_TOL, widen.theta, "rad", cause),
        cl_check("max |Δψ|", diffs.psi, CLOSED_LOOP_PSI_TOL, 0.0, "rad", cause),
    ]
    if scenario.controller.kind.endswith("_dob"):
        checks.append(cl_check("max |Δd̂|", diffs.d_hat, CLOSED_LOOP_DHAT_TOL, widen.d_hat, "N·m", CAUSES["dhat"]))
    odo = odometry_vs_path(res_mj.t, res_mj.x, res_mj.pos_xy)
    after = clog.t > CONTACT_EVENT_WINDOW
    ratio_after = float(np.max(clog.ratio[after])) if after.any() else 0.0
    share: CircleShare | None = None
    if circle:
        pred = circle_load_share(p, scenario.reference.speed, scenario.reference.yaw_rate)
        late = clog.t >= NORMAL_SHARE_SETTLE
        fn = clog.fn_L + clog.fn_R
        measured = float(np.mean(clog.fn_L[late] / fn[late])) if late.any() else math.nan
        share = CircleShare(
            left_share_after_settle=measured,
            left_share_predicted=pred.share_left,
            gyroscopic_share_part=pred.gyroscopic_moment / (p.d * (p.M + 2 * p.m) * p.g),
        )
        if late.any():
            checks.append(
                Check("contact", f"left (inner) wheel's normal-force share after {NORMAL_SHARE_SETTLE:g} s vs load transfer",
                      pred.share_left, measured, NORMAL_SHARE_TOL, "abs", "", CAUSES["closed_loop_circle"], name)
            )
    summary = contact_summary(clog)
    contact = ClosedLoopContact(
        summary=summary,
        events=ev,
        tolerance_widening=widen,
        odometry_max_abs_error=odo.max_abs_error,
        odometry_final_error=odo.final_error,
        odometry_rel_error=odo.rel_error,
        path_length=odo.path_length,
        max_friction_ratio_after_window=ratio_after,
        circle=share,
    )
    checks += [
        Check("contact", "max slip speed after 50 ms", 0.0, summary.max_slip_speed_after_50ms, SLIP_SPEED_TOL, "max",
              "m/s", CAUSES["slip"], name),
        Check("contact", "odometry vs true path (final, relative)", 0.0, odo.rel_error, ODOMETRY_REL_TOL, "max", "",
              CAUSES["odometry"], name),
        Check("contact", f"last contact event (lift-off/sliding) [s] ≤ {CONTACT_EVENT_WINDOW}", 0.0,
              ev.t_last_event if ev.t_last_event is not None else 0.0, CONTACT_EVENT_WINDOW, "max", "s",
              CAUSES["friction"], name),
        Check("contact", f"max |F_t|/F_n after {CONTACT_EVENT_WINDOW} s < {SATURATION_FRACTION} μ", 0.0, ratio_after,
              SATURATION_FRACTION * mu, "max", "", CAUSES["friction"], name),
    ]
    return ClosedLoopRun(
        scenario=name,
        perturbation=scenario.plant.perturbation_record(),
        status=ByPlant(mujoco=res_mj.status, analytic=res_an.status),
        t_end=ByPlant(mujoco=res_mj.t_end, analytic=res_an.t_end),
        wall_time=ByPlant(mujoco=res_mj.wall_time, analytic=res_an.wall_time),
        diffs=diffs,
        contact=contact,
        checks=tuple(checks),
        result_mujoco=res_mj,
        result_analytic=res_an,
        contact_log=clog,
        odometry=odo,
    )
