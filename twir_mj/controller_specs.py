"""The controller registry: one spec per controller kind, each validating its own options and
building its controller (`.build(Ts, nominal)`), in one discriminated union `ControllerSpec`.

To add a controller kind: write its law (a `control.Law`) in its own module, and one spec class
here (a `kind` literal, its options with units, `build`), added to `SPECS`. The YAML key, the
CLI's `--controllers` and `twir compare` follow from `CONTROLLER_KINDS`. Every controller is
built on the *nominal* parameters, never on the plant's.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, model_validator

from twir_mj import baselines, control
from twir_mj.model import linear_ab
from twir_mj.params import PAPER, Params

__all__ = [
    "ControllerSpec",
    "SPECS",
    "CONTROLLER_KINDS",
    "KIND_OPTIONS",
    "GainSpec",
    "controller_spec",
    "build_controller",
    "resolve_gain",
    "options_set",
]

Finite = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Six = tuple[Finite, Finite, Finite, Finite, Finite, Finite]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LqrWeights(_Strict):
    """Diagonals of Q_c (6, state) and R_c (2, input) of eq. (40)."""

    Q: Six
    R: tuple[Finite, Finite]


class LqrGainSpec(_Strict):
    lqr: LqrWeights


class ExplicitGainSpec(_Strict):
    K: tuple[Six, Six]


GainSpec = Union[Literal["paper_eq45"], LqrGainSpec, ExplicitGainSpec]
"""paper_eq45 (the printed eq. 45), {lqr: {Q, R}} (diagonals) or {K: 2×6}."""


def resolve_gain(spec: GainSpec, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The 2×6 gain K: eq. (45) as printed, an explicit K, or LQR from diag(Q), diag(R)."""
    if spec == "paper_eq45":
        return control.PAPER_K.copy()
    if isinstance(spec, ExplicitGainSpec):
        return np.array(spec.K, dtype=float)
    if isinstance(spec, LqrGainSpec):
        return control.lqr_gain(A, B, np.diag(spec.lqr.Q), np.diag(spec.lqr.R))
    raise TypeError(f"not a gain spec: {spec!r}")


def _compensated(law: control.Law, with_observer: bool, kind: str, Ts: float, nominal: Params) -> control.Controller:
    if not with_observer:
        return control.WithoutObserver(law, kind)
    A, B = linear_ab(nominal)
    return control.WithObserver(law, control.CompoundDisturbanceObserver(A, B, Ts), kind)


class _GainLawSpec(_Strict):
    """The paper's laws: `gain` (paper_eq45, {lqr: {Q, R}} or {K})."""

    gain: GainSpec = "paper_eq45"

    def _law(self, A: np.ndarray, B: np.ndarray, K: np.ndarray) -> control.Law:
        return control.StateFeedbackLaw(K)

    def build(self, Ts: float, nominal: Params = PAPER) -> control.Controller:
        A, B = linear_ab(nominal)
        law = self._law(A, B, resolve_gain(self.gain, A, B))
        return _compensated(law, self.with_observer, self.kind, Ts, nominal)  # type: ignore[attr-defined]


class LqrSpec(_GainLawSpec):
    """u = −K(x − x_d) (eq. 31 without the observer)."""

    kind: Literal["lqr"]
    with_observer: ClassVar[bool] = False


class LqrDobSpec(_GainLawSpec):
    """u = −K(x − x_d) − d̂ (eq. 31)."""

    kind: Literal["lqr_dob"]
    with_observer: ClassVar[bool] = True


class TrackingSpec(_GainLawSpec):
    """Tracking law (33) without the observer."""

    kind: Literal["tracking"]
    with_observer: ClassVar[bool] = False

    def _law(self, A: np.ndarray, B: np.ndarray, K: np.ndarray) -> control.Law:
        return control.TrackingLaw(K, A, B)


class TrackingDobSpec(TrackingSpec):
    """Tracking law with the observer (39)."""

    kind: Literal["tracking_dob"]  # type: ignore[assignment]
    with_observer: ClassVar[bool] = True


