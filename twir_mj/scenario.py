"""Scenario files (YAML) → validated, typed objects, and the runtime pieces they describe.

A scenario names everything one run needs: the plant's parameters and perturbation, the initial
state, the reference, the controller and its gain, the input disturbances, the duration, the
control period and the seed. Unknown keys are errors. See README.md ("Scenario format").
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from twir_mj import disturbances, references
from twir_mj.controller_specs import CONTROLLER_KINDS, KIND_OPTIONS, ControllerSpec, build_controller
from twir_mj.errors import ScenarioError
from twir_mj.params import DEFAULT_FRICTION, PERTURBATIONS, Params, perturbed

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "build_controller", "with_changes", "shortened"]

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Pair = tuple[Finite, Finite]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PlantSpec(_Strict):
    """Plant parameters: the paper's nominal set plus a named perturbation (e.g. case3), and the
    wheel–floor friction coefficient of the MuJoCo plant (the analytic model never slips)."""

    perturbation: str = "none"
    friction: PositiveFloat = DEFAULT_FRICTION

    @field_validator("perturbation")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in PERTURBATIONS:
            raise ValueError(f"expected one of {', '.join(PERTURBATIONS)}")
        return v

    def params(self) -> Params:
        return perturbed(self.perturbation)


class InitialState(_Strict):
    """Initial paper state (eq. 4) in SI units; omitted components are zero."""

    x: Finite = 0.0
    theta: Finite = 0.0
    psi: Finite = 0.0
    dx: Finite = 0.0
    dtheta: Finite = 0.0
    dpsi: Finite = 0.0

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
    frequency: Pair  # [rad/s]
    phase: Pair = (0.0, 0.0)  # [rad]
    offset: Pair = (0.0, 0.0)  # [N·m]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Sinusoid(self.amplitude, self.frequency, self.phase, self.offset)


class ConstantSpec(_Strict):
    kind: Literal["constant"]
    value: Pair  # [N·m]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Constant(self.value)


class StepSpec(_Strict):
    kind: Literal["step"]
    value: Pair  # [N·m]
    t_on: Annotated[float, Field(ge=0)] = 0.0  # [s]
    t_off: Annotated[float, Field(gt=0)] = math.inf  # [s]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Step(self.value, self.t_on, self.t_off)


class RampSpec(_Strict):
    """Input torque rising linearly from 0 at t_on to `value` at t_on + rise_time (per physics step)."""

    kind: Literal["ramp"]
    value: Pair  # [N·m]
    t_on: Annotated[float, Field(ge=0)] = 0.0  # [s]
    rise_time: PositiveFloat = 1.0  # [s]
    t_off: Annotated[float, Field(gt=0)] = math.inf  # [s]

    def build(self) -> disturbances.Disturbance:
        return disturbances.Ramp(self.value, self.t_on, self.rise_time, self.t_off)


class PushSpec(_Strict):
    """Horizontal force on the body's CoM, world frame (F_x, F_y) [N], over [t_on, t_on + duration)
    (per physics step). Logged as f_push; not part of d_true (which is an input torque)."""

    kind: Literal["push"]
    force: Pair  # [N]
    t_on: Annotated[float, Field(ge=0)] = 0.0  # [s]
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


class StateOffsets(InitialState):
    """One value per paper state component (eq. 4), SI units, any sign; omitted ones are zero."""


class SensorSpec(_Strict):
    """Measurement errors added to the sensed state once per control period (what the controller
    reads): a constant bias plus Gaussian noise of standard deviation noise_std, drawn from
    numpy.random.default_rng(seed). Fall detection uses the true state."""

    noise_std: StateComponents = StateComponents()
    bias: StateOffsets = StateOffsets()


class ActuatorSpec(_Strict):
    """The wheel motors: the command reaches them latency_periods whole control periods late and
    is clipped to ±torque_limit [N·m] (per control period; the input disturbance is added after,
    it is external). The controller's observer is told the torque actually applied."""

    torque_limit: Optional[PositiveFloat] = None
    latency_periods: Annotated[int, Field(ge=0)] = 0


class SlopeSpec(_Strict):
    """Inclined floor: `angle` [rad], uphill towards world heading `direction` [rad] (whole run)."""

    angle: Annotated[float, Field(gt=-math.pi / 4, lt=math.pi / 4)]
    direction: Finite = 0.0


class FrictionChangeSpec(_Strict):
    """Wheel–floor friction becomes `friction` at the first control instant t_k ≥ t [s] (MuJoCo only)."""

    t: Annotated[float, Field(ge=0)]
    friction: PositiveFloat


