"""The claims of the paper's §4 as one table: the paper's words, the runs each needs, how it is
measured, and its criterion, each threshold once (with why that number).

`twir reproduce` (twir_mj/studies/reproduce/run.py) evaluates `CLAIMS` on its runs and renders them;
tests/test_paper_cases.py parametrises over `CLAIMS` × plants and asserts each claim's expected
outcome (`Claim.expected`): it holds, unless the table names the plant in `fails_on` with a reason.

A claim's `measure` maps the runs ({scenario name: SimResult}) to a `Measured`: the scalar
quantities its `limits` judge, the report's text, and the figures kept in results.json. The
metrics themselves (RMS and final errors, the observer's settling time, rates) are those of
twir_mj/output/metrics.py.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from twir_mj.output.metrics import (
    FINAL_WINDOW,
    estimate_rms_error,
    estimate_settling_time,
    final_error,
    max_rate,
    rms_error,
)
from twir_mj.sim.loop import SimResult
from twir_mj.model.state import S

__all__ = ["Limit", "Measured", "Claim", "Outcome", "CLAIMS", "COMPARATOR_RUN", "evaluate", "claim"]

Runs = Mapping[str, Any]
"""{scenario name: SimResult, or the exception its run raised}."""

COMPARATOR_RUN = "paper_case4_hinf_relin"
"""The name under which the ref. [20] comparator's case-4 run (controller `hinf_relin`) is looked up."""

# --------------------------------------------------------------------------------------------
# Measurement settings and thresholds: each number once, with why.

D_BAND = 0.02
"""[N·m] Band for "d̂ has converged": max_i |d̂_i − d_i| ≤ 5 % of eq. (46)'s 0.4 N·m (right-wheel) amplitude."""

BRIEF_S = 0.1
"""[s] "Nonzero only for a short time interval" (case 1, and case 2 "a little longer"): under 7 % of the
closed loop's slowest time constant, 1/0.70 s⁻¹ ≈ 1.4 s for eq. (45)'s gain."""

CASE3_TIME = (1.5, 2.5)
"""[s] "About 2 seconds for convergence" (case 3), read as 2 s to the nearest second."""

CASE3_SMALL = 0.01
"""[N·m] "With a small error": RMS(d̂ − d) after convergence ≤ 2.5 % of the 0.4 N·m amplitude, half of
D_BAND (the band alone bounds it by D_BAND, so a limit at or above D_BAND would test nothing)."""

PERF_TOL = 0.15
"""Relative change of the RMS errors of x, θ, ψ from case 1 that is still "the same performance …
a little bit different" (cases 2, 3): a change the eye sees on Fig. 4, not a different response."""

FINAL_TOL = 1e-3
"""[m, rad, m/s, rad/s] Mean |error| over the last FINAL_WINDOW s that counts as "converged to zero":
1 mm / 1 mrad, under 0.1 % of the 1.5 m move and 0.25 % of the 0.4 rad heading step."""

OSC_RATIO = 10.0
"""Std of x and θ over the last half of the run, plain LQR against the observer run: "oscillations
of position and tilt angle" are at least an order of magnitude more motion than with the observer."""

HEADING_OFF = 0.1
"""[rad] Mean |ψ − ψ_d| over the last half of the run for "the divergence of the heading angle from
the setpoint": a quarter of the 0.4 rad setpoint step."""

SMOOTH_AFTER = 0.5
"""[s] "Smooth control signals" is judged after the observer's start transient (the paper's Fig. 2(a)
zoom on the first short interval; here d̂ settles within the first few ms)."""

SMOOTH_RATIO = 2.0
"""max |du/dt| after SMOOTH_AFTER against the injected disturbance's own max |dd/dt| (eq. 46:
0.8 N·m/s): compensating d needs 1×; the feedback may add as much again, an impulse far more."""

BETTER = 1.0
"""Ratio (proposed law / the other) below which "better" holds: lower is better, by any margin (the
paper gives none)."""

_TRACKED = {S.X: "x", S.THETA: "θ", S.PSI: "ψ"}
"""The tracking errors the claims compare (figure keys use these names)."""

