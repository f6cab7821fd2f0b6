"""Scenario files (YAML) → validated, typed objects, and the runtime pieces they describe.

A scenario names everything one run needs: the plant's parameters and perturbation, the initial
state, the reference, the controller and its gain, the input disturbances, the duration, the
control period and the seed. Unknown keys are errors. See README.md ("Scenario format").

Reading is bounded and strict (docs/reliability.md): any file gives a Scenario or one
`ScenarioError` naming the file, the key and what was expected, in one short line. The file is
read by `twir_mj.scenario.yaml_input` (size, nesting, alias expansion, duplicate keys); scalars are strict
(`duration: true` and `seed: "7"` are errors); every number is finite, and the few whose size the
program cannot hold are bounded here, each with its reason.
"""

from __future__ import annotations

import math
import re
import reprlib
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator, model_validator

from twir_mj.signals import disturbances
from twir_mj.signals import references
from twir_mj.controllers.registry import (
    CONTROLLER_KINDS,
    GAIN_TAGS,
    KIND_OPTIONS,
    ControllerSpec,
    Finite,
    NonNegFloat,
    PositiveFloat,
    StrictStr,
    build_controller,
    listlike,
)
from twir_mj.errors import ScenarioError, did_you_mean
from twir_mj.model.params import DEFAULT_FRICTION, PAPER, PERTURBATIONS, Params, Perturbation, perturbed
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
]

Pair = Annotated[tuple[Finite, Finite], listlike]
Time = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False)]  # [s] an event's time; finite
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
MAX_FREQUENCY = 1e6
"""Largest |frequency| [rad/s] and |phase| [rad] of a sinusoid: sin(ω t + φ) must stay finite
(math.sin(inf) raises) for t ≤ MAX_DURATION; 10⁶ rad/s is far beyond the physics step's Nyquist."""
SCALE_MIN, SCALE_MAX = 1e-6, 1e6
"""Bounds of the reference shapes' scales that are divided by or squared (a figure-eight's
period, a speed profile's distance, speed and acceleration): inside, ω², t_a² stay finite."""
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
Scale = Annotated[float, Strict(), Field(ge=SCALE_MIN, le=SCALE_MAX, allow_inf_nan=False)]
Frequency = Annotated[float, Strict(), Field(ge=-MAX_FREQUENCY, le=MAX_FREQUENCY, allow_inf_nan=False)]
FrequencyPair = Annotated[tuple[Frequency, Frequency], listlike]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PlantSpec(_Strict):
    """Plant parameters: the paper's nominal set plus a named perturbation (e.g. case3), and the
    wheel–floor friction coefficient of the MuJoCo plant (the analytic model never slips)."""

    perturbation: StrictStr = "none"
    perturbation_scale: "PerturbationScale" = Field(default_factory=lambda: PerturbationScale())
    friction: PositiveFloat = DEFAULT_FRICTION

    @field_validator("perturbation")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in PERTURBATIONS:
            raise ValueError(f"expected one of {', '.join(PERTURBATIONS)}")
        return v

    @model_validator(mode="after")
    def _physical(self) -> "PlantSpec":
        try:
            self.params()
        except ValueError as exc:  # a scaled Δ that makes a parameter non-physical
            raise ValueError(f"perturbation_scale: expected parameters that stay physical ({exc})") from None
        return self

    def params(self) -> Params:
        """The named perturbation's Δ, each scaled by perturbation_scale, added to the paper's set."""
        delta = PERTURBATIONS[self.perturbation]
        k = self.perturbation_scale
        if k == PerturbationScale():
            return perturbed(self.perturbation)
        scaled = Perturbation(
            dM=k.M * delta.dM, dm=k.m * delta.dm, dl=k.l * delta.dl, dd=k.d * delta.dd, dr=k.r * delta.dr, dC=k.C * delta.dC
        )
        return scaled.apply(PAPER)


PerturbationFactor = Annotated[float, Strict(), Field(ge=0, le=10, allow_inf_nan=False)]


