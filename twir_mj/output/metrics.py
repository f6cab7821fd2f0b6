"""Scalar figures of a run: tracking errors, torques, observer error, settling; for summary.json.

Each figure has one implementation here, used by `summarize` (summary.json) and by the paper's
claims (twir_mj/studies/reproduce/claims.py): RMS and final tracking errors, the observer's estimation error and its
settling time, and signal rates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from twir_mj.sim.conditions import odometry_drift
from twir_mj.sim.loop import SimResult
from twir_mj.sim.robot import robot_record
from twir_mj.model.state import S

__all__ = [
    "summarize",
    "ERROR_COMPONENTS",
    "FINAL_WINDOW",
    "settling_time",
    "tracking_error",
    "rms_error",
    "final_error",
    "estimate_error",
    "estimate_settling_time",
    "estimate_rms_error",
    "max_rate",
    "traction_figures",
]

ERROR_COMPONENTS = {"x": S.X, "theta": S.THETA, "psi": S.PSI}
"""The tracking errors reported everywhere: name → state index."""

FINAL_WINDOW = 1.0
"""Length of the window at the end of a run over which 'final' errors are averaged [s]."""


def settling_time(t: np.ndarray, err: np.ndarray, band: float) -> float | None:
    """First time [s] after which |err| stays within `band`; None if it never settles."""
    outside = np.nonzero(np.abs(err) > band)[0]
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def tracking_error(result: SimResult, i: int) -> np.ndarray:
    """e_i = x_i − x_ref,i at every logged instant, (N,) [m, rad, m/s or rad/s by component `i` (S)]."""
    return result.x[:, i] - result.x_ref[:, i]


def rms_error(result: SimResult, i: int) -> float:
    """RMS of the tracking error of component `i` (S) over the whole run [unit of that component]."""
    return float(np.sqrt(np.mean(tracking_error(result, i) ** 2)))


def final_error(result: SimResult, i: int, window: float = FINAL_WINDOW) -> float:
    """Mean |e_i| over the last `window` seconds of the run (t ≥ t_end − window) [unit of component `i`]."""
    tail = result.t >= result.t_end - window
    return float(np.mean(np.abs(result.x[tail, i] - result.x_ref[tail, i])))


def estimate_error(result: SimResult) -> np.ndarray:
    """max over the wheels of |d̂_k − d_k| at every instant, (N,) [N·m] (observer error, eq. 26)."""
    return np.max(np.abs(result.d_hat - result.d_true), axis=1)


def estimate_settling_time(result: SimResult, band: float) -> float | None:
    """First time [s] after which the observer error `estimate_error` stays within `band` [N·m]."""
    return settling_time(result.t, estimate_error(result), band)


def estimate_rms_error(result: SimResult, t_from: float) -> float | None:
    """RMS over both wheels of d̂ − d for t ≥ `t_from` [N·m]; None if no instant is that late."""
    after = result.t >= t_from
    if not after.any():
        return None
    return float(np.sqrt(np.mean((result.d_hat[after] - result.d_true[after]) ** 2)))


def max_rate(values: np.ndarray, period: float) -> np.ndarray:
    """max over the columns of |Δv| / `period` per step, (N − 1,) [unit of v per s]: v = u or d."""
    return np.max(np.abs(np.diff(values, axis=0)), axis=1) / period


TRACTION_KEYS = ("max_traction_ratio", "max_traction_ratio_after_50ms", "wheel_lift_time",
                 "slip_distance", "slip_distance_left", "slip_distance_right", "slip_time")
"""summary.json's figures from conditions.TractionLog (its docstring defines them)."""


def traction_figures(result: SimResult) -> dict[str, Any]:
    """max_traction_ratio (whole run, after the first 50 ms), wheel_lift_time [s], slip_distance
    (the larger wheel's, and each wheel's) [m], slip_time [s] (conditions.TractionLog) and
    odometry_drift [m] (conditions.odometry_drift: odometry against the axle's path, not slip);
    None where the plant measures no contact (the analytic plant) or a figure is not finite."""
    if "max_traction_ratio" not in result.extras:
        return {k: None for k in (*TRACTION_KEYS, "odometry_drift")}
    out: dict[str, Any] = {}
    for k in TRACTION_KEYS:
        v = result.extras.get(k, math.nan)
        out[k] = float(v) if math.isfinite(v) else None
    x_true = result.logs.get("x_true")
    ok = x_true is not None and np.all(np.isfinite(x_true)) and np.all(np.isfinite(result.pos_xy))
    out["odometry_drift"] = odometry_drift(x_true, result.pos_xy) if ok else None
    return out


def _compute_over_period(extras: dict[str, float], Ts: float) -> dict[str, float | None]:
    """The controller's compute time per control period as a fraction of T_s: mean and max (1 or
    more: it would not keep up with a real loop at T_s, on this machine); None where not measured."""
    out: dict[str, float | None] = {}
    for k in ("mean", "max"):
        v = extras.get(f"compute_per_step_{k}_s")
        out[k] = float(v) / Ts if v is not None else None
    return out


def summarize(result: SimResult) -> dict[str, Any]:
    """The figures of summary.json (see README, "Outputs"); a figure that overflows (a diverged
    run's 1e300 torques squared) is null, without a warning on stderr."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _summarize(result)


def _summarize(result: SimResult) -> dict[str, Any]:
    sc = result.scenario
    e = result.x - result.x_ref
    d_rms = estimate_rms_error(result, 2.0)
    du = np.diff(result.u, axis=0) / sc.control_period if len(result.t) > 1 else np.zeros((1, 2))

    def finite(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    out: dict[str, Any] = {
        "scenario": sc.name,
        "description": sc.description,
        "plant": result.plant,
        "controller": sc.controller.kind,
        "perturbation": sc.plant.perturbation_record(),
        "robot": robot_record(sc),
        "status": result.status,
        "reason": result.reason,
        "fell": result.fell,
        "t_end": result.t_end,
        "duration": sc.duration,
        "control_period": sc.control_period,
        "steps": int(len(result.t)),
        "seed": sc.seed,
        "rms_error": {k: finite(rms_error(result, i)) for k, i in ERROR_COMPONENTS.items()},
        "max_abs_error": {k: finite(np.max(np.abs(e[:, i]))) for k, i in ERROR_COMPONENTS.items()},
        "final_error": {k: finite(final_error(result, i)) for k, i in ERROR_COMPONENTS.items()},
        "settling_time_5pct": {
            "x": settling_time(result.t, e[:, S.X], 0.05 * max(abs(e[0, S.X]), 1e-3)),
            "theta": settling_time(result.t, e[:, S.THETA], 0.01),
            "psi": settling_time(result.t, e[:, S.PSI], 0.05 * max(abs(e[0, S.PSI]), 1e-3)),
        },
        "max_abs_torque": finite(np.max(np.abs(result.u))),
        "rms_torque_rate": finite(np.sqrt(np.mean(du**2))),
        "d_hat_rms_error_after_2s": finite(d_rms) if d_rms is not None else None,
        "wall_time_s": result.wall_time,
        "compute_per_step_mean_s": result.extras.get("compute_per_step_mean_s"),
        # can it run on the robot's loop: the controller's time per period (this machine) beside T_s
        "compute_per_step_max_s": result.extras.get("compute_per_step_max_s"),
        "compute_over_period": _compute_over_period(result.extras, sc.control_period),
    }
    out |= traction_figures(result)
    return out
