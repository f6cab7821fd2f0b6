"""Traction and slip, for the Gymnasium environments' `info`, per control instant.

- traction (per wheel, [−]): |F_t| / F_n of the wheel–floor contact force, from the MuJoCo
  plant's own measurement (`MujocoPlant.contact_forces`: mj_contactForce over data.contact for
  the wheel colliders, at the last physics step before t_k, the forces `twir run` logs into
  summary.json's traction figures). The share of the friction cone in use: below the friction
  coefficient μ while the wheel grips, at μ when it slides. 0 for a wheel that carries no load
  (F_n ≤ conditions.LIFT_FORCE: off the floor, or fallen: it transmits no force), which the
  info's `wheel_load` (F_n per wheel [N]) tells apart from a loaded wheel at rest. (Not NaN: a
  NaN in info breaks Gymnasium's check_env, whose determinism check compares infos with
  np.allclose, and the loggers' means.) The analytic plant has no contact model: there the
  info's traction and wheel_load are None.
- slip [m]: odometry against the floor path, (x(t_k) − x(t_0)) − s(t_k), where x is the
  odometry distance of the true state (r(½(φ_L + φ_R) + θ), `twir_mj.plants.sensing`) and
  s = Σ Δp · (cos ψ, sin ψ) the path of the axle midpoint p (`pos_xy`) along the heading ψ at
  the start of each period: the signed form of summary.json's odometry_drift
  (`conditions.odometry_drift`), accumulated period by period; not the wheels' sliding on the
  floor, which is summary.json's slip_distance and slip_time. Zero for rolling without slip; on
  the analytic plant (which rolls without slip by construction) it only shows the path sum's
  discretisation, O(1e-8) m.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from twir_mj.sim.conditions import LIFT_FORCE
from twir_mj.model.state import S

__all__ = ["traction_ratio", "SlipTracker"]

Array = NDArray[np.float64]


def traction_ratio(forces: Array) -> Array:
    """(…, 2) |F_t| / F_n per wheel from contact forces (…, 2, 2), [[N_L, T_L], [N_R, T_R]] [N];
    0 where a wheel carries no load."""
    normal, tangential = forces[..., 0], forces[..., 1]
    loaded = normal > LIFT_FORCE
    return np.where(loaded, tangential / np.where(loaded, normal, 1.0), 0.0)


class SlipTracker:
    """Odometry against the floor path for n robots at once (see the module docstring)."""

    def __init__(self, n: int) -> None:
        self.x0 = np.zeros(n)
        self.path = np.zeros(n)
        self.last_xy = np.zeros((n, 2))
        self.last_psi = np.zeros(n)

    def reset(self, i: NDArray[np.intp], x_true: Array, pos_xy: Array) -> None:
        """Robots `i` start at true states x_true (m, 6) and floor positions pos_xy (m, 2)."""
        self.x0[i] = x_true[:, S.X]
        self.path[i] = 0.0
        self.last_xy[i] = pos_xy
        self.last_psi[i] = x_true[:, S.PSI]

    def update(self, i: NDArray[np.intp], x_true: Array, pos_xy: Array) -> Array:
        """Robots `i` are now at x_true (m, 6), pos_xy (m, 2): their slip [m] (m,)."""
        psi = self.last_psi[i]
        step = pos_xy - self.last_xy[i]
        self.path[i] = self.path[i] + (step[:, 0] * np.cos(psi) + step[:, 1] * np.sin(psi))
        self.last_xy[i] = pos_xy
        self.last_psi[i] = x_true[:, S.PSI]
        return (x_true[:, S.X] - self.x0[i]) - self.path[i]