class PerturbationScale(_Strict):
    """Factors on each Δ of the named perturbation (1 = as named, 0 = nominal, 1.5 = 150 %), for
    model-uncertainty sweeps; at most 10."""

    M: PerturbationFactor = 1.0
    m: PerturbationFactor = 1.0
    l: PerturbationFactor = 1.0
    d: PerturbationFactor = 1.0
    r: PerturbationFactor = 1.0
    C: PerturbationFactor = 1.0


PlantSpec.model_rebuild()


class InitialState(_Strict):
    """Initial paper state (eq. 4) in SI units; omitted components are zero. |θ| < π/2 (beyond,
    the robot has already fallen); |x|, |ψ| ≤ MAX_POSITION, rates ≤ MAX_RATE (see there why)."""

    x: Position = 0.0
    theta: Annotated[float, Strict(), Field(gt=-math.pi / 2, lt=math.pi / 2, allow_inf_nan=False)] = 0.0
    psi: Position = 0.0
    dx: Rate = 0.0
    dtheta: Rate = 0.0
    dpsi: Rate = 0.0

    def vector(self) -> np.ndarray:
        return np.array([self.x, self.theta, self.psi, self.dx, self.dtheta, self.dpsi])


class SetpointSpec(_Strict):
    kind: Literal["setpoint"]
    x: Finite = 0.0
    theta: Finite = 0.0
    psi: Finite = 0.0

    def build(self) -> references.Reference:
        return references.Setpoint(self.x, self.theta, self.psi)


class CircleSpec(_Strict):
    kind: Literal["circle"]
    speed: Finite = 1.125  # [m/s]
    yaw_rate: Finite = 0.25  # [rad/s]
    psi0: Finite = math.pi / 2  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.Circle(self.speed, self.yaw_rate, self.psi0, self.x0)


class SinusoidSpec(_Strict):
    kind: Literal["sinusoid"]
    amplitude: Pair  # [N·m]
    frequency: FrequencyPair  # [rad/s]
    phase: FrequencyPair = (0.0, 0.0)  # [rad]
    offset: Pair = (0.0, 0.0)  # [N·m]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Sinusoid(self.amplitude, self.frequency, self.phase, self.offset)


class ConstantSpec(_Strict):
    kind: Literal["constant"]
    value: Pair  # [N·m]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Constant(self.value)


class _SwitchedOff(_Strict):
    """A condition on over [t_on, t_off): t_off, when given, comes after t_on."""

    @model_validator(mode="after")
    def _on_before_off(self) -> Any:
        t_on, t_off = getattr(self, "t_on"), getattr(self, "t_off")
        if not t_on < t_off:
            raise ValueError(f"t_off: expected a time after t_on = {t_on:g} s (got {t_off!r})")
        return self


class StepSpec(_SwitchedOff):
    """A torque switched on at t_on and off at t_off > t_on (never, when t_off is not given)."""

    kind: Literal["step"]
    value: Pair  # [N·m]
    t_on: Time = 0.0  # [s]
    t_off: Annotated[Time, Field(gt=0)] = math.inf  # [s]; the default (never) is the only infinite time

    def build(self) -> disturbances.Disturbance:
        return disturbances.Step(self.value, self.t_on, self.t_off)


class RampSpec(_SwitchedOff):
    """Input torque rising linearly from 0 at t_on to `value` at t_on + rise_time (per physics step)."""

    kind: Literal["ramp"]
    value: Pair  # [N·m]
    t_on: Time = 0.0  # [s]
    rise_time: PositiveFloat = 1.0  # [s]
    t_off: Annotated[Time, Field(gt=0)] = math.inf  # [s]; the default (never) is the only infinite time

    def build(self) -> disturbances.Disturbance:
        return disturbances.Ramp(self.value, self.t_on, self.rise_time, self.t_off)


class PushSpec(_Strict):
    """Horizontal force on the body's CoM, world frame (F_x, F_y) [N], over [t_on, t_on + duration)
    (per physics step). Logged as f_push; not part of d_true (which is an input torque)."""

    kind: Literal["push"]
    force: Pair  # [N]
    t_on: Time = 0.0  # [s]
    duration: PositiveFloat = 0.05  # [s]

    def build(self) -> disturbances.Push:
        return disturbances.Push(self.force, self.t_on, self.duration)


