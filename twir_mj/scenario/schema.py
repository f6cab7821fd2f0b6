"""Scenario files (YAML) → validated, typed objects, and the runtime pieces they describe.

A scenario names everything one run needs: the plant's parameters and perturbation, the initial
state, the reference, the controller and its gain, the input disturbances, the duration, the
control period and the seed. Unknown keys are errors. See README.md ("Scenario format").

Reading is bounded and strict (docs/reliability.md): any file gives a Scenario or one
`ScenarioError` naming the file, the key and what was expected, in one short line. The file is
read by `twir_mj.scenario.yaml_input` (size, nesting, alias expansion, duplicate keys); scalars are strict
(`duration: true` and `seed: "7"` are errors); every number is finite, and the few whose size the
program cannot hold are bounded here, each with its reason. The reference and disturbance specs
are `twir_mj.scenario.signal_specs`'s, the controller's `twir_mj.controllers.registry`'s; the error
line is worded by `twir_mj.scenario.messages`. Every name they held here is still importable here.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
from pydantic import AfterValidator, BeforeValidator, Discriminator, Field, Strict, Tag, ValidationError
from pydantic import field_validator, model_validator  # noqa: F401 - for the specs' own validators

from twir_mj.controllers.registry import CONTROLLER_KINDS, GAIN_TAGS, KIND_OPTIONS  # noqa: F401 - named here before
from twir_mj.controllers.registry import ControllerSpec, build_controller
from twir_mj.controllers.spec_base import Finite, NonNegFloat, PositiveFloat, StrictModel, StrictStr, listlike
from twir_mj.errors import ScenarioError, did_you_mean
from twir_mj.scenario.paths import absolute_paths
from twir_mj.model.params import DEFAULT_FRICTION, PAPER, PERTURBATIONS, Params, Perturbation
from twir_mj.model.state import STATE_NAMES
from twir_mj.scenario.messages import describe, first_error
from twir_mj.scenario.robot_spec import RobotFileError, RobotSpec, paper_robot, resolve_robot, rigid_body_problem, robot_value_problem
from twir_mj.scenario.messages import short as _short  # noqa: F401 - its old name here (studies.sweep.spec)
from twir_mj.scenario.signal_specs import (
    MAX_FREQUENCY,
    SCALE_MAX,
    SCALE_MIN,
    CircleSpec,
    ConstantSpec,
    DisturbanceSpec,
    FigureEightSpec,
    Frequency,
    FrequencyPair,
    Pair,
    PushSpec,
    RampSpec,
    ReferenceSpec,
    RoundedSquareSpec,
    SetpointSpec,
    SinusoidSpec,
    Scale,
    SpeedProfileSpec,
    StepSpec,
    Time,
)
from twir_mj.signals import disturbances
from twir_mj.scenario.yaml_input import display_source, one_line, read_yaml

__all__ = [
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "build_controller",
    "with_changes",
    "shortened",
    "MAX_PERIODS",
    "MAX_DURATION",
    # the specs of a scenario's parts
    "PlantSpec",
    "PerturbationScale",
    "PerturbationDelta",
    "RobotSpec",
    "InitialState",
    "StateComponents",
    "StateOffsets",
    "SensorSpec",
    "ImuSpec",
    "ActuatorSpec",
    "MotorSpec",
    "EnvironmentSpec",
    "SlopeSpec",
    "FrictionChangeSpec",
    "PayloadSpec",
    # moved to signal_specs, named here as before
    "ReferenceSpec",
    "SetpointSpec",
    "CircleSpec",
    "FigureEightSpec",
    "RoundedSquareSpec",
    "SpeedProfileSpec",
    "DisturbanceSpec",
    "SinusoidSpec",
    "ConstantSpec",
    "StepSpec",
    "RampSpec",
    "PushSpec",
    "Time",
    "Pair",
    "Scale",
    "Frequency",
    "FrequencyPair",
    "MAX_FREQUENCY",
    "SCALE_MIN",
    "SCALE_MAX",
]

MAX_PERIODS = 1_000_000
"""Most control periods in a run. Each period is one logged row of about 40 float64 (x, x_true,
x_ref, dx_ref, u, u_applied, d_true, d_hat, f_push, pos_xy, compute time, t): 10⁶ rows are about
0.3 GB preallocated, and 1000 s at the paper's 1 ms (50× the longest shipped scenario)."""
MAX_DURATION = 3600.0
"""Longest run [s]: the physics work grows with the duration, not the periods (MuJoCo steps at
≤ 0.5 ms: an hour is 7.2 million physics steps, several minutes of wall time)."""
MIN_CONTROL_PERIOD = 1e-6
"""Shortest control period [s]: the observer inverts T_s² BᵀB (eq. 24); 1 µs is 1000× the paper's rate."""
MAX_POSITION = 1e6
"""Largest |x|, |ψ| of the initial state [m, rad]: beyond, float64 resolves positions to worse
than 1e-10 m and MuJoCo's contact geometry loses digits; a run from there means nothing."""
MAX_RATE = 1e3
"""Largest initial rate [m/s, rad/s]: at the 0.5 ms physics step a wheel at 1000 rad/s turns
0.5 rad a step; anything faster overflows no sooner than it stops being a simulation."""
MAX_PAYLOAD = 1e6
"""Largest payload mass [kg] and height above the axle [m]: the payload body's inertia (m h², and
the body's new I2 = M l²/2) must stay finite; 10⁶ is far beyond any robot (a 1e308 m height
overflowed l² in the parameters, exit 1)."""
MAX_DISTURBANCES = 100
"""Most entries of `disturbances`: each is evaluated at every physics step."""
MAX_LATENCY = 100_000
"""Most periods of actuator latency: the queue of pending commands is allocated at reset."""

