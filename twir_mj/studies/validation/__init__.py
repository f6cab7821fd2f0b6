"""Cross-validation of the MuJoCo robot against the paper's analytic model (`twir validate`).

Six sections, each a list of checks with a named tolerance and, for every residual, its cause:

1. parameters  — the compiled MjModel's masses, inertias (about the right points and axes), wheel
   radius, track width, damping and gravity against the Params object (nominal and case 3);
2. linearisation — A, B of MuJoCo (twir_mj.plants.linearize) beside the closed forms of eq. (13) and the
   printed eq. (43)–(44); eigenvalues of A and of A − BK with the printed K of eq. (45);
3. open loop   — identical torque inputs on both plants over their valid horizon (until |θ| passes
   OPEN_LOOP_PITCH_LIMIT): zero torque from a tilt, torque pulses, a sinusoidal yaw input;
4. closed loop — every scenarios/paper_case*.yaml on both plants through twir_mj.sim.loop.simulate:
   max and RMS differences of x, θ, ψ and of the observer's estimate d̂;
5. contact     — over the MuJoCo closed-loop runs: slip speed of the contact points, odometry
   against the axle's true path, penetration, number of contacts, each wheel's normal-force
   share and the friction ratio |F_t|/F_n actually used;
6. options     — (`--options`) the same figures for variants of the contact model (collider
   shape, condim, cone, impratio, noslip, solref, timestep), side by side.

Modules: checks (Check, the named tolerances, CAUSES), parameters, linearisation, contacts
(ContactRecorder and the contact figures), open_loop, closed_loop (sections 4–5), variants
(section 6), run (Validation, run_validation); the report writers, which only read those
results: report_json, report_markdown, report_plots, report_summary and report (write_report).
validation.md is generated, never edited by hand. How to read it: docs/validation.md.
"""

from __future__ import annotations

from twir_mj.studies.validation.checks import (
    CAUSES,
    CLOSED_LOOP_DHAT_TOL,
    CLOSED_LOOP_PSI_TOL,
    CLOSED_LOOP_THETA_TOL,
    CLOSED_LOOP_X_TOL,
    CONTACT_EVENT_WINDOW,
    EIG_ABS_FLOOR,
    FRICTION_RATIO_LIMIT,
    LIFTOFF_FRACTION,
    LIN_REL_TOL,
    NORMAL_SHARE_SETTLE,
    NORMAL_SHARE_TOL,
    ODOMETRY_REL_TOL,
    OPEN_LOOP_ANGLE_TOL,
    OPEN_LOOP_PITCH_LIMIT,
    OPEN_LOOP_TFALL_TOL,
    OPEN_LOOP_X_TOL,
    PARAM_ABS_TOL,
    PARAM_REL_TOL,
    SATURATION_FRACTION,
    SLIP_SPEED_TOL,
    TOLERANCES,
    ByPlant,
    Check,
)
from twir_mj.studies.validation.closed_loop import ClosedLoopContact, ClosedLoopRun, Differences, closed_loop, paper_cases
from twir_mj.studies.validation.contacts import (
    ContactEvents,
    ContactLog,
    ContactRecorder,
    ContactSummary,
    Odometry,
    circle_load_share,
    contact_events,
    odometry_vs_path,
)
from twir_mj.studies.validation.linearisation import (
    PRINTED_A2,
    PRINTED_A_DIGIT,
    PRINTED_B2,
    PRINTED_B_DIGIT,
    Linearisation,
    compare_linearization,
    mujoco_ab,
)
from twir_mj.studies.validation.open_loop import OPEN_LOOP_INPUTS, OpenLoopInput, OpenLoopRun, open_loop
from twir_mj.studies.validation.parameters import ModelFacts, check_parameters, model_parameters, rest_penetration
from twir_mj.studies.validation.report import write_report
from twir_mj.studies.validation.report_json import to_json
from twir_mj.studies.validation.report_markdown import to_markdown
from twir_mj.studies.validation.report_summary import print_table
from twir_mj.studies.validation.run import Validation, run_validation
from twir_mj.studies.validation.variants import VARIANTS, OptionsRow, Variant, options_experiment, variant_model

__all__ = [
    # checks and tolerances
    "Check",
    "ByPlant",
    "CAUSES",
    "TOLERANCES",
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
    # 1. parameters
    "model_parameters",
    "check_parameters",
    "rest_penetration",
    "ModelFacts",
    # 2. linearisation
    "PRINTED_A2",
    "PRINTED_B2",
    "PRINTED_A_DIGIT",
    "PRINTED_B_DIGIT",
    "Linearisation",
    "compare_linearization",
    "mujoco_ab",
    # contacts
    "ContactRecorder",
    "ContactLog",
    "ContactSummary",
    "ContactEvents",
    "Odometry",
    "contact_events",
    "odometry_vs_path",
    "circle_load_share",
    # 3. open loop
    "OpenLoopInput",
    "OPEN_LOOP_INPUTS",
    "OpenLoopRun",
    "open_loop",
    # 4–5. closed loop
    "paper_cases",
    "closed_loop",
    "ClosedLoopRun",
    "ClosedLoopContact",
    "Differences",
    # 6. options
    "Variant",
    "VARIANTS",
    "variant_model",
    "OptionsRow",
    "options_experiment",
    # the whole run and its report
    "Validation",
    "run_validation",
    "to_json",
    "to_markdown",
    "print_table",
    "write_report",
]
