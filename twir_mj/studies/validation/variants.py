"""Section 6 (`--options`): variants of the contact model, side by side.

Each variant is build_spec's MjSpec (models/twir.xml with Params written in) with one edit: the
collider shape, condim, friction cone, impratio, noslip, solref/solimp, timestep. For each the
linearisation and the paper cases are rerun, and case 3 from nearby starts (ROBUSTNESS_STARTS).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import mujoco

from twir_mj.plants.mjcf import DEFAULT_FRICTION, NAMES, build_spec
from twir_mj.plants.mujoco_plant import MujocoPlant
from twir_mj.model.params import PAPER, Params
from twir_mj.scenario.schema import Scenario, with_changes
from twir_mj.sim.loop import SimResult, simulate
from twir_mj.studies.validation.checks import (
    CLOSED_LOOP_PSI_TOL,
    CLOSED_LOOP_THETA_TOL,
    CLOSED_LOOP_X_TOL,
    LIN_REL_TOL,
    ODOMETRY_REL_TOL,
)
from twir_mj.studies.validation.closed_loop import closed_loop
from twir_mj.studies.validation.linearisation import compare_linearization
from twir_mj.studies.validation.parameters import rest_penetration

__all__ = [
    "SpecEdit",
    "Variant",
    "VARIANTS",
    "variant_model",
    "ROBUSTNESS_STARTS",
    "ROBUSTNESS_DURATION",
    "VariantCase",
    "WorstFigures",
    "RollingWorst",
    "OptionsRow",
    "options_experiment",
]

SpecEdit = Callable[[mujoco.MjSpec, Params], None]
"""An edit of build_spec(p)'s spec, in place."""


def _wheel_geoms(spec: mujoco.MjSpec) -> list[mujoco.MjsGeom]:
    """Both wheels' collision geoms of the spec."""
    return [spec.geom(NAMES.wheel_collision(w)) for w in (NAMES.left_wheel, NAMES.right_wheel)]


def _unchanged(spec: mujoco.MjSpec, p: Params) -> None:
    """models/twir.xml as committed."""


def _cylinder(spec: mujoco.MjSpec, p: Params) -> None:
    """Cylinder colliders of radius r and half width r/4 (the visual tyre's) instead of spheres."""
    half_width = 0.25 * p.r  # the visual tyre's half width (mjcf._TYRE_HALF_WIDTH_PER_RADIUS)
    for geom in _wheel_geoms(spec):
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        geom.size = [p.r, half_width, 0.0]
        geom.quat = [math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0]  # cylinder axis (z) onto the axle (y)


def _condim(n: int) -> SpecEdit:
    def edit(spec: mujoco.MjSpec, p: Params) -> None:
        for geom in _wheel_geoms(spec):
            geom.condim = n

    return edit


def _no_priority(spec: mujoco.MjSpec, p: Params) -> None:
    for geom in _wheel_geoms(spec):
        geom.priority = 0


def _contact(solref: Sequence[float], solimp: Sequence[float] | None = None) -> SpecEdit:
    """The wheels' solref [time constant s, damping ratio] and, if given, solimp."""

    def edit(spec: mujoco.MjSpec, p: Params) -> None:
        for geom in _wheel_geoms(spec):
            geom.solref = list(solref)
            if solimp is not None:
                geom.solimp = list(solimp)

    return edit


def _pyramidal(spec: mujoco.MjSpec, p: Params) -> None:
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL


def _impratio(value: float) -> SpecEdit:
    def edit(spec: mujoco.MjSpec, p: Params) -> None:
        spec.option.impratio = value

    return edit


def _no_noslip(spec: mujoco.MjSpec, p: Params) -> None:
    spec.option.noslip_iterations = 0


def _timestep(h: float) -> SpecEdit:
    """Physics timestep h [s]."""

    def edit(spec: mujoco.MjSpec, p: Params) -> None:
        spec.option.timestep = h

    return edit


@dataclass(frozen=True)
class Variant:
    """A contact-model variant: what it changes, and the spec edit that does it."""

    description: str
    edit: SpecEdit


_SOLIMP_STIFF = (0.95, 0.99, 0.001, 0.5, 2.0)