Position = Annotated[float, Strict(), Field(ge=-MAX_POSITION, le=MAX_POSITION, allow_inf_nan=False)]
Rate = Annotated[float, Strict(), Field(ge=-MAX_RATE, le=MAX_RATE, allow_inf_nan=False)]
Pitch = Annotated[float, Strict(), Field(gt=-math.pi / 2, lt=math.pi / 2, allow_inf_nan=False)]
"""|θ| < π/2: beyond, the robot has already fallen."""
PerturbationFactor = Annotated[float, Strict(), Field(ge=0, le=10, allow_inf_nan=False)]
"""A factor on one Δ of a named perturbation: 0 (nominal) to 10."""


class PerturbationScale(StrictModel):
    """Factors on each Δ of the named perturbation (1 = as named, 0 = nominal, 1.5 = 150 %), for
    model-uncertainty sweeps; at most 10."""

    M: PerturbationFactor = 1.0
    m: PerturbationFactor = 1.0
    l: PerturbationFactor = 1.0
    d: PerturbationFactor = 1.0
    r: PerturbationFactor = 1.0
    C: PerturbationFactor = 1.0


MAX_DELTA = 1e3
"""Largest |Δ| of an explicit perturbation [kg, m, N·m·s/rad]: a robot's own bounds
(robot_spec.MAX_MASS, MAX_LENGTH, MAX_DAMPING); the sum must still be physical (checked)."""
Delta = Annotated[float, Strict(), Field(ge=-MAX_DELTA, le=MAX_DELTA, allow_inf_nan=False)]


class PerturbationDelta(StrictModel):
    """An explicit perturbation: the Δ added to each of the robot's nominal M [kg], m [kg], l [m],
    d [m], r [m], C [N·m·s/rad] (omitted ones are 0), as the paper's case 3 does (§4, item iii)."""

    M: Delta = 0.0
    m: Delta = 0.0
    l: Delta = 0.0
    d: Delta = 0.0
    r: Delta = 0.0
    C: Delta = 0.0

    def perturbation(self) -> Perturbation:
        """As a model.params.Perturbation."""
        return Perturbation(dM=self.M, dm=self.m, dl=self.l, dd=self.d, dr=self.r, dC=self.C)


PERTURBATION_TAGS = ("tagged-union[name]", "tagged-union[delta]")
"""The tags of plant.perturbation's two forms; messages.describe drops a "tagged-union…" part from
an error's key, so an error reads plant.perturbation, or plant.perturbation.M."""


def _perturbation_form(value: Any) -> str:
    return PERTURBATION_TAGS[1] if isinstance(value, (dict, PerturbationDelta)) else PERTURBATION_TAGS[0]


def _known_perturbation(v: str) -> str:
    if v not in PERTURBATIONS:
        hint = did_you_mean(v, PERTURBATIONS)
        raise ValueError(f"expected one of {', '.join(PERTURBATIONS)}{hint}, or a mapping of Δ on M, m, l, d, r, C")
    return v


PerturbationChoice = Annotated[
    Union[
        Annotated[StrictStr, AfterValidator(_known_perturbation), Tag(PERTURBATION_TAGS[0])],
        Annotated[PerturbationDelta, Tag(PERTURBATION_TAGS[1])],
    ],
    Discriminator(_perturbation_form),
]
"""A named perturbation (none, case3) or an explicit mapping of Δ (PerturbationDelta)."""


