"""validation.json: the measurement dataclasses as JSON (no time series; those go into the plots).

NaN and ±∞ become null; complex eigenvalues become [re, im] pairs; matrices nested lists.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import mujoco
import numpy as np

from twir_mj.studies.validation.checks import TOLERANCES, Check, finite_or_none
from twir_mj.studies.validation.closed_loop import ClosedLoopContact, ClosedLoopRun
from twir_mj.studies.validation.linearisation import EigenComparison, EntryComparison, Linearisation
from twir_mj.studies.validation.open_loop import OpenLoopRun
from twir_mj.studies.validation.run import Validation
from twir_mj.studies.validation.variants import OptionsRow

__all__ = ["check_json", "to_json"]


def jsonable(obj: Any) -> Any:
    """Plain JSON values of nested dicts, lists, tuples, numpy arrays and scalars."""
    if isinstance(obj, Check):
        return check_json(obj)
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if np.iscomplexobj(obj):
            return [[finite_or_none(float(z.real)), finite_or_none(float(z.imag))] for z in obj.ravel()]
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return finite_or_none(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def check_json(c: Check) -> dict[str, Any]:
    """One check with its differences and verdict."""
    return {
        "section": c.section,
        "case": c.case,
        "name": c.name,
        "expected": finite_or_none(c.expected),
        "measured": finite_or_none(c.measured),
        "abs_diff": finite_or_none(c.abs_diff),
        "rel_diff": finite_or_none(c.rel_diff),
        "tol": c.tol,
        "tol_kind": c.kind,
        "unit": c.unit,
        "ok": c.ok,
        "nominal_tol": c.nominal_tol,
        "widened": c.widened,
        "cause": c.cause,
    }


_PRINTED_KEYS = ("printed", "abs_diff_printed", "rel_diff_printed")


def _entry(r: EntryComparison) -> dict[str, Any]:
    out = asdict(r)
    if r.printed is None:
        for k in _PRINTED_KEYS:
            del out[k]
    return out


def _eigen(ev: EigenComparison) -> dict[str, Any]:
    out: dict[str, Any] = {"closed_form": ev.closed_form, "mujoco": ev.mujoco, "tol": ev.tol}
    if ev.printed is not None:
        out["printed"] = ev.printed
    return out


def _linearisation(lin: Linearisation) -> dict[str, Any]:
    return {
        "A_mujoco": lin.A_mujoco,
        "B_mujoco": lin.B_mujoco,
        "A_mujoco_C0": lin.A_mujoco_C0,
        "A_closed_form": lin.A_closed_form,
        "B_closed_form": lin.B_closed_form,
        "entries": [_entry(r) for r in lin.entries],
        "eigenvalues": {key: _eigen(ev) for key, ev in lin.eigenvalues.items()},
    }


def _open_loop(r: OpenLoopRun) -> dict[str, Any]:
    return {
        "name": r.name,
        "description": r.description,
        "horizon": r.horizon,
        "t_fall": asdict(r.t_fall),
        "max_abs_diff": asdict(r.max_abs_diff),
        "contact": asdict(r.contact_summary),
    }


def _contact(c: ClosedLoopContact) -> dict[str, Any]:
    """The summary's figures, then the events, widening, odometry and (circle) load share."""
    out = asdict(c.summary) | {
        "events": asdict(c.events),
        "tolerance_widening": asdict(c.tolerance_widening),
        "odometry_max_abs_error": c.odometry_max_abs_error,
        "odometry_final_error": c.odometry_final_error,
        "odometry_rel_error": c.odometry_rel_error,
        "path_length": c.path_length,
        "max_friction_ratio_after_window": c.max_friction_ratio_after_window,
    }
    if c.circle is not None:
        out |= asdict(c.circle)
    return out


def _closed_loop(cl: ClosedLoopRun) -> dict[str, Any]:
    return {
        "scenario": cl.scenario,
        "perturbation": cl.perturbation,
        "status": asdict(cl.status),
        "t_end": asdict(cl.t_end),
        "diffs": asdict(cl.diffs),
        "contact": _contact(cl.contact),
    }


def _options_row(r: OptionsRow) -> dict[str, Any]:
    out = asdict(r)
    if r.case3_robustness is None:
        del out["case3_robustness"]
    return out


def to_json(v: Validation) -> dict[str, Any]:
    """The content of validation.json."""
    checks = v.checks()
    out: dict[str, Any] = {
        "passed": v.passed,
        "n_checks": len(checks),
        "n_failed": sum(not c.ok for c in checks),
        "mujoco_version": mujoco.__version__,
        "perturbations": v.perturbations,
        "model": {name: asdict(facts) for name, facts in v.model.items()},
        "tolerances": TOLERANCES,
        # (the parameter checks are listed here; "checks" below holds every other section's)
        "parameters": {
            name: {"measured": v.measured_parameters[name], "checks": c} for name, c in v.parameters.items()
        },
        "linearisation": {name: _linearisation(lin) for name, lin in v.linearisation.items()},
        "open_loop": {name: [_open_loop(r) for r in runs] for name, runs in v.open_loop.items()},
        "closed_loop": [_closed_loop(cl) for cl in v.closed_loop],
        "options": None if v.options is None else [_options_row(r) for r in v.options],
        "failed": [c for c in checks if not c.ok],
        "checks": [c for c in checks if c.section != "parameters"],
        "wall_time_s": v.wall_time,
    }
    if v.robot is not None:  # `twir validate --robot`: the robot and where its parameters came from
        out["robot"] = v.robot
    return jsonable(out)