VARIANTS: dict[str, Variant] = {
    "current": Variant("models/twir.xml as committed", _unchanged),
    "cylinder": Variant("cylinder collider (half width r/4) instead of the sphere", _cylinder),
    "condim4": Variant("condim 4 (torsional friction 0.005)", _condim(4)),
    "condim6": Variant("condim 6 (torsional + rolling friction)", _condim(6)),
    "pyramidal": Variant("pyramidal friction cone", _pyramidal),
    "impratio1": Variant("impratio 1", _impratio(1.0)),
    "noslip0": Variant("no noslip iterations", _no_noslip),
    "solref0.012": Variant("solref 12 ms, solimp 0.925 0.97 (the previous default: stiffer, lifts a wheel in case 3)",
                           _contact((0.012, 1.0), (0.925, 0.97, 0.001, 0.5, 2.0))),
    "solmix": Variant("no priority: the contact averages the wheel's solref/solimp with the floor's defaults "
                      "(0.02 1 / 0.9 0.95)", _no_priority),
    "solref0.004": Variant("solref 4 ms, solimp 0.95 0.99 (what twir.xml once wrote, unused without priority)",
                           _contact((0.004, 1.0), _SOLIMP_STIFF)),
    "solref0.002": Variant("solref 2 ms, solimp 0.95 0.99", _contact((0.002, 1.0), _SOLIMP_STIFF)),
    "solref0.02": Variant("solref 20 ms (MuJoCo's default time constant, softer)", _contact((0.02, 1.0))),
    "timestep0.00025": Variant("timestep 0.25 ms", _timestep(0.00025)),
    "timestep0.001": Variant("timestep 1 ms (= T_s)", _timestep(0.001)),
}
"""Contact-model variants for the options experiment, by name."""


def variant_model(name: str, p: Params, friction: float = DEFAULT_FRICTION) -> mujoco.MjModel:
    """The MuJoCo model of `p` with the named variant's edit applied to build_spec's spec."""
    if name not in VARIANTS:
        raise KeyError(f"unknown variant {name!r}; expected one of {', '.join(VARIANTS)}")
    spec = build_spec(p, friction=friction)
    VARIANTS[name].edit(spec, p)
    return spec.compile()


ROBUSTNESS_STARTS: tuple[tuple[float, float], ...] = ((0.3, 20.0), (0.25, 20.0), (0.28, 20.0), (0.32, 20.0), (0.3, 15.0), (0.3, 30.0))
"""(θ0 [rad], μ) around paper case 3's start (θ0 = 0.3, μ = 20), for the robustness column."""
ROBUSTNESS_DURATION = 5.0
"""[s] Length of the robustness runs: a fall happens within the first second or not at all."""


def _robustness(sc: Scenario, edit: SpecEdit) -> dict[str, str]:
    """Status of case 3 on the MuJoCo plant (variant `edit`) from the starts of ROBUSTNESS_STARTS.

    Keyed "(θ0, μ)"; values are twir_mj.sim.loop statuses ("completed", "fell", "diverged").
    """
    out = {}
    for th0, mu in ROBUSTNESS_STARTS:
        s2 = with_changes(
            sc,
            f"{sc.name} (robustness start θ0 = {th0:g}, μ = {mu:g})",
            duration=min(ROBUSTNESS_DURATION, sc.duration),
            initial_state=sc.initial_state.model_dump() | {"theta": th0},
            plant=sc.plant.model_dump() | {"friction": mu},
        )
        p = s2.plant.params()
        spec = build_spec(p, friction=mu)
        edit(spec, p)
        out[f"({th0:g}, {mu:g})"] = simulate(s2, MujocoPlant(p, spec.compile())).status
    return out


@dataclass(frozen=True)
class VariantCase:
    """One paper case on a variant: MuJoCo's status and the largest differences to the analytic plant."""

    status: str
    contact_event_ms: float  # [ms]
    x: float  # [m]
    theta: float  # [rad]
    psi: float  # [rad]
    d_hat: float  # [N·m]


@dataclass(frozen=True)
class WorstFigures:
    """Worst figures over the completed paper cases of a variant."""

    x: float  # [m]
    theta: float  # [rad]
    psi: float  # [rad]
    d_hat: float  # [N·m]
    slip: float  # slip speed after 50 ms [m/s]
    odometry: float  # relative odometry error
    ratio: float  # |F_t|/F_n


@dataclass(frozen=True)
class RollingWorst:
    """Worst |Δx| [m], |Δθ| [rad], |Δψ| [rad] over the cases that roll throughout (no contact event)."""

    x: float
    theta: float
    psi: float


@dataclass(frozen=True)
class OptionsRow:
    """One variant's row of the options table (see options_experiment for the score and rank)."""

    variant: str
    description: str
    lin_max_rel_diff: float  # worst rel_diff_damping_part of the linearisation
    penetration_nominal: float  # δ at rest, nominal parameters [m]
    cases: dict[str, VariantCase]
    all_completed: bool
    worst: WorstFigures
    worst_rolling: RollingWorst
    score: float  # ∞ if a paper case does not complete
    case3_robustness: dict[str, str] | None  # None when paper_case3 is not among the scenarios
    rank_key: tuple[int, int, float]  # (0 if all complete else 1, −nearby starts completing, score)
    wall_time: float  # [s]