class PlantSpec(StrictModel):
    """The true plant: the robot's nominal parameters plus a perturbation (a name, e.g. case3, or
    a mapping of Δ on M, m, l, d, r, C), each Δ scaled by perturbation_scale, and the wheel–floor
    friction coefficient of the MuJoCo plant (the analytic model never slips). Whether the sum
    is physical is checked against the scenario's robot (`parse_scenario`)."""

    perturbation: PerturbationChoice = "none"
    perturbation_scale: PerturbationScale = Field(default_factory=PerturbationScale)
    friction: PositiveFloat = DEFAULT_FRICTION

    def delta(self) -> Perturbation:
        """The perturbation's Δ as written (named or explicit), before perturbation_scale."""
        if isinstance(self.perturbation, PerturbationDelta):
            return self.perturbation.perturbation()
        return PERTURBATIONS[self.perturbation]

    def perturbation_record(self) -> str | dict[str, float]:
        """The perturbation as summary.json states it: its name, or the mapping of Δ."""
        if isinstance(self.perturbation, PerturbationDelta):
            return self.perturbation.model_dump()
        return self.perturbation

    def params(self, base: Params = PAPER) -> Params:
        """The perturbation's Δ, each scaled by perturbation_scale, added to `base` (the robot's
        nominal parameters; default the paper's). Raises ValueError if the sum is not physical."""
        delta = self.delta()
        k = self.perturbation_scale
        if k == PerturbationScale():
            return delta.apply(base)
        scaled = Perturbation(
            dM=k.M * delta.dM, dm=k.m * delta.dm, dl=k.l * delta.dl, dd=k.d * delta.dd, dr=k.r * delta.dr, dC=k.C * delta.dC
        )
        return scaled.apply(base)


class _StateVector(StrictModel):
    """A value per paper state component (eq. 4: x, θ, ψ, ẋ, θ̇, ψ̇), SI units, as the file names
    them; each subclass declares the six fields (STATE_NAMES, in that order) with their bounds."""

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        if tuple(cls.model_fields) != STATE_NAMES:
            raise TypeError(f"{cls.__name__}: expected the fields {STATE_NAMES} (got {tuple(cls.model_fields)})")

    def vector(self) -> np.ndarray:
        """The six values as a state vector, in STATE_NAMES' order."""
        return np.array([getattr(self, name) for name in STATE_NAMES])


class InitialState(_StateVector):
    """Initial paper state (eq. 4) in SI units; omitted components are zero. |θ| < π/2 (beyond,
    the robot has already fallen); |x|, |ψ| ≤ MAX_POSITION, rates ≤ MAX_RATE (see there why)."""

    x: Position = 0.0
    theta: Pitch = 0.0
    psi: Position = 0.0
    dx: Rate = 0.0
    dtheta: Rate = 0.0
    dpsi: Rate = 0.0


class StateComponents(_StateVector):
    """One value per paper state component (eq. 4), SI units; omitted components are zero."""

    x: NonNegFloat = 0.0
    theta: NonNegFloat = 0.0
    psi: NonNegFloat = 0.0
    dx: NonNegFloat = 0.0
    dtheta: NonNegFloat = 0.0
    dpsi: NonNegFloat = 0.0


class StateOffsets(_StateVector):
    """One value per paper state component (eq. 4), SI units, any sign; omitted ones are zero."""

    x: Finite = 0.0
    theta: Finite = 0.0
    psi: Finite = 0.0
    dx: Finite = 0.0
    dtheta: Finite = 0.0
    dpsi: Finite = 0.0


class ImuSpec(StrictModel):
    """The robot's IMU, encoders and firmware filters for sensor.model imu, and the configuration
    `sim.conditions.ImuSensor` runs on (`ImuConfig` there is this class; one declaration:
    gyro noise and bias [rad/s], how long the gyro is averaged at rest before release to estimate
    that bias [s] (0: never), accelerometer noise [m/s²], encoder counts per wheel turn, the
    speed's difference window [periods], the pitch and heading filters' time constants and the
    accelerometer's low-pass [s], the yaw-rate disagreement that means slip [rad/s])."""

    gyro_noise_std: NonNegFloat = 0.0015
    gyro_bias: Annotated[tuple[Finite, Finite, Finite], listlike] = (0.001, -0.001, 0.001)
    gyro_calibration_time: Annotated[NonNegFloat, Field(le=3600.0)] = 1.0
    accel_noise_std: NonNegFloat = 0.06
    encoder_counts: Annotated[int, Strict(), Field(ge=1, le=10**9)] = 4096
    speed_window: Annotated[int, Strict(), Field(ge=1, le=10_000)] = 10
    pitch_time_constant: PositiveFloat = 0.5
    heading_time_constant: PositiveFloat = 30.0
    accel_time_constant: PositiveFloat = 0.02
    slip_rate: PositiveFloat = 0.5


