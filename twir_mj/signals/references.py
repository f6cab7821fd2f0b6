"""References x_d(t) and ẋ_d(t) (paper state, eq. 4) for the controllers.

Each reference returns both, consistent with the model's kinematics (ẋ_d[0:3] = x_d[3:6]).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from twir_mj.controllers.paper import RefSample
from twir_mj.model.state import NX, S

__all__ = ["Reference", "Setpoint", "Circle", "FigureEight", "RoundedSquare", "SpeedProfile", "J0_FIRST_ZERO"]

J0_FIRST_ZERO = 2.404825557695773
"""First zero of the Bessel function J0: the heading amplitude that closes the figure-eight."""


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


def _sample(s: float, v: float, a: float, psi: float, w: float, dw: float, x0: float) -> RefSample:
    """x_d = [x0 + s, 0, ψ, v, 0, ω], ẋ_d = [v, 0, ω, a, 0, ω̇]: path length s [m], speed v [m/s],
    acceleration a [m/s²], heading ψ [rad], yaw rate ω [rad/s], yaw acceleration ω̇ [rad/s²]."""
    xd = np.zeros(NX)
    xd[S.X], xd[S.PSI], xd[S.DX], xd[S.DPSI] = x0 + s, psi, v, w
    dxd = np.zeros(NX)
    dxd[S.X], dxd[S.PSI], dxd[S.DX], dxd[S.DPSI] = v, w, a, dw
    return RefSample(xd, dxd)


@dataclass(frozen=True, slots=True)
class FigureEight:
    """Figure-eight at constant speed v: ψ_d = ψ0 + c sin(2π t / T), x_d = x0 + v t.

    The floor path ∫ v (cos ψ_d, sin ψ_d) dt closes after one period T exactly when J0(c) = 0,
    so c = 2.4048 (default, the first zero): the heading swings ±138° about ψ0 and the path is an
    "8" standing on the start point, its long axis to the left of ψ0 (ψ0 + π/2), crossing itself
    at mid-height; height ≈ 0.375 v T, width ≈ 0.139 v T (3.75 m × 1.39 m for v = 0.5, T = 20).
    """

    speed: float = 0.5  # [m/s]
    period: float = 20.0  # [s]
    amplitude: float = J0_FIRST_ZERO  # [rad]
    psi0: float = 0.0  # [rad]
    x0: float = 0.0  # [m]

    def __call__(self, t: float) -> RefSample:
        om = 2 * np.pi / self.period
        c = self.amplitude
        return _sample(
            self.speed * t,
            self.speed,
            0.0,
            self.psi0 + c * np.sin(om * t),
            c * om * np.cos(om * t),
            -c * om**2 * np.sin(om * t),
            self.x0,
        )


@dataclass(frozen=True, slots=True)
class RoundedSquare:
    """Square with sides `side` [m] joined by left quarter-circles of radius `radius` [m], driven
    at constant speed v [m/s], starting at the beginning of a side with heading ψ0 [rad].

    On a side ψ̇_d = 0; on a corner ψ̇_d = v/radius. ψ̇_d steps at the corner ends (ψ̈_d is an
    impulse there, reported as 0: ẋ_d holds the derivative almost everywhere).
    """

    speed: float = 0.5
    side: float = 1.0
    radius: float = 0.3
    psi0: float = 0.0
    x0: float = 0.0

    def __call__(self, t: float) -> RefSample:
        v = self.speed
        corner = 0.5 * np.pi * self.radius  # arc length of a corner [m]
        leg = self.side + corner
        s = v * t
        n, r = divmod(s, leg)  # completed legs, distance into the current leg
        psi = self.psi0 + 0.5 * np.pi * n
        w = 0.0
        if r > self.side:
            w = v / self.radius
            psi += (r - self.side) / self.radius
        return _sample(s, v, 0.0, psi, w, 0.0, self.x0)


@dataclass(frozen=True, slots=True)
class SpeedProfile:
    """Straight run of `distance` [m] along ψ0 with a trapezoidal speed profile: from rest at
    t_start [s], accelerate at max_accel [m/s²] to max_speed [m/s], cruise, decelerate at max_accel
    to rest at x0 + distance (a triangle when the distance is too short to reach max_speed).
    """

    distance: float = 2.0
    max_speed: float = 0.5
    max_accel: float = 0.5
    t_start: float = 0.0
    psi0: float = 0.0
    x0: float = 0.0

    def __post_init__(self) -> None:
        if not (self.distance > 0 and self.max_speed > 0 and self.max_accel > 0):
            raise ValueError("distance, max_speed and max_accel must be positive")

    @property
    def peak_speed(self) -> float:
        """The speed actually reached [m/s]."""
        return min(self.max_speed, float(np.sqrt(self.distance * self.max_accel)))

    @property
    def duration(self) -> float:
        """Time from t_start to rest at the end [s]."""
        vp, a = self.peak_speed, self.max_accel
        return 2 * vp / a + (self.distance - vp * vp / a) / vp

    def __call__(self, t: float) -> RefSample:
        a, vp = self.max_accel, self.peak_speed
        ta = vp / a  # time to reach the peak speed
        tc = self.duration - 2 * ta  # cruise time
        tau = t - self.t_start
        if tau <= 0:
            s, v, acc = 0.0, 0.0, 0.0
        elif tau < ta:
            s, v, acc = 0.5 * a * tau**2, a * tau, a
        elif tau < ta + tc:
            s, v, acc = 0.5 * a * ta**2 + vp * (tau - ta), vp, 0.0
        elif tau < 2 * ta + tc:
            rem = 2 * ta + tc - tau
            s, v, acc = self.distance - 0.5 * a * rem**2, a * rem, -a
        else:
            s, v, acc = self.distance, 0.0, 0.0
        return _sample(s, v, acc, self.psi0, 0.0, 0.0, self.x0)
