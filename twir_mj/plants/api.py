"""What the closed loop needs from a plant: the `Plant` interface, its input signals and names.

Both plants (`twir_mj.plants.mujoco_plant.MujocoPlant`, `twir_mj.plants.analytic.AnalyticPlant`) take,
over one control period, a held torque command u [N·m] plus an input disturbance d(t) [N·m]
the controller does not see, and an optional horizontal push on the body; they report the paper
state afterwards. `BatchPlant` is what the batched engine's n-robot plants have in common, and
MUJOCO_ENGINES names the MuJoCo ones. This module imports neither MuJoCo nor a plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import BadInput, ScenarioError
from twir_mj.model.params import DEFAULT_FRICTION, Params

if TYPE_CHECKING:
    from twir_mj.scenario.schema import Scenario

__all__ = ["Plant", "DisturbanceFn", "PushFn", "ConditionError", "payload_params", "zero_disturbance", "PLANTS",
           "PlantCaps", "PLANT_CAPS", "check_plant_conditions", "BatchPlant", "MUJOCO_ENGINES",
           "CONTACT_NORMAL", "CONTACT_TANGENTIAL", "CONTACT_SLIDING"]

Vector = NDArray[np.float64]
Rows = NDArray[np.intp]

DisturbanceFn = Callable[[float], Vector]
"""Input disturbance at time t [s] → [d_L, d_R] [N·m], added to the wheel torques."""

PushFn = Callable[[float], Vector]
"""Horizontal force on the body at time t [s] → world (F_x, F_y) [N], at the body's CoM."""

PLANTS = ("mujoco", "analytic")
"""Plant names, the same in code (`twir_mj.plants.make_plant`) and on the command line."""

CONTACT_NORMAL, CONTACT_TANGENTIAL, CONTACT_SLIDING = 0, 1, 2
"""Columns of a wheel's row of `Plant.contact_forces`: normal force [N], |tangential| force [N],
sliding speed of the wheel's material point at the contact on the floor [m/s]."""

MUJOCO_ENGINES = ("batch", "pool")
"""The batched engine's MuJoCo engines (`twir_mj.plants.mujoco_batch.ENGINES`): "batch"
(`MujocoBatch`, on `mujoco.batch.Batch`) and "pool" (`MujocoPoolBatch`, a thread pool); named here
so that the analytic path reads them without importing MuJoCo."""


@dataclass(frozen=True)
class PlantCaps:
    """What a plant can represent (the `Plant` attributes of the same names)."""

    can_slip: bool
    measures_contact: bool
    has_imu: bool


PLANT_CAPS = {
    "mujoco": PlantCaps(can_slip=True, measures_contact=True, has_imu=True),
    "analytic": PlantCaps(can_slip=False, measures_contact=False, has_imu=False),
}
"""Each plant's capabilities by name, known without building it (so without loading MuJoCo);
tests/test_plant_conditions.py checks them against the plant classes."""


def check_plant_conditions(scenario: "Scenario", plant: "str | Plant | PlantCaps", label: str | None = None) -> None:
    """Every rule "this plant cannot represent that condition of the scenario", in one place (the
    closed loop, `twir_mj.sim.environment.Environment`, and a sweep's up-front validation both call it):

    - environment.friction_change on a plant that never slips;
    - sensor.model imu on a plant without an IMU;
    - plant.friction written in the scenario (pydantic's `model_fields_set`: every scenario has a
      default) on a plant that never slips: the run would ignore it, a silently wrong result. A
      friction equal to the default (DEFAULT_FRICTION) is accepted: it is what every resolved
      scenario.yaml writes back (`twir run DIR/scenario.yaml` must rerun an analytic run), and it
      changes nothing.

    `plant`: a plant's name (PLANTS), a built plant or its capabilities; `label` names it in the
    message (default: its name, or its class's). An unknown name is left to `make_plant`.
    Raises ScenarioError (source: the scenario's name) naming the scenario key at fault.
    """
    if isinstance(plant, str):
        caps = PLANT_CAPS.get(plant)
        if caps is None:
            return
        label = label or plant
    elif isinstance(plant, PlantCaps):
        caps, label = plant, label or "this"
    else:
        caps = PlantCaps(bool(plant.can_slip), bool(plant.measures_contact), bool(plant.has_imu))
        label = label or type(plant).__name__
    env = scenario.environment
    if env.friction_change is not None and not caps.can_slip:
        raise ScenarioError(scenario.name, "environment.friction_change",
                            f"expected --plant mujoco (the {label} plant never slips)")
    if scenario.sensor.model == "imu" and not caps.has_imu:
        raise ScenarioError(scenario.name, "sensor.model", f"expected --plant mujoco for imu (the {label} plant has no IMU)")
    friction = scenario.plant.friction
    if "friction" in scenario.plant.model_fields_set and friction != DEFAULT_FRICTION and not caps.can_slip:
        raise ScenarioError(scenario.name, "plant.friction", f"expected --plant mujoco, or no friction (the {label} "
                            f"plant never slips: a friction of {friction:g} would change nothing)")


class ConditionError(BadInput):
    """A condition (friction change, …) this plant cannot represent; says which plant can (exit 2)."""


def zero_disturbance(t: float) -> Vector:
    """d(t) = 0 [N·m], as an array (a `DisturbanceFn` for `Plant.advance`); not to be confused with
    `twir_mj.signals.disturbances.no_disturbance`, the plants' cached (d_L, d_R) sampler before use."""
    return np.zeros(2)


