"""The paper's compensation made fit for a real floor: `WithRobustObserver` (docs/realistic.md).

u = sat_m(b + sat_f(law(governed x_d) − b) − Q[d̂]), with the paper's observer (eq. 16, 24) and
laws (eq. 31, 39) unchanged; b is the torque the axles' bearings absorb (`Tyre.bearing_torque`) and
sat_f the traction bound on what is left for the tyres (`Tyre.allocate`). The options' defaults and
their derivation from the nominal robot and the on-board μ: `LqrDobRobustSpec`, docs/realistic.md.
This module does not import MuJoCo (`twir_mj.controllers.paper` re-exports its names).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twir_mj.controllers.paper import CompoundDisturbanceObserver, Law, RefSample, WithObserver
from twir_mj.model.state import NU, S, U

__all__ = ["traction_torque", "Tyre", "WithRobustObserver"]

Vector = NDArray[np.float64]


_HISTORY = 8  # commands the speed governor compares the held torque with (latencies 0–7 periods)


def _clip(v: Vector, limit: float) -> Vector:
    """v clipped to ±limit (np.minimum/np.maximum: a few times cheaper than np.clip on 2 values)."""
    return np.minimum(np.maximum(v, -limit), limit)


def traction_torque(nominal_total_mass: float, g: float, r: float, mu: float) -> float:
    """The torque [N·m] one wheel can pass to the floor on a level floor at rest: μ (M + 2m) g r / 2,
    half the robot's weight on each wheel (`nominal_total_mass` = M + 2m [kg], radius r [m])."""
    return mu * nominal_total_mass * g * r / 2


@dataclass(frozen=True, slots=True)
class Tyre:
    """What each wheel's tyre can carry, on the nominal description: total mass M + 2m [kg], body
    mass M [kg], CoM distance l [m], wheel radius r [m], track d [m], axle friction C [N·m·s/rad],
    g [m/s²], and the friction coefficient μ assumed on board.

    Bearing (`bearing_torque`). From eq. (1)–(3) (corrected as in `twir_mj.model.equations`): the
    friction terms 2C/r (ẋ/r − θ̇) of eq. (1), 2C (ẋ/r − θ̇) of eq. (2) and C d² ψ̇/(2 r²) of eq. (3)
    are exactly those of one viscous torque C ω_i per axle, ω_{L,R} = (ẋ ∓ d ψ̇/2)/r − θ̇ the wheel's
    speed relative to the body, entering each equation where the motor's τ_i does, with the
    opposite sign. So wheel i passes F_i r = τ_i + d_i − C ω_i − J φ̈_i to its tyre: the bearing's
    C ω_i never reaches the floor. (J φ̈_i, the wheel's own inertia, is 2e-4 N·m at 0.5 m/s² on the
    nominal robot; it is left in the tyre's share, on the safe side.)

    Capacity (`capacity`). At rest each tyre carries half the weight and passes μ N r
    (`traction_torque`). Turning at a_y = ẋ ψ̇ [m/s²] the floor must also push the robot sideways
    (M + 2m) a_y, shared in proportion to the normal loads, and the roll moment (M + 2m) a_y h
    (h the CoM's height, r + M l cos θ/(M + 2m)) moves load to the outer wheel:
    N_{L,R} = (M + 2m)(g/2 ∓ a_y h/d), and the torque left for the tyre's rolling direction is
    r N_i √(μ² − (a_y/g)²) (the friction circle), never below 0.
    """

    total_mass: float
    M: float
    l: float
    r: float
    d: float
    C: float
    g: float
    mu: float

    def wheel_speeds(self, x: Vector) -> Vector:
        """ω_{L,R} = (ẋ ∓ d ψ̇/2)/r − θ̇ [rad/s] (2,) from the paper state x (6,)."""
        half_turn = self.d * float(x[S.DPSI]) / 2
        w = np.empty(NU)
        w[U.LEFT] = (float(x[S.DX]) - half_turn) / self.r - float(x[S.DTHETA])
        w[U.RIGHT] = (float(x[S.DX]) + half_turn) / self.r - float(x[S.DTHETA])
        return w

    def bearing_torque(self, x: Vector, xd: Vector) -> Vector:
        """C ω̃_{L,R} [N·m] (2,): the bearings' torque at the sensed wheel speeds ω(x) limited to
        the span between 0 and the reference's ω(x_d) (x, x_d (6,)): the reference's bearing
        feedforward once the wheel turns that fast, what the bearing absorbs now while it turns
        slower, and never more than the reference's (a wheel spinning in a slip gets no more torque
        for its spin: no loop through the spin)."""
        w, wd = self.wheel_speeds(x), self.wheel_speeds(xd)
        return self.C * np.minimum(np.maximum(w, np.minimum(wd, 0.0)), np.maximum(wd, 0.0))

    def at_rest(self) -> float:
        """The capacity of each tyre standing upright [N·m]: `traction_torque`."""
        return traction_torque(self.total_mass, self.g, self.r, self.mu)

    def capacity(self, x: Vector) -> tuple[float, float]:
        """The torque [N·m] each tyre (L, R) can pass in its rolling direction at the state x (6,)."""
        a_y = float(x[S.DX]) * float(x[S.DPSI])
        h = self.r + self.M * self.l * math.cos(float(x[S.THETA])) / self.total_mass
        shift = a_y * h / self.d
        grip = math.sqrt(max(self.mu * self.mu - (a_y / self.g) ** 2, 0.0))
        k = self.total_mass * self.r * grip
        return max(k * (self.g / 2 - shift), 0.0), max(k * (self.g / 2 + shift), 0.0)

    def allocate(self, v: Vector, x: Vector, xd: Vector) -> Vector:
        """The law's torque v (2,) [N·m] with each tyre's share v_i − b_i inside ±its capacity
        (b: `bearing_torque`). Per wheel: a mixer that keeps the common (balance) part before the
        differential (heading) one was tried and dropped: on the case-3 robot the heading loop
        carries eq. 46's asymmetric load, and starving it felled held starts (docs/realistic.md)."""
        b = self.bearing_torque(x, xd)
        cap_l, cap_r = self.capacity(x)
        out = np.empty(NU)
        out[U.LEFT] = b[U.LEFT] + min(max(float(v[U.LEFT] - b[U.LEFT]), -cap_l), cap_l)
        out[U.RIGHT] = b[U.RIGHT] + min(max(float(v[U.RIGHT] - b[U.RIGHT]), -cap_r), cap_r)
        return out