DisturbanceSpec = Annotated[
    Union[SinusoidSpec, ConstantSpec, StepSpec, RampSpec, PushSpec], Field(discriminator="kind")
]


class StateComponents(_Strict):
    """One value per paper state component (eq. 4), SI units; omitted components are zero."""

    x: NonNegFloat = 0.0
    theta: NonNegFloat = 0.0
    psi: NonNegFloat = 0.0
    dx: NonNegFloat = 0.0
    dtheta: NonNegFloat = 0.0
    dpsi: NonNegFloat = 0.0

    def vector(self) -> np.ndarray:
        return np.array([self.x, self.theta, self.psi, self.dx, self.dtheta, self.dpsi])


class StateOffsets(_Strict):
    """One value per paper state component (eq. 4), SI units, any sign; omitted ones are zero."""

    x: Finite = 0.0
    theta: Finite = 0.0
    psi: Finite = 0.0
    dx: Finite = 0.0
    dtheta: Finite = 0.0
    dpsi: Finite = 0.0

    def vector(self) -> np.ndarray:
        return np.array([self.x, self.theta, self.psi, self.dx, self.dtheta, self.dpsi])


class ImuSpec(_Strict):
    """The robot's IMU, encoders and firmware filters for sensor.model imu (conditions.ImuConfig:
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


class SensorSpec(_Strict):
    """Measurement errors added to the sensed state once per control period (what the controller
    reads): a constant bias plus Gaussian noise of standard deviation noise_std, drawn from
    numpy.random.default_rng(seed). Fall detection uses the true state. `model`: ideal (the
    model's exact state: the paper's idealisation) or imu (estimated on board from `imu`'s
    sensors, MuJoCo only; bias and noise_std are then added to that estimate)."""

    noise_std: StateComponents = StateComponents()
    bias: StateOffsets = StateOffsets()
    model: Literal["ideal", "imu"] = "ideal"
    imu: ImuSpec = ImuSpec()


class MotorSpec(_Strict):
    """A geared DC motor per wheel (conditions.Motor), at the wheel: stall torque [N·m] and
    no-load speed [rad/s] at full voltage; the torque available driving falls linearly to zero
    at the no-load speed (back-EMF), braking it is the stall torque (the driver's current limit)."""

    stall_torque: PositiveFloat
    no_load_speed: PositiveFloat


class ActuatorSpec(_Strict):
    """The wheel motors: the command reaches them latency_periods whole control periods late, is
    bounded by the motor's torque–speed line (`motor`, none by default) at the wheels' speeds of
    the instant and clipped to ±torque_limit [N·m] (per control period; the input disturbance is
    added after, it is external). The controller's observer is told the torque actually applied."""

    torque_limit: Optional[PositiveFloat] = None
    latency_periods: Annotated[int, Strict(), Field(ge=0, le=MAX_LATENCY)] = 0
    motor: Optional[MotorSpec] = None


class SlopeSpec(_Strict):
    """Inclined floor: `angle` [rad], uphill towards world heading `direction` [rad] (whole run)."""

    angle: Annotated[float, Strict(), Field(gt=-math.pi / 4, lt=math.pi / 4, allow_inf_nan=False)]
    direction: Finite = 0.0


class FrictionChangeSpec(_Strict):
    """Wheel–floor friction becomes `friction` at the first control instant t_k ≥ t [s] (MuJoCo only)."""

    t: Time
    friction: PositiveFloat


class PayloadSpec(_Strict):
    """A payload of `mass` [kg] fixed at `height` [m] above the axle at the first t_k ≥ t [s]."""

    t: Time = 0.0
    mass: Annotated[PositiveFloat, Field(le=MAX_PAYLOAD)]
    height: Annotated[PositiveFloat, Field(le=MAX_PAYLOAD)]


class EnvironmentSpec(_Strict):
    slope: Optional[SlopeSpec] = None
    friction_change: Optional[FrictionChangeSpec] = None
    payload: Optional[PayloadSpec] = None
class FigureEightSpec(_Strict):
    """Figure-eight: ψ_d = ψ0 + amplitude sin(2π t/period), x_d = x0 + speed t (references.FigureEight)."""

    kind: Literal["figure_eight"]
    speed: Finite = 0.5  # [m/s]
    period: Scale = 20.0  # [s]
    amplitude: Finite = references.J0_FIRST_ZERO  # [rad]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.FigureEight(self.speed, self.period, self.amplitude, self.psi0, self.x0)


class RoundedSquareSpec(_Strict):
    """Square of sides `side` joined by quarter circles of `radius`, at `speed` (references.RoundedSquare)."""

    kind: Literal["rounded_square"]
    speed: Finite = 0.5  # [m/s]
    side: PositiveFloat = 1.0  # [m]
    radius: PositiveFloat = 0.3  # [m]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.RoundedSquare(self.speed, self.side, self.radius, self.psi0, self.x0)


class SpeedProfileSpec(_Strict):
    """Straight run with a trapezoidal speed profile (references.SpeedProfile)."""

    kind: Literal["speed_profile"]
    distance: Scale = 2.0  # [m]
    max_speed: Scale = 0.5  # [m/s]
    max_accel: Scale = 0.5  # [m/s²]
    t_start: Time = 0.0  # [s]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.SpeedProfile(self.distance, self.max_speed, self.max_accel, self.t_start, self.psi0, self.x0)


ReferenceSpec = Annotated[
    Union[SetpointSpec, CircleSpec, FigureEightSpec, RoundedSquareSpec, SpeedProfileSpec], Field(discriminator="kind")
]


class Scenario(_Strict):
    """One closed-loop run, as written in a scenario file."""

    name: StrictStr
    description: StrictStr = ""
    duration: Annotated[PositiveFloat, Field(le=MAX_DURATION)]  # [s]
    control_period: Annotated[PositiveFloat, Field(ge=MIN_CONTROL_PERIOD)] = 0.001  # T_s [s]
    # numpy's default_rng takes any non-negative int; 64 bits keep it exact in summary.json readers
    seed: Annotated[int, Strict(), Field(ge=0, lt=2**64)] = 0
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


def _key_part(part: Any) -> str:
    """One step of an error's location as the key shows it: a short printable key as it is."""
    if isinstance(part, int) and not isinstance(part, bool):
        return str(part) if abs(part) < 10**12 else _short(part, 20)
    text = part if isinstance(part, str) else _short(part, 40)
    return text if len(text) <= 40 and text.isprintable() else _short(text, 40)


def _model_keys(model: Any, seen: set[int] | None = None) -> set[str]:
    """Every key any model reachable from `model` (a pydantic model class) accepts."""
    seen = set() if seen is None else seen
    keys: set[str] = set()

    def walk(tp: Any) -> None:
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            if id(tp) in seen:
                return
            seen.add(id(tp))
            for name, f in tp.model_fields.items():
                keys.add(f.alias or name)
                walk(f.annotation)
        for arg in typing.get_args(tp):
            walk(arg)

    walk(model)
    return keys


_VOCABULARY: set[str] = set()


def _unknown_key_hint(err: dict[str, Any], errors: list[dict[str, Any]]) -> str:
    """A suggestion for an unknown key: a required key missing beside it first, else any key of the schema."""
    loc = err["loc"]
    word = loc[-1] if loc and isinstance(loc[-1], str) else None
    if word is None:
        return ""
    siblings = [e["loc"][-1] for e in errors if e["type"] == "missing" and tuple(e["loc"][:-1]) == tuple(loc[:-1])]
    hint = did_you_mean(word, [k for k in siblings if isinstance(k, str)])
    if hint:
        return hint
    if not _VOCABULARY:
        _VOCABULARY.update(_model_keys(Scenario))
    return did_you_mean(word, _VOCABULARY)


def _first_error(errors: list[dict[str, Any]]) -> dict[str, Any]:
    """The error to report: an unknown key before a missing one (a typo explains the missing key)."""
    for err in errors:
        if err["type"] == "extra_forbidden":
            return err
    return errors[0]


def _describe(err: dict[str, Any], errors: list[dict[str, Any]] | None = None) -> tuple[str, str]:
    """(key, what was expected) of pydantic's first error, in the file's own terms."""
    loc = [
        p
        for p in err["loc"]
        if not (isinstance(p, str) and (p.startswith(("function-", "tagged-union")) or p in GAIN_TAGS))
    ]
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a list too short for a tuple
        msg = f"too few values: expected an item at index {loc.pop()}"
    if len(loc) >= 2 and loc[0] == "controller" and isinstance(loc[1], str) and loc[1] in CONTROLLER_KINDS:
        kind = str(loc.pop(1))  # the union's tag: the file says it as controller.kind
        if (
            err["type"] == "extra_forbidden"
            and len(loc) == 2
            and isinstance(loc[1], str)
            and any(loc[1] in o for o in KIND_OPTIONS.values())
        ):
            own = ", ".join(KIND_OPTIONS[kind]) or "none"
            return f"controller.{loc[1]}", f"not an option of controller kind {kind!r} (its options: {own})"
        if err["type"] == "extra_forbidden" and len(loc) == 2 and isinstance(loc[1], str):
            hint = did_you_mean(loc[1], KIND_OPTIONS[kind])
            return f"controller.{loc[1]}", f"unknown key{hint or f' (the options of {kind!r}: ' + (', '.join(KIND_OPTIONS[kind]) or 'none') + ')'}"
    key = ".".join(_key_part(p) for p in loc)
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        ctx = err.get("ctx") or {}
        where = f"{key}.kind" if key else "kind"
        if "tag" not in ctx:
            return where, "expected a kind (required)"
        expected = str(ctx.get("expected_tags", "")).replace(chr(39), "")
        tags = [t.strip() for t in expected.split(",")]
        hint = did_you_mean(ctx["tag"], tags) if isinstance(ctx["tag"], str) else ""
        if hint:  # the suggestion first: a long list of kinds is cut at the line's end
            return where, f"got {_short(ctx['tag'])}{hint}; expected one of {expected}"
        return where, f"expected one of {expected} (got {_short(ctx['tag'])})"
    field_msg = re.match(r"(\w+): (.*)", msg)
    if err["type"] == "value_error" and field_msg:  # a model validator naming the field it rejects
        return f"{key}.{field_msg[1]}" if key else field_msg[1], field_msg[2]
    if err["type"] == "extra_forbidden":
        msg = "unknown key" + _unknown_key_hint(err, errors or [])
    elif err["type"] == "string_type" and isinstance(err.get("input"), bool) and msg.startswith("Keys"):
        msg = f"{msg} (got {err['input']}: YAML reads an unquoted yes/no/on/off/true/false as a boolean)"
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {_short(err['input'])})"
    return key or "(top level)", msg


_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 60, 60, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxset = _REPR.maxfrozenset = _REPR.maxdeque = 6
_REPR.maxdict, _REPR.maxlevel = 4, 3


def _short(value: Any, limit: int = 60) -> str:
    """repr(value), cut to `limit` characters: an error line stays one short line.

    Bounded whatever the value: reprlib looks at a few items of a container and the start of a
    string, so an alias bomb or a 10,000-character string costs nothing here."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an integer of {value.bit_length()} bits"  # repr of > 4300 digits raises
    try:
        text = _REPR.repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails still gets a name
        text = f"<{type(value).__name__}>"
    return one_line(text, limit)


def parse_scenario(data: Any, source: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Validate a mapping (parsed YAML) into a Scenario. Raises ScenarioError."""
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "expected a mapping of keys to values")
    data = {"name": default_name} | data
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        key, msg = _describe(_first_error(errors), errors)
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
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. Raises ScenarioError (unreadable, bad YAML, bad value).

    The file is read within bounds (twir_mj.scenario.yaml_input: a regular file of at most 256 KiB, UTF-8,
    one YAML document, no duplicate key, at most 20,000 values and 32 levels, aliases expanded)."""
    path = Path(path)
    data = read_yaml(path)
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