def payload_params(p: Params, mass: float, height: float) -> Params:
    """The body with a payload of `mass` [kg] at `height` [m] above the axle: the paper's body of
    mass M + m_p with CoM at (M l + m_p h)/(M + m_p) (derived inertias follow from M and l;
    explicit ones scale with the mass, `Params.changed`)."""
    M = p.M + mass
    return p.changed(M=M, l=(p.M * p.l + mass * height) / M)


class Plant(Protocol):
    """Everything the closed loop (`twir_mj.sim.environment.Environment`) uses of a plant."""

    params: Params
    """The plant's true parameters (a payload changes them); never shown to a controller."""
    failure_reason: str
    """Why the state stopped being finite (e.g. MuJoCo's warning), "" while it is."""
    can_slip: bool
    """Whether wheel–floor friction is modelled (so a friction change means something)."""
    measures_contact: bool
    """Whether `contact_forces` measures the wheels' contact forces (MuJoCo) or has none (analytic)."""
    has_imu: bool
    """Whether the plant can read an IMU and wheel encoders (`enable_imu`, `imu_reading`)."""
    steps_physics: bool
    """Whether the plant steps a physics engine in `physics_steps(period)` fixed steps of
    `timestep` whose d(t) and pushes `advance(..., inputs=)` takes as tables (MuJoCo), or
    integrates the model itself (analytic: RK4 stages)."""

    def reset(self, x0: Vector) -> None:
        """Place the robot at paper state x0 (rolling without slip) at t = 0, on a level floor."""

    def sense(self) -> Vector:
        """The current paper state [x, θ, ψ, ẋ, θ̇, ψ̇], shape (6,); NaN once diverged."""

    def position_xy(self) -> Vector:
        """World position of the axle midpoint on the floor [m], shape (2,)."""

    def advance(
        self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float, push: PushFn | None = None
    ) -> None:
        """Hold torque u over [t0, t0 + duration], adding disturbance(t) to it and pushing with push(t)."""

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""

    def set_friction(self, mu: float) -> None:
        """Wheel–floor sliding friction from now on; ConditionError where `can_slip` is False."""

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload of `mass` [kg] at `height` [m] above the axle from now on (payload_params)."""

    def contact_forces(self) -> Vector:
        """Each wheel's normal and |tangential| contact force [N] and sliding speed [m/s], shape
        (2, 3) (columns CONTACT_NORMAL, CONTACT_TANGENTIAL, CONTACT_SLIDING); ConditionError where
        `measures_contact` is False."""
        ...

    def enable_imu(self) -> None:
        """Read the IMU from now on; ConditionError where `has_imu` is False."""

    def imu_reading(self) -> tuple[Vector, Vector, Vector]:
        """Accelerometer [m/s²] (3,), gyro [rad/s] (3,), wheel hinge angles [rad] (2,)."""
        ...


@runtime_checkable
class BatchPlant(Protocol):
    """n robots' plants advanced together, what the batched engine's array fleet
    (`twir_mj.batch.fleet.ArrayFleet`) uses of them and nothing else: `AnalyticBatch`
    (`twir_mj.plants.analytic_batch`), `MujocoBatch` and `MujocoPoolBatch` (`twir_mj.plants.mujoco_batch`).

    rows: sorted robot indices (m,), each at most once, or a slice for all. A batch is built from
    its robots' single plants reset to their initial states (how is each plant's own); from then on
    `sense` gives each robot's state, after its reset or its last period. What stays each plant's
    own is the layout of the period's input tables given to `advance` (`sim.tables.BlockTables`):
    the analytic batch's (substeps, STAGES, 2, n), the input disturbance and pushes at the RK4
    stages' times; the MuJoCo batches' (n, substeps, 2), at each physics step.
    """

    n: int
    """Robots, numbered 0 … n − 1."""

    measures_contact: bool
    """Whether `contacts` measures anything (MuJoCo) or writes NaN (analytic): the fleet logs
    contact forces only where it does."""

    def advance(self, rows: Rows, u: Any, d: Any, push: Any, pushed: Any) -> Rows | list[int]:
        """Hold the torques u (m, 2) [N·m] on robots `rows` over one control period, with the
        period's input disturbance d and pushes push (None: none this period) for every robot in
        the plant's table layout (class docstring), the pushes acting on the robots `pushed` (n,)
        bool only. Returns the robots of `rows` that cannot go on (a state no longer finite, a
        MuJoCo warning that changed the simulation or a MuJoCo error), in increasing order: the
        engine re-runs each alone, where the single plant says why."""
        ...

    def sense(self, rows: Rows | slice, x_out: Any, xy_out: Any) -> None:
        """Robots `rows`' paper state (m, 6) and axle position on the floor (m, 2) [m] into x_out
        and xy_out: after their reset, or after their last period that `advance` did not return."""
        ...

    def contacts(self, rows: Rows | slice, out: Any) -> None:
        """Robots `rows`' wheel contacts at the last physics step into out (m, 2, 3): per wheel
        (L, R) normal, |tangential| [N] and sliding speed [m/s], as `Plant.contact_forces`; NaN
        where `measures_contact` is False."""
        ...

    def close(self) -> None:
        """Release what the batch runs on (threads); nothing else is called after."""
        ...
