"""One builder: a `Scenario` turned into its running parts, for the single and the batched path.

`PARTS` lists every part a scenario can ask for, in one table: its scenario key, whether this
scenario uses it, and whether the batched engine's arrays (`batch.fleet.ArrayFleet`) can run it.
`build_parts(scenario, plant)` builds them for one robot (`sim.environment.Environment` uses it);
the array fleet builds the parts it can run with the same builders (`reference`, `disturbance`,
`pushes`, `sensor_errors`, `actuator`); and `fast_path_reason` — which robots of a batch run as
their own Environment — is derived from the table, so a condition added here without an array
implementation is never silently ignored by the fast path. The plant and the controller of a
scenario are `sim.robot`'s (nominal vs true parameters).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.api import Plant
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.conditions import Actuator, FrictionChange, ImuSensor, Motor, Payload, Sensor, TimedEvents

__all__ = ["Part", "PARTS", "RunParts", "build_parts", "fast_path_reason", "array_parts", "sensor_errors", "actuator"]

Vector = NDArray[np.float64]


@dataclass(frozen=True)
class Part:
    """One running part a scenario can ask for."""

    key: str  # the scenario key that asks for it, e.g. "environment.slope"
    present: Callable[[Scenario], bool]  # does this scenario use it
    on_arrays: bool  # can the array fleet (batch.fleet) run it
    why: Callable[[Scenario], str] | None = None  # fast_path_reason's words (default: the key)

    def reason(self, scenario: Scenario) -> str:
        return self.why(scenario) if self.why is not None else self.key


def _always(scenario: Scenario) -> bool:
    return True


PARTS: tuple[Part, ...] = (  # order: fast_path_reason's precedence among the parts not on arrays
    Part("reference", _always, True),
    Part("disturbances", _always, True),  # input torques d(t) and pushes
    Part("sensor", _always, True),  # bias and Gaussian noise
    Part("actuator", _always, True),  # latency and torque limit
    Part("environment.slope", lambda sc: sc.environment.slope is not None, False),
    Part("environment.payload", lambda sc: sc.environment.payload is not None, False),
    Part("environment.friction_change", lambda sc: sc.environment.friction_change is not None, False),
    Part("sensor.model", lambda sc: sc.sensor.model != "ideal", False, lambda sc: f"sensor.model {sc.sensor.model}"),
    Part("actuator.motor", lambda sc: sc.actuator.motor is not None, False),
    Part("controller", _always, True),
)
"""Every running part of a scenario (see the module docstring)."""


def fast_path_reason(scenario: Scenario) -> str:
    """Why `scenario` is stepped as its own Environment in a batch instead of on arrays: the
    first part of PARTS it uses that the arrays cannot run ("" if none)."""
    for part in PARTS:
        if not part.on_arrays and part.present(scenario):
            return part.reason(scenario)
    return ""


def sensor_errors(scenario: Scenario) -> tuple[Vector, Vector]:
    """The sensor's noise standard deviations and bias (6,) each, in paper-state units."""
    return scenario.sensor.noise_std.vector().astype(float), scenario.sensor.bias.vector().astype(float)


def motor(scenario: Scenario) -> Motor | None:
    """The torque–speed line of `actuator.motor`, if the scenario has one."""
    m = scenario.actuator.motor
    return Motor(m.stall_torque, m.no_load_speed) if m is not None else None


def actuator(scenario: Scenario, with_motor: bool = True) -> Actuator:
    """The actuator: latency (whole periods), torque limit, and the motor where asked."""
    a = scenario.actuator
    return Actuator(a.torque_limit, a.latency_periods, motor(scenario) if with_motor else None)


def events(scenario: Scenario) -> TimedEvents:
    """The timed events: a payload, a friction change (at the first control instant t_k ≥ t)."""
    env = scenario.environment
    return TimedEvents(
        Payload(env.payload.t, env.payload.mass, env.payload.height) if env.payload else None,
        FrictionChange(env.friction_change.t, env.friction_change.friction) if env.friction_change else None,
    )


def imu(scenario: Scenario, plant: Plant) -> ImuSensor | None:
    """The on-board state estimate from the plant's IMU and encoders (`sensor.model: imu`),
    with the plant's wheel radius, track and g; the plant's IMU is switched on."""
    if scenario.sensor.model != "imu":
        return None
    plant.enable_imu()
    p = plant.params  # the scenario's sensor.imu (an ImuSpec) is the sensor's configuration
    return ImuSensor(scenario.sensor.imu, p.r, p.d, scenario.control_period, p.g)


@dataclass
class RunParts:
    """One robot's running parts (the controller is built apart: `sim.robot.scenario_controller`)."""

    reference: Any  # t → RefSample
    disturbance: Any  # d(t) [N·m]
    pushes: Any  # t → (F_x, F_y) [N], or None
    sensor: Sensor
    imu: ImuSensor | None
    actuator: Actuator
    events: TimedEvents


def array_parts(scenario: Scenario) -> tuple[Any, Any, Any]:
    """The parts every path builds alike: the reference, the input disturbance and the pushes."""
    return scenario.reference.build(), scenario.disturbance(), scenario.pushes()


def build_parts(scenario: Scenario, plant: Plant) -> RunParts:
    """Every running part of `scenario` for one robot on `plant` (PARTS)."""
    reference, disturbance, pushes = array_parts(scenario)
    noise_std, bias = scenario.sensor.noise_std.vector(), scenario.sensor.bias.vector()
    return RunParts(reference, disturbance, pushes, Sensor(noise_std, bias), imu(scenario, plant), actuator(scenario), events(scenario))