class WithRobustObserver(WithObserver):
    """The paper's compensation made fit for slip and saturation: u = sat_m(b + sat_f(law − b) − Q[d̂]).

    - Q-filter: the compound observer's estimate d̂_k (eq. 24, unchanged) is passed through a
      first-order low-pass of bandwidth `q_bandwidth` [rad/s] (discretised exactly at T_s:
      d̄_k = d̄_{k−1} + α (d̂_k − d̄_{k−1}), α = 1 − exp(−ω_q T_s)), so that the estimate no
      longer differentiates a slip at 1/(T_s b) gain; then bounded to ±`estimate_limit` [N·m].
    - traction: each tyre carries the net wheel torque minus what its bearing absorbs,
      u + d − b ≈ u + d̄ − b = law − b, so law − b is kept inside the tyre's capacity
      (`Tyre.allocate`: the bearing's share b at the wheel speeds, the capacity from the normal
      load and μ on board) before the compensation is subtracted.
      The tracking law's feedforward of the bearings' C ω (eq. 33's a44, a54, a66 terms on a
      circle) is not clipped; its inertial part (ẋ_d's accelerations) loads the tyre and stays
      inside the bound. Without a `tyre`, the law is clipped to ±`traction_limit` [N·m] per wheel.
    - motors: the total command is clipped to ±`torque_limit` [N·m].
    - reference governor: the law sees the setpoint moved to within ±`position_error_limit` [m]
      and ±`heading_error_limit` [rad] of the state, so that a far setpoint asks for a torque the
      floor can carry instead of saturating the traction limit.
    - speed governor (`speed_governor_time` τ [s], needs a `tyre`): s ∈ [0, 1] scales the
      reference's speeds and accelerations and the two error limits the law sees;
      ds/dt = ((1 − s) − δ/T)/τ, δ the motors' largest driving shortfall from `note_applied`, T the
      tyre's capacity at rest. On a fast circle the outer wheel's motor line can hold less than
      C ω plus the disturbance's compensation (docs/realistic.md, "The class"): the robot slows
      instead of driving on one wheel and falling.
    - anti-windup: the observer integrates the torque actually applied (`note_applied`: after
      these limits, the actuator's latency and the motors' torque–speed line), so a saturated
      period is not read as a disturbance and the estimate recovers when the limit releases.

    With every option None this is `WithObserver`, torque for torque.
    """

    def __init__(
        self,
        law: Law,
        observer: CompoundDisturbanceObserver,
        name: str,
        Ts: float,
        *,
        q_bandwidth: float | None = None,
        estimate_limit: float | None = None,
        traction_limit: float | None = None,
        tyre: Tyre | None = None,
        torque_limit: float | None = None,
        position_error_limit: float | None = None,
        heading_error_limit: float | None = None,
        speed_governor_time: float | None = None,
    ) -> None:
        super().__init__(law, observer, name)
        self.speed_governor_time = speed_governor_time
        self.position_error_limit = position_error_limit
        self.heading_error_limit = heading_error_limit
        self.alpha = None if q_bandwidth is None else float(1.0 - math.exp(-q_bandwidth * Ts))
        self.estimate_limit = estimate_limit
        self.tyre = tyre
        self.traction_limit = tyre.at_rest() if tyre is not None else traction_limit
        self.torque_limit = torque_limit
        self.d_raw = np.zeros(NU)  # the paper's estimate d̂_k before the Q-filter [N·m]
        self.Ts = Ts
        self.speed_scale = 1.0  # the speed governor's s ∈ [0, 1]
        self.shortfall = 0.0  # the motors' largest driving shortfall over the last period [N·m]
        self._commands: list[Vector] = []  # the last commands, newest first (the shortfall's candidates)
        self._x = np.zeros(6)  # the last sensed state (the wheels' driving direction)

    def reset(self, x0: Vector) -> None:
        super().reset(x0)
        self.d_raw = np.zeros(NU)
        self.speed_scale = 1.0
        self.shortfall = 0.0
        self._commands = []
        self._x = np.array(x0, dtype=float)

    def note_applied(self, u_applied: Vector) -> None:
        """The torque the motors hold over the coming period; with the speed governor on, its
        driving shortfall: per wheel, how far the held torque falls short of the command in the
        wheel's direction of motion, against the nearest of the last `_HISTORY` commands (a
        latency of up to that many periods holds an older command exactly: no shortfall)."""
        super().note_applied(u_applied)
        if self.speed_governor_time is None or self.tyre is None or not self._commands:
            return
        w = self.tyre.wheel_speeds(self._x)
        held = self._u
        worst = 0.0
        for i in range(NU):
            sigma = 1.0 if w[i] >= 0.0 else -1.0
            short = min(sigma * float(c[i] - held[i]) for c in self._commands)
            worst = max(worst, short)
        self.shortfall = worst
        # ds/dt = ((1 − s) − shortfall / T) / τ: s falls while the motors cannot hold the drive,
        # recovers to 1 with the time constant τ when they can (T: the tyre's capacity at rest)
        k = self.Ts / self.speed_governor_time
        s = self.speed_scale + k * ((1.0 - self.speed_scale) - worst / self.tyre.at_rest())
        self.speed_scale = min(max(s, 0.0), 1.0)

    def _governed(self, x: Vector, ref: RefSample) -> RefSample:
        """The reference moved to within ±position_error_limit [m] of x and ±heading_error_limit
        [rad] of ψ (a reference governor: the law sees a reachable setpoint). x and ψ do not enter
        A (eq. 13), so the tracking law's feedforward A x_d − ẋ_d is unchanged."""
        s = self.speed_scale
        if self.position_error_limit is None and self.heading_error_limit is None and s == 1.0:
            return ref
        xd = ref.x.copy()
        dxd = ref.dx
        if s != 1.0:
            # the speed governor: the law sees the reference's speeds and accelerations × s, and
            # is asked to catch up with at most s × the error limits
            dxd = ref.dx * s
            xd[S.DX] *= s
            xd[S.DPSI] *= s
        for i, lim in ((S.X, self.position_error_limit), (S.PSI, self.heading_error_limit)):
            if lim is not None:
                lim = lim * s
                e = float(x[i] - xd[i])
                xd[i] = x[i] - (lim if e > lim else -lim if e < -lim else e)
        return RefSample(xd, dxd)

    def tyre_share(self, v: Vector, x: Vector, xd: Vector) -> Vector:
        """The law's torque v (2,) [N·m] kept inside traction: by `Tyre.allocate` when the tyre
        is described, else clipped to ±traction_limit per wheel (None: as it is)."""
        if self.tyre is not None:
            return self.tyre.allocate(v, x, xd)
        return v if self.traction_limit is None else _clip(v, self.traction_limit)

    def step(self, t: float, x: Vector, ref: RefSample) -> Vector:
        if not self._first:
            self.d_raw = self.observer.update(x, self._u)
            d = self.d_raw if self.alpha is None else self.d_hat + self.alpha * (self.d_raw - self.d_hat)
            if self.estimate_limit is not None:
                d = _clip(d, self.estimate_limit)
            self.d_hat = d
        self._first = False
        ref = self._governed(x, ref)
        u = self.tyre_share(self.law.command(t, x, ref), x, ref.x) - self.d_hat
        if self.torque_limit is not None:
            u = _clip(u, self.torque_limit)
        self._u = u
        if self.speed_governor_time is not None:
            self._x = np.array(x, dtype=float)
            self._commands.insert(0, u.copy())
            del self._commands[_HISTORY:]
        return u
