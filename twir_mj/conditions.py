"""Conditions of a run that sit between the plant and the controller, as small composable parts.

The environment (`twir_mj.env.Environment`) composes them around a plant; each acts once per
control period and is reset at the start of a run:
- `Sensor`: what the controller reads, x_meas = x_true + bias + noise_std ⊙ N(0, I), the noise
  drawn from a numpy Generator (so the same seed gives the same run).
- `Actuator`: the command reaches the motors `latency_periods` whole periods late and is clipped
  to ±torque_limit [N·m]; the input disturbance is added after (it is external).
- `TimedEvents`: a payload added and a friction change, each at the first control instant t_k ≥ t.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twir_mj.plant_api import Plant
from twir_mj.state import NU, NX

__all__ = ["Sensor", "Actuator", "TimedEvents", "EVENT_TIME_TOL"]

Vector = NDArray[np.float64]

EVENT_TIME_TOL = 1e-12
"""An event at time t acts at the first t_k ≥ t − EVENT_TIME_TOL [s] (t_k = k T_s is rounded)."""


class Sensor:
    """Bias and Gaussian noise on the sensed paper state, per component (SI units)."""

    def __init__(self, noise_std: Vector, bias: Vector) -> None:
        self.noise_std = np.asarray(noise_std, dtype=float)
        self.bias = np.asarray(bias, dtype=float)
        self.noisy = bool(np.any(self.noise_std > 0))
        self.rng = np.random.default_rng(0)

    def reset(self, rng: np.random.Generator) -> None:
        """Draw the noise from `rng` from now on."""
        self.rng = rng

    def measure(self, x_true: Vector) -> Vector:
        """What the controller reads of the true state x_true (6,)."""
        return x_true + self.bias + (self.noise_std * self.rng.standard_normal(NX) if self.noisy else 0.0)


class Actuator:
    """Latency (whole control periods, zeros at first) and a symmetric torque limit [N·m]."""

    def __init__(self, torque_limit: float | None = None, latency_periods: int = 0) -> None:
        self.torque_limit = torque_limit
        self.latency_periods = latency_periods
        self._pending: deque[Vector] = deque()
        self.reset()

    def reset(self) -> None:
        """Nothing commanded yet: the first `latency_periods` periods apply zero torque."""
        self._pending = deque(np.zeros(NU) for _ in range(self.latency_periods))

    def __call__(self, u: Vector) -> Vector:
        """The torque the motors hold over this period when `u` is commanded now."""
        if self._pending:
            self._pending.append(np.array(u, dtype=float))
            u = self._pending.popleft()
        if self.torque_limit is not None:
            u = np.clip(u, -self.torque_limit, self.torque_limit)
        return u


@dataclass(frozen=True, slots=True)
class Payload:
    """A payload of `mass` [kg] at `height` [m] above the axle, fixed at time t [s]."""

    t: float
    mass: float
    height: float


@dataclass(frozen=True, slots=True)
class FrictionChange:
    """Wheel–floor friction becomes `friction` at time t [s]."""

    t: float
    friction: float


class TimedEvents:
    """Changes of the plant at given times, each applied once at the first t_k ≥ its time."""

    def __init__(self, payload: Payload | None = None, friction_change: FrictionChange | None = None) -> None:
        self.payload = payload
        self.friction_change = friction_change
        self._done: set[str] = set()

    def reset(self) -> None:
        self._done = set()

    def apply_due(self, plant: Plant, t: float) -> None:
        """Apply to `plant` every event due at control instant t [s] not yet applied."""
        if self.payload is not None and "payload" not in self._done and t >= self.payload.t - EVENT_TIME_TOL:
            plant.add_payload(self.payload.mass, self.payload.height)
            self._done.add("payload")
        fc = self.friction_change
        if fc is not None and "friction" not in self._done and t >= fc.t - EVENT_TIME_TOL:
            plant.set_friction(fc.friction)
            self._done.add("friction")
