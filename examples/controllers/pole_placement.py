"""Pole-placement state feedback for twir_mj, designed with python-control's `place`.

Written only against the factory API of docs/your_controller.md: twir_mj calls

    make(params=..., control_period=..., A=..., B=..., **options)

with the robot's nominal parameters, T_s [s] and eq. (13)'s continuous A (6×6), B (6×2) at upright,
for the state x = [x, θ, ψ, ẋ, θ̇, ψ̇] and the torques u = [τ_L, τ_R] [N·m]. It returns a *law*:
reset(x0) and command(t, x, ref) -> u, with ref.x the reference state. The scenario's
`observer:` (none, paper, robust) decides whether twir_mj adds its disturbance compensation.

Options (keyword arguments):
    poles: the 6 closed-loop eigenvalues of A − BK [1/s] (real, negative; at most 2 equal: B has 2 columns).
    speed: a factor on every pole (> 0): 2.0 makes the loop twice as fast (and the torques larger).
"""

from __future__ import annotations

import control
import numpy as np

DEFAULT_POLES = (-1.0, -2.0, -4.0, -6.0, -8.0, -10.0)
"""Closed-loop poles [1/s] within the bandwidth a 1 ms loop on MuJoCo carries: −50, −200 stay up on the
analytic plant but fall on MuJoCo within 0.03 s (docs/your_controller.md)."""


class StateFeedback:
    """u = −K (x − x_d): the torque [N·m] that puts the nominal closed loop's poles where asked."""

    def __init__(self, K: np.ndarray) -> None:
        self.K = K

    def reset(self, x0: np.ndarray) -> None:
        """Nothing to forget: the law has no state."""

    def command(self, t: float, x: np.ndarray, ref) -> np.ndarray:
        return -self.K @ (x - ref.x)


def make(*, params, control_period: float, A: np.ndarray, B: np.ndarray,
         poles: list[float] = DEFAULT_POLES, speed: float = 1.0) -> StateFeedback:
    """The pole-placement law on the robot's nominal A, B (params and T_s are not needed here)."""
    wanted = speed * np.asarray(poles, dtype=float)
    if wanted.shape != (6,) or not np.all(wanted < 0):
        raise ValueError(f"poles: expected 6 negative numbers (got {wanted.tolist()})")
    return StateFeedback(np.asarray(control.place(A, B, wanted)))
