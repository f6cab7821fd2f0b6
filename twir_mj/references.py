"""References x_d(t) and ẋ_d(t) (paper state, eq. 4) for the controllers.

Each reference returns both, consistent with the model's kinematics (ẋ_d[0:3] = x_d[3:6]).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from twir_mj.control import RefSample
from twir_mj.state import NX, S

__all__ = ["Reference", "Setpoint", "Circle"]


class Reference(Protocol):
    def __call__(self, t: float) -> RefSample: ...


@dataclass(frozen=True, slots=True)
class Setpoint:
    """Constant setpoint: position x [m], pitch θ [rad], heading ψ [rad]; zero rates."""

    x: float = 0.0
    theta: float = 0.0
    psi: float = 0.0

    def __call__(self, t: float) -> RefSample:
        xd = np.zeros(NX)
        xd[S.X], xd[S.THETA], xd[S.PSI] = self.x, self.theta, self.psi
        return RefSample(xd, np.zeros(NX))


@dataclass(frozen=True, slots=True)
class Circle:
    """Circle of case 4: x_d = x0 + v t, θ_d = 0, ψ_d = ψ0 + ω t (radius v/ω).

    The paper's case 4 has v = 1.125 m/s, ω = 0.25 rad/s, ψ0 = π/2 (a 4.5 m radius).
    """

    speed: float = 1.125
    yaw_rate: float = 0.25
    psi0: float = np.pi / 2
    x0: float = 0.0

    def __call__(self, t: float) -> RefSample:
        xd = np.zeros(NX)
        xd[S.X] = self.x0 + self.speed * t
        xd[S.PSI] = self.psi0 + self.yaw_rate * t
        xd[S.DX] = self.speed
        xd[S.DPSI] = self.yaw_rate
        dxd = np.zeros(NX)
        dxd[S.X], dxd[S.PSI] = self.speed, self.yaw_rate
        return RefSample(xd, dxd)
