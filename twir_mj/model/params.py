"""Physical parameters of the TWIR (paper Table 1 and §4) and named perturbations (case 3).

All quantities are SI: kg, m, s, N·m·s/rad. The inertias follow the paper's §2
unless a robot gives them: J = m r²/2, K = m r²/4, I1 = I3 = M d²/2, I2 = M l²/2. Derived inertias
follow the base parameters, so a perturbed parameter set (ΔM, Δm, Δl, Δd, Δr of case 3) changes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping

__all__ = ["BASE_NAMES", "INERTIAS", "Params", "Perturbation", "PAPER", "PERTURBATIONS", "perturbed", "DEFAULT_FRICTION"]

DEFAULT_FRICTION = 20.0
"""Sliding friction coefficient of wheel–floor contact (MuJoCo plant): high, as the paper assumes
no slip (models/twir.xml and docs/paper_notes.md say why 20)."""


INERTIAS = ("J", "K", "I1", "I2", "I3")
"""The inertias a robot description may give explicitly instead of by the paper's formulas."""


def _derived_inertia(p: "Params", name: str) -> float:
    """The paper's §2 formula of inertia `name` for p's base parameters [kg·m²]."""
    if name == "J":
        return p.m * p.r**2 / 2  # wheel about its axle (solid disc)
    if name == "K":
        return p.m * p.r**2 / 4  # wheel about a diameter
    if name == "I2":
        return p.M * p.l**2 / 2  # body about its pitch (axle, y) axis through its CoM
    return p.M * p.d**2 / 2  # I1 (roll, x) and I3 (yaw, z) of the body through its CoM


@dataclass(frozen=True, slots=True)
class Params:
    """Parameters of the robot (paper §4), base and inertias.

    Attributes:
        M: body (pendulum) mass [kg].
        m: mass of one wheel [kg].
        l: distance from the wheel axle to the body's centre of mass [m].
        d: track width, distance between the wheels [m].
        r: wheel radius [m].
        C: viscous friction of each wheel axle, relative to the body [N·m·s/rad].
        g: gravitational acceleration [m/s²].
        J: wheel inertia about its axle [kg·m²]; default (None) the paper's m r²/2.
        K: wheel inertia about a diameter (vertical axis) [kg·m²]; default m r²/4.
        I1: body inertia about its roll (forward, x) axis through its CoM [kg·m²]; default M d²/2.
        I2: body inertia about its pitch (axle, y) axis through its CoM [kg·m²]; default M l²/2.
        I3: body inertia about its yaw (vertical, z) axis through its CoM [kg·m²]; default M d²/2.

    An inertia left at None is derived from the base parameters by the paper's formula (§2, under
    Table 1) and stays derived under a perturbation (`Perturbation.apply`: a perturbed M changes
    I1, I2, I3); one given explicitly (a CAD value, an imported MJCF's) scales with its mass under
    a perturbation and stays as given under a change of length (`changed`).
    `derived` names the inertias that were derived.
    """

    M: float = 0.765
    m: float = 0.03
    l: float = 0.1
    d: float = 0.195
    r: float = 0.033
    C: float = 0.005
    g: float = 9.81
    J: float = None  # type: ignore[assignment]  # None → m r²/2, set in __post_init__
    K: float = None  # type: ignore[assignment]
    I1: float = None  # type: ignore[assignment]
    I2: float = None  # type: ignore[assignment]
    I3: float = None  # type: ignore[assignment]
    derived: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        derived = []
        for name in BASE_NAMES + INERTIAS:
            value = getattr(self, name)
            if value is None and name in INERTIAS:
                derived.append(name)
                continue
            # The friction C may be zero (a lossless robot); every other parameter is positive.
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and (value >= 0 if name == "C" else value > 0)
            if not ok:
                raise ValueError(f"parameter {name} must be a {'non-negative' if name == 'C' else 'positive'} number, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name in derived:
            object.__setattr__(self, name, _derived_inertia(self, name))
        object.__setattr__(self, "derived", tuple(derived))

    @property
    def explicit_inertias(self) -> dict[str, float]:
        """The inertias given explicitly (not derived by the paper's formulas) [kg·m²]."""
        return {name: getattr(self, name) for name in INERTIAS if name not in self.derived}

    def changed(self, **base: float) -> "Params":
        """A copy with the base parameters `base` changed. Derived inertias follow the new values
        (the formulas); explicit ones scale with their mass as the formulas do — the body's I1, I2,
        I3 by M'/M, the wheels' J, K by m'/m (a heavier body of the same shape) — and are not
        changed by a length (l, d, r). Use this, not dataclasses.replace (which would keep the old
        derived values)."""
        out = replace(self, **({name: None for name in self.derived} | base))
        scales = {"I1": out.M / self.M, "I2": out.M / self.M, "I3": out.M / self.M, "J": out.m / self.m, "K": out.m / self.m}
        scaled = {name: getattr(self, name) * scales[name] for name in INERTIAS
                  if name not in self.derived and scales[name] != 1.0}
        return replace(out, **({name: None for name in out.derived} | scaled)) if scaled else out

    def as_dict(self) -> dict[str, float]:
        """Base parameters and inertias, for logs and summaries."""
        return {name: getattr(self, name) for name in BASE_NAMES + INERTIAS}


BASE_NAMES = ("M", "m", "l", "d", "r", "C", "g")
"""The base parameters, in the paper's order (g last)."""


@dataclass(frozen=True, slots=True)
class Perturbation:
    """Additive changes of the base parameters (the Δ of the paper's case 3), in SI units."""

    dM: float = 0.0
    dm: float = 0.0
    dl: float = 0.0
    dd: float = 0.0
    dr: float = 0.0
    dC: float = 0.0

    def apply(self, p: Params) -> Params:
        """Return a new parameter set p + Δ; derived inertias follow from the new base values,
        explicit ones scale with their mass (`Params.changed`)."""
        return p.changed(
            M=p.M + self.dM,
            m=p.m + self.dm,
            l=p.l + self.dl,
            d=p.d + self.dd,
            r=p.r + self.dr,
            C=p.C + self.dC,
        )


PAPER = Params()
"""The nominal parameters of the paper's §4."""

PERTURBATIONS: Mapping[str, Perturbation] = MappingProxyType(
    {
        "none": Perturbation(),
        # Case 3 (§4, item iii): ΔM = 1.235, Δm = 0.01, Δl = 0.1, Δd = 0.105, Δr = 0.017.
        "case3": Perturbation(dM=1.235, dm=0.01, dl=0.1, dd=0.105, dr=0.017),
    }
)
"""Named perturbations, selectable by name in scenarios and on the command line."""


def perturbed(name: str, base: Params = PAPER) -> Params:
    """The parameter set `base` with the named perturbation applied.

    Raises:
        KeyError: with the known names, if `name` is not one of PERTURBATIONS.
    """
    if name not in PERTURBATIONS:
        raise KeyError(f"unknown perturbation {name!r}; expected one of {', '.join(PERTURBATIONS)}")
    return PERTURBATIONS[name].apply(base)