class SensorSpec(StrictModel):
    """Measurement errors added to the sensed state once per control period (what the controller
    reads): a constant bias plus Gaussian noise of standard deviation noise_std, drawn from
    numpy.random.default_rng(seed). Fall detection uses the true state. `model`: ideal (the
    model's exact state: the paper's idealisation) or imu (estimated on board from `imu`'s
    sensors, MuJoCo only; bias and noise_std are then added to that estimate)."""

    noise_std: StateComponents = StateComponents()
    bias: StateOffsets = StateOffsets()
    model: Literal["ideal", "imu"] = "ideal"
    imu: ImuSpec = ImuSpec()


class MotorSpec(StrictModel):
    """A geared DC motor per wheel (conditions.Motor), at the wheel: stall torque [N·m] and
    no-load speed [rad/s] at full voltage; the torque available driving falls linearly to zero
    at the no-load speed (back-EMF), braking it is the stall torque (the driver's current limit)."""

    stall_torque: PositiveFloat
    no_load_speed: PositiveFloat


class ActuatorSpec(StrictModel):
    """The wheel motors: the command reaches them latency_periods whole control periods late, is
    bounded by the motor's torque–speed line (`motor`, none by default) at the wheels' speeds of
    the instant and clipped to ±torque_limit [N·m] (per control period; the input disturbance is
    added after, it is external). The controller's observer is told the torque actually applied."""

    torque_limit: Optional[PositiveFloat] = None
    latency_periods: Annotated[int, Strict(), Field(ge=0, le=MAX_LATENCY)] = 0
    motor: Optional[MotorSpec] = None


class SlopeSpec(StrictModel):
    """Inclined floor: `angle` [rad], uphill towards world heading `direction` [rad] (whole run)."""

    angle: Annotated[float, Strict(), Field(gt=-math.pi / 4, lt=math.pi / 4, allow_inf_nan=False)]
    direction: Finite = 0.0


class FrictionChangeSpec(StrictModel):
    """Wheel–floor friction becomes `friction` at the first control instant t_k ≥ t [s] (MuJoCo only)."""

    t: Time
    friction: PositiveFloat


class PayloadSpec(StrictModel):
    """A payload of `mass` [kg] fixed at `height` [m] above the axle at the first t_k ≥ t [s]."""

    t: Time = 0.0
    mass: Annotated[PositiveFloat, Field(le=MAX_PAYLOAD)]
    height: Annotated[PositiveFloat, Field(le=MAX_PAYLOAD)]


class EnvironmentSpec(StrictModel):
    """The floor and the body: a slope (whole run), a friction change, a payload (each at a time)."""

    slope: Optional[SlopeSpec] = None
    friction_change: Optional[FrictionChangeSpec] = None
    payload: Optional[PayloadSpec] = None


def _robot_value(value: Any) -> Any:
    """`robot:` as written → a RobotSpec: a shipped name or a file is read (robot_spec.resolve_robot);
    a mapping is validated as an inline robot."""
    problem = robot_value_problem(value)
    if problem:
        raise ValueError(problem)
    return resolve_robot(value)


class Scenario(StrictModel):
    """One closed-loop run, as written in a scenario file. `robot`: a shipped robot's name (paper,
    the default), a robot file or an inline mapping (`twir_mj.scenario.robot_spec`)."""

    name: StrictStr
    description: StrictStr = ""
    duration: Annotated[PositiveFloat, Field(le=MAX_DURATION)]  # [s]
    control_period: Annotated[PositiveFloat, Field(ge=MIN_CONTROL_PERIOD)] = 0.001  # T_s [s]
    # numpy's default_rng takes any non-negative int; 64 bits keep it exact in summary.json readers
    seed: Annotated[int, Strict(), Field(ge=0, lt=2**64)] = 0
    robot: Annotated[RobotSpec, BeforeValidator(_robot_value)] = Field(default_factory=paper_robot)
    plant: PlantSpec = PlantSpec()
    initial_state: InitialState = InitialState()
    reference: ReferenceSpec
    controller: ControllerSpec
    disturbances: Annotated[tuple[DisturbanceSpec, ...], listlike, Field(max_length=MAX_DISTURBANCES)] = ()
    sensor: SensorSpec = SensorSpec()
    actuator: ActuatorSpec = ActuatorSpec()
    environment: EnvironmentSpec = EnvironmentSpec()

    @property
    def steps(self) -> int:
        """Number of control periods in the run."""
        return max(1, round(self.duration / self.control_period))

    def disturbance(self) -> disturbances.Disturbance:
        """The input torque disturbance d(t) (pushes excluded: they are forces, see pushes())."""
        return disturbances.Sum(tuple(d.build() for d in self.disturbances if not isinstance(d, PushSpec)))

    def pushes(self) -> disturbances.PushSum | None:
        """The pushes on the body, or None when there are none."""
        parts = tuple(d.build() for d in self.disturbances if isinstance(d, PushSpec))
        return disturbances.PushSum(parts) if parts else None


