"""LQR with integral action on the position x and the heading ψ, for twir_mj.

Written only against the factory API of docs/your_controller.md. This one returns a full
*controller* (reset, step, note_applied): it integrates the errors itself and stops integrating
while the motors do not deliver what it asked (anti-windup), so it runs with `observer: none`.

The design: the state is augmented with z = ∫ (x − x_d, ψ − ψ_d) dt, ż = C (x − x_d), and
u = −K_x (x − x_d) − K_z z is the LQR gain of the augmented model (python-control's `lqr`)
minimising ∫ (eᵀ Q e + zᵀ Q_i z + uᵀ R u) dt. A constant torque disturbance (the offsets of
eq. 46) then leaves no steady error in x and ψ.

Options (keyword arguments):
    Q: 6 state weights (diagonal), R: 2 input weights (diagonal), Qi: 2 weights on ∫ x and ∫ ψ.
    integral_limit: bound on each integral [m·s, rad·s] (null: none).
"""

from __future__ import annotations

import control
import numpy as np

X, PSI = 0, 2  # positions of x and ψ in the state [x, θ, ψ, ẋ, θ̇, ψ̇]


class LqrIntegral:
    """u = −K_x (x − x_d) − K_z z, z the integrals of the x and ψ errors (Euler, once per T_s)."""

    def __init__(self, K: np.ndarray, control_period: float, integral_limit: float | None) -> None:
        self.Kx, self.Kz = K[:, :6], K[:, 6:]
        self.Ts = control_period
        self.limit = integral_limit
        self.z = np.zeros(2)
        self._asked = np.zeros(2)

    def reset(self, x0: np.ndarray) -> None:
        self.z = np.zeros(2)
        self._asked = np.zeros(2)

    def step(self, t: float, x: np.ndarray, ref) -> np.ndarray:
        e = x - ref.x
        u = -self.Kx @ e - self.Kz @ self.z
        self._asked = u
        self._e = e[[X, PSI]]
        return u

    def note_applied(self, u_applied: np.ndarray) -> None:
        """The motors held u_applied over the coming period: integrate only if that is what was asked."""
        if np.allclose(u_applied, self._asked, rtol=0.0, atol=1e-9):
            self.z = self.z + self.Ts * self._e
            if self.limit is not None:
                self.z = np.clip(self.z, -self.limit, self.limit)


def make(*, params, control_period: float, A: np.ndarray, B: np.ndarray,
         Q: list[float] = (1.0, 100.0, 10.0, 1.0, 1.0, 1.0), R: list[float] = (1.0, 1.0),
         Qi: list[float] = (0.5, 2.0), integral_limit: float | None = None) -> LqrIntegral:
    """The LQR-with-integral controller on the robot's nominal A, B."""
    C = np.zeros((2, 6))
    C[0, X] = C[1, PSI] = 1.0
    Aa = np.block([[A, np.zeros((6, 2))], [C, np.zeros((2, 2))]])
    Ba = np.vstack([B, np.zeros((2, 2))])
    K, _, _ = control.lqr(Aa, Ba, np.diag([*Q, *Qi]), np.diag(R))
    return LqrIntegral(np.asarray(K), control_period, integral_limit)