_RATES = {S.DX: "ẋ", S.DTHETA: "θ̇", S.DPSI: "ψ̇"}
"""Their derivatives (case 4: "… and their derivatives converge to zero")."""

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}
_OP_TEXT = {"<": "<", "<=": "≤", ">": ">", ">=": "≥"}


# --------------------------------------------------------------------------------------------
# The table's types


@dataclass(frozen=True)
class Limit:
    """One criterion of a claim: measured `quantity` `op` `value` [unit]; a None measurement fails."""

    quantity: str
    op: Literal["<", "<=", ">", ">="]
    value: float
    unit: str
    label: str
    """The quantity in the report's words, e.g. "case 1"."""

    def holds(self, measured: float | None) -> bool:
        return measured is not None and bool(_OPS[self.op](measured, self.value))

    def text(self) -> str:
        return f"{self.label} {_OP_TEXT[self.op]} {self.value:g}{_unit(self.unit)}"


def _unit(unit: str) -> str:
    return unit if unit in ("", "×") else f" {unit}"


@dataclass(frozen=True)
class Measured:
    """What a claim's `measure` returns: the quantities its limits judge, the report's text, figures."""

    quantities: Mapping[str, float | None]
    text: str
    figures: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Claim:
    """One claim of §4: the paper's words, the runs it needs, how it is measured and its criterion."""

    key: str
    paper: str
    """The claim, in (nearly) the paper's words."""
    runs: tuple[str, ...]
    """Scenario names the measurement needs (completed runs)."""
    how: str
    """How it is measured, in words."""
    measure: Callable[[Runs], Measured]
    limits: tuple[Limit, ...]
    """All must hold for the claim to hold."""
    fails_on: tuple[str, ...] = ()
    """Plants on which the claim is known not to hold; `why_fails` says why."""
    why_fails: str = ""

    def __post_init__(self) -> None:
        if bool(self.fails_on) != bool(self.why_fails):
            raise ValueError(f"claim {self.key}: fails_on and why_fails go together")

    def expected(self, plant: str) -> bool:
        """Whether the claim is expected to hold on `plant` (False only where `fails_on` says so)."""
        return plant not in self.fails_on

    def criterion(self) -> str:
        """The limits in words, e.g. "case 1 < 0.1 s", "1.5 ≤ time ≤ 2.5 s" (a lower and upper bound in a row)."""
        parts, lims = [], list(self.limits)
        while lims:
            lo = lims.pop(0)
            if lims and lo.op in (">", ">=") and lims[0].op in ("<", "<=") and lims[0].quantity == lo.quantity:
                hi = lims.pop(0)
                parts.append(f"{lo.value:g} {_OP_TEXT[lo.op.replace('>', '<')]} {lo.label} "
                             f"{_OP_TEXT[hi.op]} {hi.value:g}{_unit(hi.unit)}")
            else:
                parts.append(lo.text())
        return ", ".join(parts)

    def judge(self, m: Measured) -> bool:
        return all(lim.holds(m.quantities.get(lim.quantity)) for lim in self.limits)


@dataclass(frozen=True)
class Outcome:
    """A claim evaluated on one plant's runs: the report's text, whether it holds (None: not measured)."""

    value: str
    holds: bool | None
    figures: Mapping[str, Any] = field(default_factory=dict)


def evaluate(c: Claim, runs: Runs) -> Outcome:
    """Measure `c` on `runs` and judge it; a missing, failed or unfinished run gives holds = None."""
    for name in c.runs:
        r = runs.get(name)
        if r is None:
            return Outcome(f"run missing or failed: {name}", None)
        if isinstance(r, Exception):
            return Outcome(f"run missing or failed: {name} ({r})", None)
        if r.status != "completed":
            return Outcome(f"run missing or failed: {name} ({r.status})", None)
    m = c.measure(runs)
    return Outcome(m.text, c.judge(m), m.figures)


def claim(key: str) -> Claim:
    """The claim named `key` (KeyError if none)."""
    for c in CLAIMS:
        if c.key == key:
            return c
    raise KeyError(key)