def parse_scenario(data: Any, source: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Validate a mapping (parsed YAML) into a Scenario. Raises ScenarioError."""
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "expected a mapping of keys to values")
    data = {"name": default_name} | data
    try:
        scenario = Scenario.model_validate(data, context={"source": source})  # a python controller's build errors name it
    except RobotFileError as exc:  # the robot file's own error: it names that file
        raise exc.error from None
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        key, msg = describe(first_error(errors), errors, Scenario)
        raise ScenarioError(source, one_line(key, 80), one_line(msg)) from None
    periods = scenario.duration / scenario.control_period  # ≤ MAX_DURATION / MIN_CONTROL_PERIOD: finite
    if periods > MAX_PERIODS + 0.5:
        raise ScenarioError(
            source, "duration", f"expected at most {MAX_PERIODS} control periods (got {periods:.6g} = duration / control_period)"
        )
    n = round(periods)
    if abs(n * scenario.control_period - scenario.duration) > 1e-9 * max(1.0, scenario.duration):
        raise ScenarioError(source, "duration", "expected a whole number of control periods")
    if n < 1:  # 1e-9 s is 0 periods within the tolerance above: a run of no period at all
        raise ScenarioError(source, "duration", f"expected at least one control period ({scenario.control_period:g} s)")
    _check_true_plant(scenario, source)
    return scenario


def _check_true_plant(scenario: Scenario, source: str) -> None:
    """The robot with its (scaled) perturbation is still a physical robot (a described robot's
    only: an MJCF robot's parameters are known once its model is read, `twir_mj.sim.robot`)."""
    if scenario.robot.kind != "parameters":
        return
    plant = scenario.plant
    key = "plant.perturbation_scale" if plant.perturbation_scale != PerturbationScale() else "plant.perturbation"
    try:
        true = plant.params(scenario.robot.params())
    except ValueError as exc:  # a Δ that makes a parameter non-physical
        raise ScenarioError(source, key, f"expected parameters that stay physical on robot {scenario.robot.label} ({exc})") from None
    problem = rigid_body_problem(true)
    if problem:
        raise ScenarioError(source, key, f"expected a perturbed robot that is still rigid bodies ({problem})")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. Raises ScenarioError (unreadable, bad YAML, bad value).

    The file is read within bounds (twir_mj.scenario.yaml_input: a regular file of at most 256 KiB, UTF-8,
    one YAML document, no duplicate key, at most 20,000 values and 32 levels, aliases expanded)."""
    path = Path(path)
    data = absolute_paths(read_yaml(path), path.parent)
    return parse_scenario(data, display_source(path), default_name=path.stem)


def with_changes(scenario: Scenario, source: str = "<edited scenario>", **updates: Any) -> Scenario:
    """A copy of `scenario` with top-level keys replaced, validated like a file (ScenarioError).

    Use this instead of `model_copy(update=…)`, which skips validation.
    """
    data = scenario.model_dump(mode="python", exclude_unset=True, round_trip=True) | {"name": scenario.name}
    data |= updates
    return parse_scenario(data, source, default_name=scenario.name)


def shortened(scenario: Scenario, duration: float, option: str = "duration") -> Scenario:
    """The first `duration` [s] of `scenario` (no longer than it); `option` names the flag in errors."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ScenarioError(option, "(value)", f"expected a positive number of seconds (got {duration!r})")
    duration = min(float(duration), scenario.duration)
    n = round(duration / scenario.control_period)
    if n < 1 or abs(n * scenario.control_period - duration) > 1e-9 * max(1.0, duration):
        raise ScenarioError(option, "(value)", f"expected a whole number of control periods (got {duration!r})")
    return with_changes(scenario, f"{scenario.name} ({option} {duration:g})", duration=duration)