class HinfRelinSpec(_Strict):
    """H∞ state feedback re-linearised along the run (ref. [20], `baselines.HinfRelin`).

    Q (6, diag), R (2, diag), gamma (attenuation level, γ² > max R), relinearize_every (control
    periods between re-linearisations).
    """

    kind: Literal["hinf_relin"]
    Q: tuple[NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat] = baselines.DEFAULT_HINF_Q
    R: tuple[PositiveFloat, PositiveFloat] = baselines.DEFAULT_HINF_R
    gamma: PositiveFloat = baselines.DEFAULT_GAMMA
    relinearize_every: Annotated[int, Field(ge=1)] = 1

    @model_validator(mode="after")
    def _gamma_above_r(self) -> "HinfRelinSpec":
        r_max = max(self.R)
        if self.gamma**2 <= r_max:
            raise ValueError(f"gamma: expected gamma² > max(R) = {r_max:g} (got {self.gamma!r})")
        return self

    def build(self, Ts: float, nominal: Params = PAPER) -> control.Controller:
        law = baselines.HinfRelin(
            np.diag(self.Q), np.diag(self.R), self.gamma, nominal, relinearize_every=self.relinearize_every
        )
        return control.WithoutObserver(law, self.kind)


_PD = baselines.PDGains()


class PDCascadeSpec(_Strict):
    """PD cascade (`baselines.PDCascade`); gains as in baselines.PDGains (SI units)."""

    kind: Literal["pd_cascade"]
    kp_theta: Finite = _PD.kp_theta
    kd_theta: Finite = _PD.kd_theta
    kp_x: Finite = _PD.kp_x
    kd_x: Finite = _PD.kd_x
    kp_psi: Finite = _PD.kp_psi
    kd_psi: Finite = _PD.kd_psi
    theta_ref_limit: PositiveFloat = _PD.theta_ref_limit
    with_observer: ClassVar[bool] = False

    def build(self, Ts: float, nominal: Params = PAPER) -> control.Controller:
        gains = baselines.PDGains(**{f: getattr(self, f) for f in baselines.PDGains.__slots__})
        return _compensated(baselines.PDCascade(gains), self.with_observer, self.kind, Ts, nominal)


class PDCascadeDobSpec(PDCascadeSpec):
    """PD cascade with the compound observer: u = u_PD − d̂."""

    kind: Literal["pd_cascade_dob"]  # type: ignore[assignment]
    with_observer: ClassVar[bool] = True


SPECS: tuple[type[_Strict], ...] = (
    LqrSpec,
    LqrDobSpec,
    TrackingSpec,
    TrackingDobSpec,
    HinfRelinSpec,
    PDCascadeSpec,
    PDCascadeDobSpec,
)
"""Every controller kind's spec: the registry."""

ControllerSpec = Annotated[Union[SPECS], Field(discriminator="kind")]  # type: ignore[valid-type]
"""The `controller:` mapping of a scenario: one of SPECS, chosen by `kind`."""

CONTROLLER_KINDS: tuple[str, ...] = tuple(spec.model_fields["kind"].annotation.__args__[0] for spec in SPECS)
"""Controller names, the same in YAML and on the command line."""

KIND_OPTIONS: dict[str, tuple[str, ...]] = {
    kind: tuple(f for f, info in spec.model_fields.items() if f != "kind")
    for kind, spec in zip(CONTROLLER_KINDS, SPECS)
}
"""Options each controller kind accepts in its YAML mapping (besides `kind`)."""

_ADAPTER: TypeAdapter[Any] = TypeAdapter(ControllerSpec)


def controller_spec(**data: Any) -> Any:
    """A validated controller spec from keyword options, e.g. controller_spec(kind="lqr_dob")."""
    return _ADAPTER.validate_python(data)


def build_controller(spec: Any, Ts: float, nominal: Params = PAPER) -> control.Controller:
    """The controller `spec` describes, built on the nominal model (never the plant's parameters)."""
    return spec.build(Ts, nominal)


def options_set(spec: Any) -> dict[str, Any]:
    """The options a file set (besides kind)."""
    return {k: getattr(spec, k) for k in spec.model_fields_set - {"kind"}}
