"""Scalar figures of a run: tracking errors, torques, observer error, settling; for summary.json."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from twir_mj.sim import SimResult
from twir_mj.state import S

__all__ = ["summarize", "ERROR_COMPONENTS", "settling_time"]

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


def summarize(result: SimResult) -> dict[str, Any]:
    """The figures of summary.json (see README, "Outputs")."""
    sc = result.scenario
    e = result.x - result.x_ref
    tail = result.t >= result.t_end - FINAL_WINDOW
    d_err = result.d_hat - result.d_true
    after_2s = result.t >= 2.0
    du = np.diff(result.u, axis=0) / sc.control_period if len(result.t) > 1 else np.zeros((1, 2))

    def finite(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    out: dict[str, Any] = {
        "scenario": sc.name,
        "description": sc.description,
        "plant": result.plant,
        "controller": sc.controller.kind,
        "perturbation": sc.plant.perturbation,
        "status": result.status,
        "reason": result.reason,
        "fell": result.fell,
        "t_end": result.t_end,
        "duration": sc.duration,
        "control_period": sc.control_period,
        "steps": int(len(result.t)),
        "seed": sc.seed,
        "rms_error": {k: finite(np.sqrt(np.mean(e[:, i] ** 2))) for k, i in ERROR_COMPONENTS.items()},
        "max_abs_error": {k: finite(np.max(np.abs(e[:, i]))) for k, i in ERROR_COMPONENTS.items()},
        "final_error": {k: finite(np.mean(np.abs(e[tail, i]))) for k, i in ERROR_COMPONENTS.items()},
        "settling_time_5pct": {
            "x": settling_time(result.t, e[:, S.X], 0.05 * max(abs(e[0, S.X]), 1e-3)),
            "theta": settling_time(result.t, e[:, S.THETA], 0.01),
            "psi": settling_time(result.t, e[:, S.PSI], 0.05 * max(abs(e[0, S.PSI]), 1e-3)),
        },
        "max_abs_torque": finite(np.max(np.abs(result.u))),
        "rms_torque_rate": finite(np.sqrt(np.mean(du**2))),
        "d_hat_rms_error_after_2s": finite(np.sqrt(np.mean(d_err[after_2s] ** 2))) if after_2s.any() else None,
        "wall_time_s": result.wall_time,
        "compute_per_step_mean_s": result.extras.get("compute_per_step_mean_s"),
    }
    return out
