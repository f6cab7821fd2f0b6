"""The validation's vocabulary: the Check record, the named tolerances and the causes of residuals.

Every tolerance is a named constant whose docstring derives it from the physics; the tests import
them by name, and validation.json lists them (TOLERANCES).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Generic, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.mjcf import DEFAULT_FRICTION

__all__ = [
    "Vector",
    "Matrix",
    "Check",
    "CheckKind",
    "ByPlant",
    "CAUSES",
    "TOLERANCES",
    "finite_or_none",
    "PARAM_REL_TOL",
    "PARAM_ABS_TOL",
    "LIN_REL_TOL",
    "EIG_ABS_FLOOR",
    "OPEN_LOOP_PITCH_LIMIT",
    "OPEN_LOOP_ANGLE_TOL",
    "OPEN_LOOP_X_TOL",
    "OPEN_LOOP_TFALL_TOL",
    "CLOSED_LOOP_THETA_TOL",
    "CLOSED_LOOP_X_TOL",
    "CLOSED_LOOP_PSI_TOL",
    "CLOSED_LOOP_DHAT_TOL",
    "SLIP_SPEED_TOL",
    "ODOMETRY_REL_TOL",
    "FRICTION_RATIO_LIMIT",
    "NORMAL_SHARE_TOL",
    "NORMAL_SHARE_SETTLE",
    "SATURATION_FRACTION",
    "LIFTOFF_FRACTION",
    "CONTACT_EVENT_WINDOW",
]

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

# ---------------------------------------------------------------------------------------------
# Tolerances (each derived from the physics; the tests import them by name)
# ---------------------------------------------------------------------------------------------

PARAM_REL_TOL = 1e-9
"""Parameters are written into the spec from Params, not computed: only float64 round-off of the
quaternion/axis algebra (~1e-15) separates them. 1e-9 relative (1e-12 absolute for zeros)."""

PARAM_ABS_TOL = 1e-12
"""Absolute tolerance of parameter entries that must be zero (off-axis inertia, CoM offsets) [SI]."""

LIN_REL_TOL = 0.02
"""2 % relative on every a_ij, b_i. MuJoCo's contacts are soft: at rest the wheel sinks
δ ≈ 0.23 mm (δ/r ≈ 0.7 %; 0.5 % for case 3), which moves the contact point, hence the rolling
radius and the lever arm of the ground force, by O(δ/r); the wheel damping is integrated
implicitly, an O(h C / J) = 0.3 % effect at the linearisation's h = 1e-5 s. Together ≲ 1 %
(measured ≤ 0.34 %, `twir validate`); 2 % leaves a margin, while a 20 % error in the damping or in the body
inertia moves the entries it enters by 5–20 %. The damping entries are compared without the
contact's own velocity coupling (see linearisation.compare_linearization). Eigenvalues get the
band that LIN_REL_TOL errors in the entries propagate to (first order, see
linearisation.eig_tolerance)."""

EIG_ABS_FLOOR = 1e-6
"""Smallest eigenvalue band [1/s]: the finite-difference resolution (eps = 1e-6) of the
linearisation, for the exact zeros of the integrators x and ψ."""

OPEN_LOOP_PITCH_LIMIT = 0.5
"""|θ| [rad] that ends an open-loop comparison: the robot is falling (the linearised growth rate
√a52 ≈ 12.7 /s amplifies any difference e-fold every 80 ms from here on)."""

OPEN_LOOP_ANGLE_TOL = 0.02
"""Open loop: |Δθ|, |Δψ| ≤ 0.02 rad over the valid horizon. Sources: the parameter residuals
(≤ 1 % in a_ij, b_i, so ≤ 1 % of the motion, ≤ 0.005 rad at θ = 0.5), amplified by the unstable
pole (a 0.5 % growth-rate difference over 5 e-foldings gives ≈ 3 % of θ)."""

OPEN_LOOP_X_TOL = 0.01
"""Open loop: |Δx| ≤ 10 mm over the valid horizon (the robot rolls ≤ 0.2 m; 1 % of it + creep)."""

OPEN_LOOP_TFALL_TOL = 0.02
"""Open loop: the time at which |θ| reaches the limit agrees within 2 % (growth-rate residual)."""

CLOSED_LOOP_THETA_TOL = 0.01
"""Closed loop (paper cases): |Δθ| ≤ 0.01 rad. The feedback (45) pulls both plants to the same
trajectory; what is left is the start transient (θ0 = 0.3 rad, |u| up to ≈ 2 N·m in the first
10 ms), where the soft tangential contact lets the wheels creep for a few ms (see contact)."""

CLOSED_LOOP_X_TOL = 0.02
"""Closed loop: |Δx| ≤ 20 mm: odometry x is r(φ + θ); with a rolling radius r − O(δ) and creep at
the start, the plants drift apart by ≲ 0.5 % of the 1.5 m travelled (≤ 8 mm), plus the transient."""

CLOSED_LOOP_PSI_TOL = 0.02
"""Closed loop: |Δψ| ≤ 0.02 rad (b6, a66 agree to 0.3 %; the 0.4 rad turn gives ≤ 1.2 mrad)."""

CLOSED_LOOP_DHAT_TOL = 0.3
"""Closed loop: |Δd̂| ≤ 0.3 N·m. d̂ is a difference quotient (x_k − z_k)/T_s (eq. 24): any
state difference δx between the plants shows in d̂ amplified by 1/(T_s |B|) — a 1e-4 rad/s
pitch-rate residual per ms is 0.1 N·m. Only the first periods, where d̂ jumps, reach it."""

SLIP_SPEED_TOL = 0.05
"""Contact: after the first 50 ms the wheels' contact points creep ≤ 50 mm/s. A soft contact
transmits traction through a small tangential velocity; under the rolling-phase traction
(|F_t|/F_n ≤ 0.8) it is measured at ≤ 12 mm/s; sliding (an event) would be ≥ 0.1 m/s."""

ODOMETRY_REL_TOL = 0.01
"""Contact: odometry x and the axle's true path agree within 1 % of the path (rolling radius)."""