def options_experiment(
    scenarios: Sequence[Scenario],
    analytic: dict[str, SimResult],
    *,
    names: Sequence[str] = tuple(VARIANTS),
    tick: Callable[[], None] | None = None,
) -> list[OptionsRow]:
    """Each variant's agreement figures side by side: linearisation, closed loop, contact.

    The score ranks the variants on what a contact model should reproduce of the paper's model:
    the largest of (i) the worst |Δx|, |Δθ|, |Δψ| over their tolerances in the cases that roll
    throughout (no contact event: a case with a lifted or sliding wheel measures the event, which
    the paper model cannot have, not the contact model's fidelity), (ii) the linearisation residual
    over LIN_REL_TOL, (iii) the odometry error over ODOMETRY_REL_TOL. ∞ if any paper case does not
    complete. The case-3 robustness column (ROBUSTNESS_STARTS) is reported beside it, and the
    variants are ranked by `rank_key`: first every paper case completing, then the number of the
    nearby case-3 starts completing (the analytic plant completes all of them: completing or
    falling is the first thing a plant must agree on), then the score.

    Args:
        scenarios: the paper cases to rerun.
        analytic: each scenario's analytic-plant result, by scenario name (reused).
        names: the variants to run.
        tick: called after each closed-loop run (progress).
    """
    out = []
    case3 = next((sc for sc in scenarios if sc.name == "paper_case3"), None)
    for name in names:
        t0 = time.perf_counter()
        lin = compare_linearization(PAPER, model=variant_model(name, PAPER), printed=False)
        lin_err = max(abs(r.rel_diff_damping_part) for r in lin.entries)
        cases: dict[str, VariantCase] = {}
        worst = {"x": 0.0, "theta": 0.0, "psi": 0.0, "d_hat": 0.0, "slip": 0.0, "odometry": 0.0, "ratio": 0.0}
        rolling = {"x": 0.0, "theta": 0.0, "psi": 0.0}
        completed = True
        for sc in scenarios:
            p = sc.plant.params()
            cl = closed_loop(sc, model=variant_model(name, p, sc.plant.friction), analytic=analytic[sc.name])
            done = cl.status.mujoco == "completed"
            completed &= done
            event = cl.contact.events.event_duration > 0
            d = cl.diffs
            cases[sc.name] = VariantCase(
                status=cl.status.mujoco,
                contact_event_ms=1e3 * cl.contact.events.event_duration,
                x=d.x.max, theta=d.theta.max, psi=d.psi.max, d_hat=d.d_hat.max,
            )
            if tick:
                tick()
            if not done:  # a fallen run's differences measure the fall, not the contact model
                continue
            for k, v in (("x", d.x.max), ("theta", d.theta.max), ("psi", d.psi.max), ("d_hat", d.d_hat.max)):
                worst[k] = max(worst[k], v)
                if k in rolling and not event:
                    rolling[k] = max(rolling[k], v)
            worst["slip"] = max(worst["slip"], cl.contact.summary.max_slip_speed_after_50ms)
            worst["odometry"] = max(worst["odometry"], cl.contact.odometry_rel_error)
            worst["ratio"] = max(worst["ratio"], cl.contact.summary.max_friction_ratio)
        score = max(
            rolling["x"] / CLOSED_LOOP_X_TOL,
            rolling["theta"] / CLOSED_LOOP_THETA_TOL,
            rolling["psi"] / CLOSED_LOOP_PSI_TOL,
            lin_err / LIN_REL_TOL,
            worst["odometry"] / ODOMETRY_REL_TOL,
        )
        score = score if completed else math.inf
        rob = _robustness(case3, VARIANTS[name].edit) if case3 is not None else None
        n_rob = sum(v == "completed" for v in (rob or {}).values())
        out.append(
            OptionsRow(
                variant=name,
                description=VARIANTS[name].description,
                lin_max_rel_diff=lin_err,
                penetration_nominal=rest_penetration(variant_model(name, PAPER), PAPER),
                cases=cases,
                all_completed=completed,
                worst=WorstFigures(**worst),
                worst_rolling=RollingWorst(**rolling),
                score=score,
                case3_robustness=rob,
                # Rank: outcome agreement first (every paper case completes, then as many of the
                # nearby case-3 starts as possible: the analytic plant completes all), then the score.
                rank_key=(0 if completed else 1, -n_rob, score),
                wall_time=time.perf_counter() - t0,
            )
        )
    return out