# --------------------------------------------------------------------------------------------
# Measurements (one per claim)


def _fmt(v: float | None, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "never"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def _estimate_cases_1_2(rs: Runs) -> Measured:
    r1, r2 = rs["paper_case1"], rs["paper_case2"]
    t1, t2 = estimate_settling_time(r1, D_BAND), estimate_settling_time(r2, D_BAND)
    delay = t2 - t1 if t1 is not None and t2 is not None else None
    return Measured(
        {"t_case1": t1, "t_case2": t2, "delay": delay},
        f"case 1: {_fmt(t1, 's')}; case 2: {_fmt(t2, 's')}",
        {"d_conv_time": {"paper_case1": t1, "paper_case2": t2}},
    )


def _estimate_case_3(rs: Runs) -> Measured:
    r3 = rs["paper_case3"]
    t3 = estimate_settling_time(r3, D_BAND)
    err = estimate_rms_error(r3, t3 if t3 is not None else r3.t_end)
    return Measured(
        {"t_case3": t3, "rms_after": err},
        f"{_fmt(t3, 's')}, then RMS error {_fmt(err, 'N·m', 2)}",
        {"d_conv_time": {"paper_case3": t3}, "case3_d_rms_error_after_convergence": err},
    )


def _rms_rel(r: SimResult, base: SimResult) -> dict[str, float]:
    """RMS error of x, θ, ψ relative to `base`'s, minus 1 (0 = the same)."""
    return {k: rms_error(r, i) / max(rms_error(base, i), 1e-12) - 1 for i, k in _TRACKED.items()}


def _final_max(r: SimResult, components: Mapping[S, str] = _TRACKED) -> float:
    return max(final_error(r, i) for i in components)


def _case1_performance(rs: Runs) -> Measured:
    r1 = rs["paper_case1"]
    figures: dict[str, Any] = {}
    parts, worst_rel, worst_final = [], 0.0, _final_max(r1)
    for name in ("paper_case2", "paper_case3"):
        r, case = rs[name], name.removeprefix("paper_")
        rel, fin = _rms_rel(r, r1), _final_max(r)
        figures[f"rms_rel_to_case1_{case}"] = rel
        worst_rel = max(worst_rel, *(abs(v) for v in rel.values()))
        worst_final = max(worst_final, fin)
        parts.append(f"{case.replace('case', 'case ')}: RMS " + ", ".join(f"{k} {v:+.1%}" for k, v in rel.items())
                     + f"; final max {fin:.1e}")
    figures["rms_case1"] = {k: rms_error(r1, i) for i, k in _TRACKED.items()}
    parts.append(f"case 1 final max {_final_max(r1):.1e}")
    return Measured({"rms_change": worst_rel, "final": worst_final}, "; ".join(parts), figures)


def _plain_lqr(rs: Runs) -> Measured:
    r3, r0 = rs["paper_case3"], rs["paper_case3_lqr_only"]
    half0, half3 = r0.t >= r0.t_end / 2, r3.t >= r3.t_end / 2
    osc = {k: float(np.std(r0.x[half0, i]) / max(np.std(r3.x[half3, i]), 1e-12)) for i, k in ((S.X, "x"), (S.THETA, "θ"))}
    psi_off = float(np.mean(np.abs(r0.x[half0, S.PSI] - r0.x_ref[half0, S.PSI])))
    psi_off_dob = float(np.mean(np.abs(r3.x[half3, S.PSI] - r3.x_ref[half3, S.PSI])))
    return Measured(
        {"oscillation": min(osc.values()), "heading_offset": psi_off},
        f"std ratio x {osc['x']:.0f}×, θ {osc['θ']:.0f}×; mean |ψ − ψ_d| {psi_off:.3f} rad (with observer {psi_off_dob:.1e})",
        {"lqr_only_oscillation_ratio": osc, "lqr_only_heading_offset": psi_off, "dob_heading_offset": psi_off_dob},
    )


def _tracking_vs_state_feedback(rs: Runs) -> Measured:
    rt, rsf = rs["paper_case4_tracking"], rs["paper_case4_state_feedback"]
    rms = {k: {"tracking": rms_error(rt, i), "state_feedback": rms_error(rsf, i)} for i, k in _TRACKED.items()}
    ratio = max(v["tracking"] / max(v["state_feedback"], 1e-12) for v in rms.values())
    text = "RMS tracking vs state feedback: " + ", ".join(
        f"{k} {v['tracking']:.2g} vs {v['state_feedback']:.2g}" for k, v in rms.items())
    return Measured({"rms_ratio": ratio}, text, {"case4_rms": rms})


def _tracking_final(rs: Runs) -> Measured:
    rt = rs["paper_case4_tracking"]
    fin = {k: final_error(rt, i) for i, k in _TRACKED.items()}
    fin_rates = {k: final_error(rt, i) for i, k in _RATES.items()}
    text = ", ".join(f"{k} {v:.1e}" for k, v in (fin | fin_rates).items())
    return Measured({"final": max((fin | fin_rates).values())}, text,
                    {"case4_tracking_final": fin, "case4_tracking_final_rates": fin_rates})


def _smooth(rs: Runs) -> Measured:
    rt = rs["paper_case4_tracking"]
    Ts = rt.scenario.control_period
    du, dd = max_rate(rt.u, Ts), max_rate(rt.d_true, Ts)
    late = rt.t[1:] > SMOOTH_AFTER
    after, first, dist = float(du[late].max()), float(du[~late].max()), float(dd.max())
    return Measured(
        {"rate_ratio": after / dist if dist > 0 else None},
        f"max |du/dt| after {SMOOTH_AFTER} s {after:.2f} N·m/s (disturbance {dist:.2f}); first {SMOOTH_AFTER} s {first:.0f} N·m/s",
        {"case4_max_du_dt": {"first": first, "after": after, "disturbance": dist}},
    )


def _ref20_steady_state(rs: Runs) -> Measured:
    rt, rh = rs["paper_case4_tracking"], rs[COMPARATOR_RUN]
    th = {"tracking": final_error(rt, S.THETA), "comparator": final_error(rh, S.THETA)}
    return Measured(
        {"ratio": th["tracking"] / max(th["comparator"], 1e-12)},
        f"final |θ − θ_d| tracking {th['tracking']:.1e} vs [20] {th['comparator']:.1e} rad",
        {"comparator_final_theta": th},
    )


def _ref20_smoothness(rs: Runs) -> Measured:
    rt, rh = rs["paper_case4_tracking"], rs[COMPARATOR_RUN]
    rate = {n: float(max_rate(r.u, r.scenario.control_period).max()) for n, r in (("tracking", rt), ("comparator", rh))}
    note = " (the tracking law's peak is its observer's start transient)" if rate["tracking"] > rate["comparator"] else ""
    return Measured(
        {"ratio": rate["tracking"] / max(rate["comparator"], 1e-12)},
        f"max |du/dt| tracking {rate['tracking']:.0f} vs [20] {rate['comparator']:.0f} N·m/s{note}",
        {"comparator_max_du_dt": rate},
    )


# --------------------------------------------------------------------------------------------
# The table

CLAIMS: tuple[Claim, ...] = (
    Claim(
        key="estimate_converges_cases_1_2",
        paper="Case 1: d̂ is nonzero only briefly (the Taylor remainder Δ of eq. 8); case 2: d̂ → d, a little later than case 1.",
        runs=("paper_case1", "paper_case2"),
        how=f"time after which max|d̂ − d| ≤ {D_BAND} N·m",
        measure=_estimate_cases_1_2,
        limits=(Limit("t_case1", "<", BRIEF_S, "s", "case 1"),
                Limit("t_case2", "<", BRIEF_S, "s", "case 2"),
                Limit("delay", ">=", 0.0, "s", "case 2 − case 1")),
    ),
    Claim(
        key="estimate_converges_case_3",
        paper="Case 3: the estimate converges in about 2 s with a small error.",
        runs=("paper_case3",),
        how=f"time after which max|d̂ − d| ≤ {D_BAND} N·m, then RMS(d̂ − d)",
        measure=_estimate_case_3,
        limits=(Limit("t_case3", ">=", CASE3_TIME[0], "s", "time"),
                Limit("t_case3", "<=", CASE3_TIME[1], "s", "time"),
                Limit("rms_after", "<", CASE3_SMALL, "N·m", "RMS")),
    ),
    Claim(
        key="observer_keeps_case1_performance",
        paper="With the observer, cases 2 and 3 keep the performance of case 1 (case 3 a little different).",
        runs=("paper_case1", "paper_case2", "paper_case3"),
        how=f"RMS error of x, θ, ψ relative to case 1; mean |e| over the last {FINAL_WINDOW:g} s, cases 1–3",
        measure=_case1_performance,
        limits=(Limit("rms_change", "<=", PERF_TOL, "", "|RMS change|"),
                Limit("final", "<", FINAL_TOL, "m, rad", "final errors")),
    ),
    Claim(
        key="plain_lqr_fails_case_3",
        paper="Case 3 without the observer: position and tilt oscillate and the heading diverges from the setpoint.",
        runs=("paper_case3", "paper_case3_lqr_only"),
        how="last half of the run: std of x, θ against the observer run, and mean |ψ − ψ_d|",
        measure=_plain_lqr,
        limits=(Limit("oscillation", ">=", OSC_RATIO, "×", "std ratio"),
                Limit("heading_offset", ">", HEADING_OFF, "rad", "mean |ψ − ψ_d|")),
    ),
    Claim(
        key="tracking_beats_state_feedback",
        paper="Case 4 (circle): the tracking law (39) performs better than the state feedback law (31).",
        runs=("paper_case4_tracking", "paper_case4_state_feedback"),
        how="RMS error of x [m], θ, ψ [rad], tracking / state feedback",
        measure=_tracking_vs_state_feedback,
        limits=(Limit("rms_ratio", "<", BETTER, "", "largest ratio"),),
    ),
    Claim(
        key="tracking_errors_converge",
        paper="Case 4: the tracking errors (x, θ, ψ and their derivatives) converge to zero quickly and the robot follows the circle closely.",
        runs=("paper_case4_tracking",),
        how=f"mean |e| over the last {FINAL_WINDOW:g} s of x, θ, ψ, ẋ, θ̇, ψ̇",
        measure=_tracking_final,
        limits=(Limit("final", "<", FINAL_TOL, "m, rad, m/s, rad/s", "each"),),
    ),
    Claim(
        key="smooth_control",
        paper="Case 4: the tracking controller's control signals are smooth.",
        runs=("paper_case4_tracking",),
        how=f"max |du/dt| after {SMOOTH_AFTER} s / the disturbance's own max |dd/dt|",
        measure=_smooth,
        limits=(Limit("rate_ratio", "<=", SMOOTH_RATIO, "×", "ratio"),),
    ),
    Claim(
        key="tracking_beats_ref20_steady_state",
        paper="Case 4: the tracking law has a smaller steady-state tilt error than ref. [20].",
        runs=("paper_case4_tracking", COMPARATOR_RUN),
        how=f"mean |θ − θ_d| over the last {FINAL_WINDOW:g} s, tracking / `hinf_relin`",
        measure=_ref20_steady_state,
        limits=(Limit("ratio", "<", BETTER, "", "ratio"),),
    ),
    Claim(
        key="tracking_smoother_than_ref20",
        paper="Case 4: the tracking law's control is smoother than ref. [20]'s (which has impulse-type control).",
        runs=("paper_case4_tracking", COMPARATOR_RUN),
        how="max |du/dt| over the whole run, tracking / `hinf_relin`",
        measure=_ref20_smoothness,
        limits=(Limit("ratio", "<=", BETTER, "", "ratio"),),
        fails_on=("mujoco", "analytic"),
        why_fails=("the observer's start transient (first few ms, d̂ jumping to the compound disturbance) "
                   "drives the tracking law's |du/dt| to about 290 N·m/s against the comparator's 10; after "
                   f"{SMOOTH_AFTER} s it is 0.8 N·m/s (claim smooth_control)"),
    ),
)