FRICTION_RATIO_LIMIT = DEFAULT_FRICTION
"""Contact: the friction ratio |F_t|/F_n used must stay below the coefficient μ (no sliding)."""

NORMAL_SHARE_TOL = 0.003
"""On the circle (case 4) the left (inner) wheel's mean share of the normal force matches the
steady load transfer ½ − (M_tot a h + 2 J ω ψ̇)/(d W) within 0.003: a = v ψ̇ centripetal,
h the combined CoM height, J ω ψ̇ each wheel's gyroscopic torque (ω = v/r), W the weight. What is
left: the soft contacts let the body roll by ~δ/d ≈ 0.4 mrad (0.03 % of share) and the tracking
errors of v and ψ̇ (≤ 1 %, i.e. ≤ 0.0005 of share)."""

NORMAL_SHARE_SETTLE = 2.0
"""[s] The share on the circle is averaged from this time on (after the start transient)."""

SATURATION_FRACTION = 0.99
"""A wheel's friction cone counts as saturated (the wheel slides) at |F_t|/F_n ≥ 0.99 μ."""

LIFTOFF_FRACTION = 0.01
"""A wheel counts as lifted off when its normal force drops below 1 % of its static load."""

CONTACT_EVENT_WINDOW = 0.1
"""[s] Contact events (lift-off, saturated friction: the paper model's rolling-contact
assumptions broken) are allowed only in the start transient, the first 100 ms, where the
observer's first compensations ask for impulsive torques; after it the robot must roll."""

TOLERANCES: dict[str, float] = {
    "PARAM_REL_TOL": PARAM_REL_TOL,
    "PARAM_ABS_TOL": PARAM_ABS_TOL,
    "LIN_REL_TOL": LIN_REL_TOL,
    "EIG_ABS_FLOOR": EIG_ABS_FLOOR,
    "OPEN_LOOP_PITCH_LIMIT": OPEN_LOOP_PITCH_LIMIT,
    "OPEN_LOOP_ANGLE_TOL": OPEN_LOOP_ANGLE_TOL,
    "OPEN_LOOP_X_TOL": OPEN_LOOP_X_TOL,
    "OPEN_LOOP_TFALL_TOL": OPEN_LOOP_TFALL_TOL,
    "CLOSED_LOOP_THETA_TOL": CLOSED_LOOP_THETA_TOL,
    "CLOSED_LOOP_X_TOL": CLOSED_LOOP_X_TOL,
    "CLOSED_LOOP_PSI_TOL": CLOSED_LOOP_PSI_TOL,
    "CLOSED_LOOP_DHAT_TOL": CLOSED_LOOP_DHAT_TOL,
    "SLIP_SPEED_TOL": SLIP_SPEED_TOL,
    "ODOMETRY_REL_TOL": ODOMETRY_REL_TOL,
    "FRICTION_RATIO_LIMIT": FRICTION_RATIO_LIMIT,
    "SATURATION_FRACTION": SATURATION_FRACTION,
    "LIFTOFF_FRACTION": LIFTOFF_FRACTION,
    "CONTACT_EVENT_WINDOW": CONTACT_EVENT_WINDOW,
    "NORMAL_SHARE_TOL": NORMAL_SHARE_TOL,
}
"""The named tolerances, as written into validation.json."""


# ---------------------------------------------------------------------------------------------
# Checks
# ---------------------------------------------------------------------------------------------

