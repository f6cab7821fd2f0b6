"""Physical parameters of the TWIR (paper Table 1 and §4) and named perturbations (case 3).

All quantities are SI: kg, m, s, N·m·s/rad. The derived inertias follow the paper's §2:
J = m r²/2, K = m r²/4, I1 = I3 = M d²/2, I2 = M l²/2. They are *derived* from the base
parameters, so a perturbed parameter set (ΔM, Δm, Δl, Δd, Δr of case 3) changes them too.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from types import MappingProxyType
from typing import Mapping

__all__ = ["Params", "Perturbation", "PAPER", "PERTURBATIONS", "perturbed", "DEFAULT_FRICTION"]

DEFAULT_FRICTION = 20.0
"""Sliding friction coefficient of wheel–floor contact (MuJoCo plant): high, as the paper assumes
no slip (models/twir.xml and docs/paper_notes.md say why 20)."""


@dataclass(frozen=True, slots=True)
class Params:
    """Base parameters of the robot (paper §4).

    Attributes:
        M: body (pendulum) mass [kg].
        m: mass of one wheel [kg].
        l: distance from the wheel axle to the body's centre of mass [m].
        d: track width, distance between the wheels [m].
        r: wheel radius [m].
        C: viscous friction of each wheel axle, relative to the body [N·m·s/rad].
        g: gravitational acceleration [m/s²].
    """

    M: float = 0.765
    m: float = 0.03
    l: float = 0.1
    d: float = 0.195
    r: float = 0.033
    C: float = 0.005
    g: float = 9.81

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            # The friction C may be zero (a lossless robot); every other parameter is positive.
            ok = isinstance(value, (int, float)) and (value >= 0 if f.name == "C" else value > 0)
            if not ok:
                raise ValueError(f"parameter {f.name} must be a {'non-negative' if f.name == 'C' else 'positive'} number, got {value!r}")
            object.__setattr__(self, f.name, float(value))

    # Derived inertias (paper §2, under Table 1) -------------------------------------------
    @property
    def J(self) -> float:
        """Wheel inertia about its axle [kg·m²]: J = m r²/2 (solid disc)."""
        return self.m * self.r**2 / 2

    @property
    def K(self) -> float:
        """Wheel inertia about a diameter (vertical axis) [kg·m²]: K = m r²/4."""
        return self.m * self.r**2 / 4

    @property
    def I1(self) -> float:
        """Body inertia about its roll (forward, x) axis through its CoM [kg·m²]: M d²/2."""
        return self.M * self.d**2 / 2

    @property
    def I2(self) -> float:
        """Body inertia about its pitch (axle, y) axis through its CoM [kg·m²]: M l²/2."""
        return self.M * self.l**2 / 2

    @property
    def I3(self) -> float:
        """Body inertia about its yaw (vertical, z) axis through its CoM [kg·m²]: M d²/2."""
        return self.M * self.d**2 / 2

    def as_dict(self) -> dict[str, float]:
        """Base and derived parameters, for logs and summaries."""
        base = {f.name: getattr(self, f.name) for f in fields(self)}
        return base | {"J": self.J, "K": self.K, "I1": self.I1, "I2": self.I2, "I3": self.I3}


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
        """Return a new parameter set p + Δ; derived inertias follow from the new base values."""
        return replace(
            p,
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