class PayloadSpec(_Strict):
    """A payload of `mass` [kg] fixed at `height` [m] above the axle at the first t_k ≥ t [s]."""

    t: Annotated[float, Field(ge=0)] = 0.0
    mass: PositiveFloat
    height: PositiveFloat


class EnvironmentSpec(_Strict):
    slope: Optional[SlopeSpec] = None
    friction_change: Optional[FrictionChangeSpec] = None
    payload: Optional[PayloadSpec] = None
class FigureEightSpec(_Strict):
    """Figure-eight: ψ_d = ψ0 + amplitude sin(2π t/period), x_d = x0 + speed t (references.FigureEight)."""

    kind: Literal["figure_eight"]
    speed: Finite = 0.5  # [m/s]
    period: PositiveFloat = 20.0  # [s]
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
    distance: PositiveFloat = 2.0  # [m]
    max_speed: PositiveFloat = 0.5  # [m/s]
    max_accel: PositiveFloat = 0.5  # [m/s²]
    t_start: Annotated[float, Field(ge=0)] = 0.0  # [s]
    psi0: Finite = 0.0  # [rad]
    x0: Finite = 0.0  # [m]

    def build(self) -> references.Reference:
        return references.SpeedProfile(self.distance, self.max_speed, self.max_accel, self.t_start, self.psi0, self.x0)


ReferenceSpec = Annotated[
    Union[SetpointSpec, CircleSpec, FigureEightSpec, RoundedSquareSpec, SpeedProfileSpec], Field(discriminator="kind")
]


class Scenario(_Strict):
    """One closed-loop run, as written in a scenario file."""

    name: str
    description: str = ""
    duration: PositiveFloat  # [s]
    control_period: PositiveFloat = 0.001  # T_s [s]
    seed: int = 0
    plant: PlantSpec = PlantSpec()
    initial_state: InitialState = InitialState()
    reference: ReferenceSpec
    controller: ControllerSpec
    disturbances: tuple[DisturbanceSpec, ...] = ()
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


def _describe(err: dict[str, Any]) -> tuple[str, str]:
    """(key, what was expected) of pydantic's first error, in the file's own terms."""
    loc = [p for p in err["loc"] if not str(p).startswith(("function-", "tagged-union"))]
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a list too short for a tuple
        msg = f"too few values: expected an item at index {loc.pop()}"
    if len(loc) >= 2 and loc[0] == "controller" and loc[1] in CONTROLLER_KINDS:
        kind = str(loc.pop(1))  # the union's tag: the file says it as controller.kind
        if err["type"] == "extra_forbidden" and len(loc) == 2 and any(loc[1] in o for o in KIND_OPTIONS.values()):
            own = ", ".join(KIND_OPTIONS[kind]) or "none"
            return f"controller.{loc[1]}", f"not an option of controller kind {kind!r} (its options: {own})"
    key = ".".join(str(p) for p in loc)
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        ctx = err.get("ctx", {})
        where = f"{key}.kind" if key else "kind"
        if "tag" not in ctx:
            return where, "expected a kind (required)"
        return where, f"expected one of {ctx.get('expected_tags', '').replace(chr(39), '')} (got {_short(ctx['tag'])})"
    field_msg = re.match(r"(\w+): (.*)", msg)
    if err["type"] == "value_error" and field_msg:  # a model validator naming the field it rejects
        return f"{key}.{field_msg[1]}" if key else field_msg[1], field_msg[2]
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {_short(err['input'])})"
    return key or "(top level)", msg


def _short(value: Any, limit: int = 60) -> str:
    """repr(value), cut to `limit` characters: an error line stays one short line."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def parse_scenario(data: Any, source: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Validate a mapping (parsed YAML) into a Scenario. Raises ScenarioError."""
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "expected a mapping of keys to values")
    data = {"name": default_name} | data
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        key, msg = _describe(exc.errors()[0])
        raise ScenarioError(source, key, msg) from None
    n = round(scenario.duration / scenario.control_period)
    if abs(n * scenario.control_period - scenario.duration) > 1e-9 * max(1.0, scenario.duration):
        raise ScenarioError(source, "duration", "expected a whole number of control periods")
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file. Raises ScenarioError (unreadable, bad YAML, bad value)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(str(path), "(file)", f"expected a readable file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "(file)"
        raise ScenarioError(str(path), where, "expected valid YAML") from None
    return parse_scenario(data, str(path), default_name=path.stem)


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