CheckKind = Literal["rel", "abs", "max"]
"""How a Check compares: "rel": |Δ|/|expected| ≤ tol; "abs": |Δ| ≤ tol; "max": measured ≤ tol."""


@dataclass(frozen=True)
class Check:
    """One compared quantity: expected (reference) value, measured value, tolerance and verdict."""

    section: str
    name: str
    expected: float
    measured: float
    tol: float
    kind: CheckKind = "rel"
    unit: str = ""
    cause: str = ""
    case: str = ""
    nominal_tol: float | None = None  # set when the tolerance was widened (contact event)

    @property
    def widened(self) -> bool:
        """Beyond its nominal tolerance, within the one a measured contact event justifies."""
        return self.nominal_tol is not None and self.ok and self.measured > self.nominal_tol

    @property
    def abs_diff(self) -> float:
        """measured − expected [unit]."""
        return float(self.measured - self.expected)

    @property
    def rel_diff(self) -> float | None:
        """(measured − expected)/|expected|; None for a zero reference."""
        return float(self.abs_diff / abs(self.expected)) if self.expected != 0 else None

    @property
    def ok(self) -> bool:
        """Within tolerance (and finite)."""
        if not (math.isfinite(self.measured) and math.isfinite(self.expected)):
            return False
        if self.kind == "rel":
            return bool(abs(self.abs_diff) <= self.tol * abs(self.expected))
        if self.kind == "abs":
            return bool(abs(self.abs_diff) <= self.tol)
        return bool(self.measured <= self.tol)


T = TypeVar("T")


@dataclass(frozen=True)
class ByPlant(Generic[T]):
    """One figure of each plant: the MuJoCo robot and the paper's analytic model."""

    mujoco: T
    analytic: T


def finite_or_none(v: float | None) -> float | None:
    """`v` as a float, or None when it is None or not finite (JSON has no NaN)."""
    return None if v is None or not math.isfinite(v) else float(v)


# Causes of residuals, quoted in the report next to every check beyond its tolerance ----------
CAUSES: dict[str, str] = {
    "parameters": "the MJCF does not carry the Params value: a hand edit of models/twir.xml that "
    "build_spec does not overwrite, or a build_spec bug (this must be exact)",
    "lin_contact": "contact softness: the wheels sink δ under the weight and the tangential contact "
    "is a stiff spring-damper (solref), not the paper's holonomic rolling constraint",
    "lin_damping": "contact softness and implicit damping: the slow damping entries depend on how "
    "the wheel-floor constraint transmits the axle friction C (tangential compliance) and on the "
    "implicit integration of joint damping, O(h C/J)",
    "lin_printed": "the printed eq. (43)-(44) are rounded/truncated to their last digit",
    "lin_zero": "a coupling the paper model does not have (roll DOF, soft-contact creep)",
    "eig": "follows from the a_ij, b_i residuals (contact softness)",
    "open_loop": "the unstable pole amplifies the small linear residuals (contact softness) and "
    "the nonlinear terms MuJoCo keeps but the paper omits (wheel gyroscopic torques, roll)",
    "closed_loop": "start transient: the soft tangential contact creeps while the observer's first "
    "compensation asks |F_t|/F_n ≈ 8; afterwards the feedback makes both plants agree",
    "closed_loop_circle": "on the circle the robot rolls: the outer wheel carries more load "
    "(centrifugal force and the wheels' gyroscopic torque J·ẋ/r·ψ̇, both absent from the planar "
    "paper model) and the rolling radius r − O(δ) of each wheel differs",
    "dhat": "d̂ is a finite difference (x_k − z_k)/T_s, so any plant difference shows amplified "
    "by 1/(T_s|B|); MuJoCo also has contact dynamics the nominal model cannot express",
    "slip": "soft tangential contact (creep) with the noslip solver's finite iterations",
    "odometry": "rolling radius: the soft contact point lies O(δ) inside the wheel, so the wheels "
    "roll a path shorter than r·φ; plus creep during the start transient",
    "friction": "the paper's controllers ask for more tangential force than real rubber gives "
    "(μ ≈ 1): μ = 20 in models/twir.xml is what lets the MuJoCo robot follow them",
    "contact_event": "contact event: for {T_e:.0f} ms of the start transient the MuJoCo floor did not "
    "hold the paper's rolling assumptions ({lift} periods with a wheel lifted off, {sat} with the "
    "friction cone saturated, slide {slide:.1f} mm, torque up to {u:.2f} N·m); the planar paper model "
    "cannot lift a wheel or slide, so the tolerance is widened by what the undelivered torque "
    "can do in that time",
    "timestep": "integrator and timestep: MuJoCo steps semi-implicit Euler at h, the analytic "
    "plant RK4 at T_s/2",
}
"""Cause of each kind of residual, by key (contact_event is a format string)."""
