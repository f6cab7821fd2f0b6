"""Scenario files (YAML) → validated, typed objects, and the runtime pieces they describe.

A scenario names everything one run needs: the plant's parameters and perturbation, the initial
state, the reference, the controller and its gain, the input disturbances, the duration, the
control period and the seed. Unknown keys are errors. See README.md ("Scenario format").
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from twir_mj import control, disturbances, references
from twir_mj.mjcf import DEFAULT_FRICTION
from twir_mj.model import linear_ab
from twir_mj.params import PAPER, PERTURBATIONS, Params, perturbed
from twir_mj.state import NU, NX

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "build_controller"]

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Pair = tuple[Finite, Finite]


class ScenarioError(ValueError):
    """A scenario that cannot be used: names the file, the key and what was expected."""

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source, self.key, self.expected = source, key, expected
        super().__init__(f"{source}: {key}: {expected}")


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


class LqrWeights(_Strict):
    """Diagonals of Q_c (6, state) and R_c (2, input) of eq. (40)."""

    Q: tuple[Finite, Finite, Finite, Finite, Finite, Finite]
    R: Pair


class LqrGainSpec(_Strict):
    lqr: LqrWeights


class ExplicitGainSpec(_Strict):
    K: tuple[tuple[Finite, Finite, Finite, Finite, Finite, Finite], tuple[Finite, Finite, Finite, Finite, Finite, Finite]]


GainSpec = Union[Literal["paper_eq45"], LqrGainSpec, ExplicitGainSpec]


Six = tuple[Finite, Finite, Finite, Finite, Finite, Finite]

_CONTROLLER_OPTIONS: dict[str, tuple[str, ...]] = {
    "lqr": ("gain",),
    "lqr_dob": ("gain",),
    "tracking": ("gain",),
    "tracking_dob": ("gain",),
    "hinf_relin": ("Q", "R", "gamma", "relinearize_every"),
    "pd_cascade": ("kp_theta", "kd_theta", "kp_x", "kd_x", "kp_psi", "kd_psi", "theta_ref_limit"),
    "pd_cascade_dob": ("kp_theta", "kd_theta", "kp_x", "kd_x", "kp_psi", "kd_psi", "theta_ref_limit"),
}
"""Options each controller kind accepts in its YAML mapping (besides `kind`)."""


class ControllerSpec(_Strict):
    """The controller and its options; an option of another kind is an error.

    lqr, lqr_dob, tracking, tracking_dob: `gain` (paper_eq45, {lqr: {Q, R}} or {K}).
    hinf_relin: `Q` (6, diag), `R` (2, diag), `gamma` (attenuation level, γ² > max R),
    `relinearize_every` (control periods between re-linearisations, default 1).
    pd_cascade, pd_cascade_dob: the PD gains of baselines.PDGains (SI units).
    """

    kind: Literal["lqr", "lqr_dob", "tracking", "tracking_dob", "hinf_relin", "pd_cascade", "pd_cascade_dob"]
    gain: GainSpec = "paper_eq45"
    Q: Optional[tuple[NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat]] = None
    R: Optional[tuple[PositiveFloat, PositiveFloat]] = None
    gamma: Optional[PositiveFloat] = None
    relinearize_every: Optional[Annotated[int, Field(ge=1)]] = None
    kp_theta: Optional[Finite] = None
    kd_theta: Optional[Finite] = None
    kp_x: Optional[Finite] = None
    kd_x: Optional[Finite] = None
    kp_psi: Optional[Finite] = None
    kd_psi: Optional[Finite] = None
    theta_ref_limit: Optional[PositiveFloat] = None

    @model_validator(mode="after")
    def _options_of_kind(self) -> "ControllerSpec":
        allowed = _CONTROLLER_OPTIONS[self.kind]
        for key in sorted(self.model_fields_set - {"kind"}):
            if key not in allowed:
                raise ValueError(
                    f"{key}: not an option of controller kind {self.kind!r} (its options: {', '.join(allowed)})"
                )
        if self.kind == "hinf_relin" and self.gamma is not None:
            r_max = max(self.R or (1.0, 1.0))
            if self.gamma**2 <= r_max:
                raise ValueError(f"gamma: expected gamma² > max(R) = {r_max:g} (got {self.gamma!r})")
        return self

    def options(self) -> dict[str, Any]:
        """The options set in the file (besides kind)."""
        return {k: getattr(self, k) for k in self.model_fields_set - {"kind"}}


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
    loc = [p for p in err["loc"] if not str(p).startswith(("function-", "tagged-union"))]
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):  # a list too short for a tuple
        msg = f"too few values: expected an item at index {loc.pop()}"
    key = ".".join(str(p) for p in loc)
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {err['input']!r})"
    return key or "(top level)", msg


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


def resolve_gain(spec: GainSpec, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The 2×6 gain K: eq. (45) as printed, an explicit K, or LQR from diag(Q), diag(R)."""
    if spec == "paper_eq45":
        return control.PAPER_K.copy()
    if isinstance(spec, ExplicitGainSpec):
        return np.array(spec.K, dtype=float)
    assert isinstance(spec, LqrGainSpec)
    return control.lqr_gain(A, B, np.diag(spec.lqr.Q), np.diag(spec.lqr.R))


def build_controller(spec: ControllerSpec, Ts: float, nominal: Params = PAPER) -> control.Controller:
    """The controller `spec` describes, built on the nominal model (never the plant's parameters)."""
    A, B = linear_ab(nominal)
    if spec.kind == "hinf_relin" or spec.kind.startswith("pd_cascade"):
        return _build_baseline(spec, A, B, Ts, nominal)
    K = resolve_gain(spec.gain, A, B)
    if K.shape != (NU, NX):  # pragma: no cover - guaranteed by the schema
        raise ValueError("gain must be 2×6")
    observer = control.CompoundDisturbanceObserver(A, B, Ts) if spec.kind.endswith("_dob") else None
    if spec.kind.startswith("tracking"):
        return control.TrackingController(K, A, B, observer, name=spec.kind)
    return control.StateFeedback(K, observer, name=spec.kind)


def _build_baseline(spec: ControllerSpec, A: np.ndarray, B: np.ndarray, Ts: float, nominal: Params) -> control.Controller:
    """hinf_relin, pd_cascade, pd_cascade_dob (twir_mj.baselines), with the file's options."""
    from twir_mj import baselines  # baselines imports control and model only: no cycle

    if spec.kind == "hinf_relin":
        Q = np.diag(spec.Q if spec.Q is not None else baselines.DEFAULT_HINF_Q)
        R = np.diag(spec.R if spec.R is not None else baselines.DEFAULT_HINF_R)
        gamma = spec.gamma if spec.gamma is not None else baselines.DEFAULT_GAMMA
        return baselines.HinfRelin(Q, R, gamma, nominal, relinearize_every=spec.relinearize_every or 1, name=spec.kind)
    defaults = baselines.PDGains()
    gains = baselines.PDGains(
        **{f: (getattr(spec, f) if getattr(spec, f) is not None else getattr(defaults, f)) for f in defaults.__slots__}
    )
    observer = control.CompoundDisturbanceObserver(A, B, Ts) if spec.kind.endswith("_dob") else None
    return baselines.PDCascade(gains, observer, name=spec.kind)
