"""One-command reproduction of the paper's §4: `twir reproduce [--out DIR] [--plant mujoco|analytic]`.

Runs every scenarios/paper_case*.yaml on each plant asked for (default: both), writes analogues
of the paper's Figures 2–6 (DIR/<plant>/fig*.png), DIR/results.json (every measured figure) and
DIR/report.md: for each claim §4 makes, the measured figure and whether it holds, per plant; the
state of the ref. [20] comparator (controller kind `hinf_relin`); and the finding on eq. (45)
against the stated Q_c, R_c, computed here with control.lqr_gain.

Criteria (each claim's test, in one place; the report prints them):
- "converges": the estimation error max_i |d̂_i − d_i| enters a band and stays there; the band
  is D_BAND (a small fraction of eq. 46's 0.6 N·m peak) and the convergence time is when it
  enters for good. In case 3 the observer estimates the *compound* disturbance (eq. 46 plus the
  model error); its "small error" is the RMS of d̂ − d after the convergence time.
- "same performance as case 1": RMS errors of x, θ, ψ within PERF_TOL of case 1's, and final
  errors (mean |e| over the last second) below FINAL_TOL.
- "plain LQR oscillates and the heading diverges from the setpoint": over the last half of the
  run the std of x and θ is OSC_RATIO× the observer run's, and the mean |ψ − ψ_d| exceeds
  HEADING_OFF.
- "tracking law beats state feedback": lower RMS error in each of x, θ, ψ on the circle.
- "smooth control signals": after the first SMOOTH_AFTER s, max |du/dt| ≤ SMOOTH_RATIO × the
  max |dd/dt| of the injected disturbance itself (no impulses beyond following d).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from twir_mj.errors import UsageError
from twir_mj.resources import scenarios_dir
from twir_mj.state import S

__all__ = ["reproduce", "evaluate_claims", "gain_finding", "Claim", "SCENARIO_GLOB", "ALT_Q"]

SCENARIO_DIR = scenarios_dir()
SCENARIO_GLOB = "paper_case*.yaml"
COMPARATOR_KIND = "hinf_relin"

D_BAND = 0.02  # [N·m]
PERF_TOL = 0.15  # relative
FINAL_TOL = 1e-3  # [m], [rad]
OSC_RATIO = 10.0
HEADING_OFF = 0.05  # [rad]
SMOOTH_AFTER = 0.5  # [s]
SMOOTH_RATIO = 2.0
CASE3_TIME = (0.5, 4.0)  # "about 2 s" accepted as 0.5–4 s
CASE3_SMALL = 0.05  # [N·m] RMS after convergence, < 10 % of eq. 46's amplitude

ALT_Q = (1.50, 0.535, 1.00, 3.00, 0.249, 0.50)
"""A diagonal Q (with R = I) whose LQR gain matches eq. (45) to its printed digits."""

CASES_SETPOINT = ("paper_case1", "paper_case2", "paper_case3")
FIG_FILES = {
    "fig2": "fig2_left_disturbance.png",
    "fig3": "fig3_right_disturbance.png",
    "fig4": "fig4_states.png",
    "fig5": "fig5_case4_errors.png",
    "fig6": "fig6_case4_trajectory.png",
}


@dataclass
class Claim:
    """One claim of §4: what the paper says, what is measured, and per plant (value, holds)."""

    key: str
    text: str
    measure: str
    results: dict[str, tuple[str, bool | None]]


# --------------------------------------------------------------------------------------------
# Runs


def _scenarios(comparator: bool = True) -> tuple[list[Any], list[str]]:
    """The paper scenarios (validated) and notes about the comparator (left out if not `comparator`)."""
    from twir_mj.scenario import ScenarioError, load_scenario, parse_scenario

    scenarios, notes = [], []
    files = sorted(SCENARIO_DIR.glob(SCENARIO_GLOB))
    if not files:
        raise UsageError(f"{SCENARIO_DIR}: expected {SCENARIO_GLOB} scenario files (none found)")
    for f in files:
        try:
            scenarios.append(load_scenario(f))
        except ScenarioError as exc:
            notes.append(f"`{f.name}` could not be loaded: {exc}")
    if not comparator:
        scenarios = [s for s in scenarios if s.controller.kind != COMPARATOR_KIND]
        notes.append("the ref. [20] comparator was left out of this reproduction (--no-comparator)")
    elif not any(s.controller.kind == COMPARATOR_KIND for s in scenarios):
        base = SCENARIO_DIR / "paper_case4_tracking.yaml"
        data = yaml.safe_load(base.read_text(encoding="utf-8"))
        data["controller"] = {"kind": COMPARATOR_KIND}
        data["description"] = "Case 4, ref. [20] comparator (derived by twir reproduce: no scenario file)"
        try:
            scenarios.append(parse_scenario(data, f"{base.name} with controller {COMPARATOR_KIND}", "paper_case4_hinf_relin"))
            notes.append(
                f"no scenarios/{SCENARIO_GLOB} uses `{COMPARATOR_KIND}`; the comparator ran on the case-4 "
                f"tracking scenario with `controller: {{kind: {COMPARATOR_KIND}}}` (its default options)"
            )
        except ScenarioError:
            notes.append(
                f"the ref. [20] comparator is missing: `{COMPARATOR_KIND}` is not an accepted controller kind "
                "in twir_mj.scenario, so the paper's comparison with [20] is not reproduced"
            )
    return scenarios, notes


def _simulate(sc, plant: str):
    from twir_mj.sim import simulate

    try:
        return simulate(sc, plant)
    except Exception as exc:  # noqa: BLE001 - one failed run is reported, not fatal
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _run_all(scenarios, plants: list[str], progress, jobs: int) -> dict[str, dict[str, Any]]:
    """{plant: {scenario name: SimResult or the exception}}, `jobs` runs at a time (processes)."""
    tasks = [(sc, p) for p in plants for sc in scenarios]
    # Longest first (the re-linearising comparator), so the pool stays busy.
    tasks.sort(key=lambda t: t[0].controller.kind != COMPARATOR_KIND)
    out: dict[str, dict[str, Any]] = {p: {} for p in plants}
    if jobs <= 1:
        for sc, p in tasks:
            out[p][sc.name] = _simulate(sc, p)
            progress(sc.name, p)
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(_simulate, sc, p): (sc, p) for sc, p in tasks}
            for fut in as_completed(futures):
                sc, p = futures[fut]
                out[p][sc.name] = fut.result()
                progress(sc.name, p)
    order = [sc.name for sc in scenarios]
    return {p: {n: out[p][n] for n in order} for p in plants}


# --------------------------------------------------------------------------------------------
# Measured figures


def _conv_time(r, band: float) -> float | None:
    from twir_mj.metrics import settling_time

    return settling_time(r.t, np.max(np.abs(r.d_hat - r.d_true), axis=1), band)


def _rms(r, i: int) -> float:
    return float(np.sqrt(np.mean((r.x[:, i] - r.x_ref[:, i]) ** 2)))


def _final(r, i: int) -> float:
    tail = r.t >= r.t_end - 1.0
    return float(np.mean(np.abs(r.x[tail, i] - r.x_ref[tail, i])))


def _ok(r) -> bool:
    return not isinstance(r, Exception) and r.status == "completed"


def _fmt(v: float | None, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "never"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


_NAMES = {S.X: "x", S.THETA: "θ", S.PSI: "ψ"}


def evaluate_claims(runs: dict[str, dict[str, Any]]) -> tuple[list[Claim], dict[str, Any]]:
    """The claims of §4 and the figures measured on `runs` ({plant: {scenario name: SimResult}})."""
    plants = list(runs)
    claims: list[Claim] = []
    figures: dict[str, Any] = {p: {} for p in plants}

    def add(key, text, measure, fn):
        res = {}
        for p in plants:
            try:
                res[p] = fn(runs[p], figures[p])
            except KeyError as exc:
                res[p] = (f"run missing or failed: {exc}", None)
        claims.append(Claim(key, text, measure, res))

    def need(rs, *names):
        for n in names:
            if n not in rs or not _ok(rs[n]):
                raise KeyError(n if n not in rs else f"{n} ({rs[n] if isinstance(rs[n], Exception) else rs[n].status})")
        return [rs[n] for n in names]

    def c1(rs, fig):
        r1, r2 = need(rs, "paper_case1", "paper_case2")
        t1, t2 = _conv_time(r1, D_BAND), _conv_time(r2, D_BAND)
        fig["d_conv_time"] = {"paper_case1": t1, "paper_case2": t2}
        holds = t1 is not None and t2 is not None and t1 < 1.0 and t2 >= t1
        return f"case 1: {_fmt(t1, 's')}; case 2: {_fmt(t2, 's')}", holds

    add("estimate_converges_cases_1_2",
        "Case 1: d̂ is nonzero only briefly (the Taylor remainder Δ of eq. 8); case 2: d̂ → d, a little later than case 1.",
        f"time after which max|d̂ − d| ≤ {D_BAND} N·m (holds: case 1 < 1 s, case 2 ≥ case 1)", c1)

    def c2(rs, fig):
        (r3,) = need(rs, "paper_case3")
        t3 = _conv_time(r3, D_BAND)
        after = r3.t >= (t3 if t3 is not None else r3.t_end)
        err = float(np.sqrt(np.mean((r3.d_hat[after] - r3.d_true[after]) ** 2))) if after.any() else None
        fig["d_conv_time"] = {**fig.get("d_conv_time", {}), "paper_case3": t3}
        fig["case3_d_rms_error_after_convergence"] = err
        holds = t3 is not None and CASE3_TIME[0] <= t3 <= CASE3_TIME[1] and err is not None and err < CASE3_SMALL
        return f"{_fmt(t3, 's')}, then RMS error {_fmt(err, 'N·m', 2)}", holds

    add("estimate_converges_case_3",
        "Case 3: the estimate converges in about 2 s with a small error.",
        f"time after which max|d̂ − d| ≤ {D_BAND} N·m, then RMS(d̂ − d) (holds: {CASE3_TIME[0]}–{CASE3_TIME[1]} s and < {CASE3_SMALL} N·m)",
        c2)

    def c3(rs, fig):
        r1, r2, r3 = need(rs, "paper_case1", "paper_case2", "paper_case3")
        parts, holds = [], True
        for name, r in (("case 2", r2), ("case 3", r3)):
            rel = {k: _rms(r, i) / max(_rms(r1, i), 1e-12) - 1 for i, k in _NAMES.items()}
            fin = max(_final(r, i) for i in _NAMES)
            fig[f"rms_rel_to_case1_{name.replace(' ', '')}"] = rel
            holds &= all(abs(v) <= PERF_TOL for v in rel.values()) and fin < FINAL_TOL
            parts.append(f"{name}: RMS " + ", ".join(f"{k} {v:+.1%}" for k, v in rel.items()) + f"; final max {fin:.1e}")
        fig["rms_case1"] = {k: _rms(r1, i) for i, k in _NAMES.items()}
        return "; ".join(parts), holds

    add("observer_keeps_case1_performance",
        "With the observer, cases 2 and 3 keep the performance of case 1 (case 3 a little different).",
        f"RMS error of x, θ, ψ relative to case 1 (holds: within ±{PERF_TOL:.0%}, final errors < {FINAL_TOL:g})", c3)

    def c4(rs, fig):
        r3, r0 = need(rs, "paper_case3", "paper_case3_lqr_only")
        half0, half3 = r0.t >= r0.t_end / 2, r3.t >= r3.t_end / 2
        osc = {k: float(np.std(r0.x[half0, i]) / max(np.std(r3.x[half3, i]), 1e-12)) for i, k in ((S.X, "x"), (S.THETA, "θ"))}
        psi_off = float(np.mean(np.abs(r0.x[half0, S.PSI] - r0.x_ref[half0, S.PSI])))
        psi_off_dob = float(np.mean(np.abs(r3.x[half3, S.PSI] - r3.x_ref[half3, S.PSI])))
        fig["lqr_only_oscillation_ratio"] = osc
        fig["lqr_only_heading_offset"] = psi_off
        fig["dob_heading_offset"] = psi_off_dob
        holds = all(v >= OSC_RATIO for v in osc.values()) and psi_off > HEADING_OFF
        return (f"std ratio x {osc['x']:.0f}×, θ {osc['θ']:.0f}×; mean |ψ − ψ_d| {psi_off:.3f} rad "
                f"(with observer {psi_off_dob:.1e})"), holds

    add("plain_lqr_fails_case_3",
        "Case 3 without the observer: position and tilt oscillate and the heading diverges from the setpoint.",
        f"last half of the run: std of x, θ vs the observer run (holds: ≥ {OSC_RATIO:g}×) and mean |ψ − ψ_d| (holds: > {HEADING_OFF} rad)",
        c4)

    def c5(rs, fig):
        rt, rs_ = need(rs, "paper_case4_tracking", "paper_case4_state_feedback")
        parts, holds = [], True
        fig["case4_rms"] = {}
        for i, k in _NAMES.items():
            a, b = _rms(rt, i), _rms(rs_, i)
            fig["case4_rms"][k] = {"tracking": a, "state_feedback": b}
            holds &= a < b
            parts.append(f"{k} {a:.2g} vs {b:.2g}")
        return "RMS tracking vs state feedback: " + ", ".join(parts), holds

    add("tracking_beats_state_feedback",
        "Case 4 (circle): the tracking law (39) performs better than the state feedback law (31).",
        "RMS error of x [m], θ, ψ [rad] (holds: tracking lower in each)", c5)

    def c6(rs, fig):
        (rt,) = need(rs, "paper_case4_tracking")
        fin = {k: _final(rt, i) for i, k in _NAMES.items()}
        fig["case4_tracking_final"] = fin
        return ", ".join(f"{k} {v:.1e}" for k, v in fin.items()), all(v < FINAL_TOL for v in fin.values())

    add("tracking_errors_converge",
        "Case 4: the tracking errors converge to zero quickly and the robot follows the circle closely.",
        f"mean |e| over the last second (holds: < {FINAL_TOL:g} in each)", c6)

    def c7(rs, fig):
        (rt,) = need(rs, "paper_case4_tracking")
        Ts = rt.scenario.control_period
        du = np.max(np.abs(np.diff(rt.u, axis=0)), axis=1) / Ts
        dd = np.max(np.abs(np.diff(rt.d_true, axis=0)), axis=1) / Ts
        late = rt.t[1:] > SMOOTH_AFTER
        fig["case4_max_du_dt"] = {"first": float(du[~late].max()), "after": float(du[late].max()), "disturbance": float(dd.max())}
        holds = du[late].max() <= SMOOTH_RATIO * dd.max()
        return (f"max |du/dt| after {SMOOTH_AFTER} s {du[late].max():.2f} N·m/s (disturbance {dd.max():.2f}); "
                f"first {SMOOTH_AFTER} s {du[~late].max():.0f} N·m/s"), bool(holds)

    add("smooth_control",
        "Case 4: the tracking controller's control signals are smooth.",
        f"max |du/dt| after {SMOOTH_AFTER} s (holds: ≤ {SMOOTH_RATIO:g}× the disturbance's own max |dd/dt|)", c7)


    def comparator_runs(rs):
        names = [n for n in rs if rs[n] is not None and not isinstance(rs[n], Exception)
                 and rs[n].scenario.controller.kind == COMPARATOR_KIND]
        failed = [n for n in rs if isinstance(rs[n], Exception) and COMPARATOR_KIND in n]
        if failed and not names:
            raise KeyError(f"{failed[0]} ({rs[failed[0]]})")
        if not names:
            raise KeyError("comparator (hinf_relin)")
        (rt,) = need(rs, "paper_case4_tracking")
        rh = rs[names[0]]
        if rh.status != "completed":
            raise KeyError(f"{names[0]} ({rh.status})")
        return rt, rh

    def c8(rs, fig):
        rt, rh = comparator_runs(rs)
        th = {"tracking": _final(rt, S.THETA), "comparator": _final(rh, S.THETA)}
        fig["comparator_final_theta"] = th
        return f"final |θ − θ_d| tracking {th['tracking']:.1e} vs [20] {th['comparator']:.1e} rad", th["tracking"] < th["comparator"]

    add("tracking_beats_ref20_steady_state",
        "Case 4: the tracking law has a smaller steady-state tilt error than ref. [20].",
        "tracking vs `hinf_relin`: mean |θ − θ_d| over the last second (holds: tracking lower)", c8)

    def c9(rs, fig):
        rt, rh = comparator_runs(rs)
        Ts = rt.scenario.control_period
        rate = {n: float(np.max(np.abs(np.diff(r.u, axis=0))) / Ts) for n, r in (("tracking", rt), ("comparator", rh))}
        fig["comparator_max_du_dt"] = rate
        return (f"max |du/dt| tracking {rate['tracking']:.0f} vs [20] {rate['comparator']:.0f} N·m/s"
                + (" (the tracking law's peak is its observer's start transient)" if rate["tracking"] > rate["comparator"] else ""),
                rate["tracking"] <= rate["comparator"])

    add("tracking_smoother_than_ref20",
        "Case 4: the tracking law's control is smoother than ref. [20]'s (which has impulse-type control).",
        "tracking vs `hinf_relin`: max |du/dt| over the whole run (holds: tracking ≤)", c9)
    return claims, figures


def gain_finding() -> dict[str, Any]:
    """Eq. (45) against the LQR gains of the stated Q_c, R_c and of ALT_Q, R = I (control.lqr_gain)."""
    from twir_mj.control import PAPER_K, PAPER_QC, PAPER_RC, lqr_gain
    from twir_mj.model import linear_ab
    from twir_mj.params import PAPER

    A, B = linear_ab(PAPER)
    K_stated = lqr_gain(A, B, PAPER_QC, PAPER_RC)
    K_alt = lqr_gain(A, B, np.diag(ALT_Q), np.eye(2))
    return {
        "K_eq45": PAPER_K.tolist(),
        "Q_stated": np.diag(PAPER_QC).tolist(),
        "K_stated": K_stated.tolist(),
        "max_abs_diff_stated": float(np.max(np.abs(K_stated - PAPER_K))),
        "Q_alt": list(ALT_Q),
        "K_alt": K_alt.tolist(),
        "max_abs_diff_alt": float(np.max(np.abs(K_alt - PAPER_K))),
        "alt_matches_printed_digits": bool(np.array_equal(np.round(K_alt, 3), PAPER_K)),
        "alt_within_last_digit": bool(np.max(np.abs(K_alt - PAPER_K)) <= 1e-3),
        "alt_matches_truncated": bool(np.array_equal(np.trunc(K_alt * 1000) / 1000, PAPER_K)),
    }


# --------------------------------------------------------------------------------------------
# Figures


def _figures(rs: dict[str, Any], out: Path) -> list[Path]:
    from twir_mj.plots import new_figure, reference_path_xy, save_figure

    written = []
    zoom_s = 0.5
    set_runs = [(n, rs[n]) for n in CASES_SETPOINT if n in rs and not isinstance(rs[n], Exception)]
    for key, wheel, side in (("fig2", 0, "Left"), ("fig3", 1, "Right")):
        fig, ax = new_figure(1, 2, size=(11.0, 4.5))
        for col, span in ((0, zoom_s), (1, None)):
            a = ax[0, col]
            for n, r in set_runs:
                sel = r.t <= span if span else slice(None)
                (line,) = a.plot(r.t[sel], r.d_true[sel, wheel], lw=1.0, label=f"{n[6:]}: d")
                a.plot(r.t[sel], r.d_hat[sel, wheel], "--", color=line.get_color(), lw=1.2, label=f"{n[6:]}: d̂")
            a.set_xlabel("t [s]")
            a.set_ylabel(f"{side.lower()} wheel disturbance [N·m]")
            a.set_title(f"({'a' if col == 0 else 'b'}) {'first %g s' % zoom_s if span else 'full simulation time'}")
            a.grid(alpha=0.3)
        ax[0, 1].legend(fontsize=8, ncol=2)
        fig.suptitle(f"Fig. {key[-1]} analogue: {side} wheel disturbance and its estimate, cases 1–3")
        written.append(save_figure(fig, out / FIG_FILES[key]))

    fig, ax = new_figure(3, 1, size=(9.0, 8.0))
    runs4 = set_runs + [(n, rs[n]) for n in ("paper_case3_lqr_only",) if n in rs and not isinstance(rs[n], Exception)]
    for row, (i, label) in enumerate(((S.X, "(a) position x [m]"), (S.THETA, "(b) tilt θ [rad]"), (S.PSI, "(c) heading ψ [rad]"))):
        a = ax[row, 0]
        for n, r in runs4:
            a.plot(r.t, r.x[:, i], lw=1.2, label=n[6:].replace("_lqr_only", " without observer"))
        if runs4:
            a.plot(runs4[0][1].t, runs4[0][1].x_ref[:, i], "k:", lw=1.0, label="setpoint")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8, ncol=3)
    ax[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Fig. 4 analogue: position, tilt and heading")
    written.append(save_figure(fig, out / FIG_FILES["fig4"]))

    c4 = [(n, rs[n]) for n in rs if n.startswith("paper_case4") and not isinstance(rs[n], Exception)]
    label4 = lambda n: n.removeprefix("paper_case4_").replace("_", " ")  # noqa: E731
    fig, ax = new_figure(2, 2, size=(11.0, 7.0))
    for a, (i, label) in zip(ax.ravel(), ((S.X, "(a) position error [m]"), (S.THETA, "(b) tilt error [rad]"),
                                        (S.DX, "(c) velocity error [m/s]"), (S.DTHETA, "(d) pitch rate error [rad/s]"))):
        for n, r in c4:
            a.plot(r.t, r.x[:, i] - r.x_ref[:, i], lw=1.0, label=label4(n))
        a.set_title(label)
        a.set_xlabel("t [s]")
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    fig.suptitle("Fig. 5 analogue: case 4 (circle) errors")
    written.append(save_figure(fig, out / FIG_FILES["fig5"]))

    fig, ax = new_figure(2, 2, size=(11.0, 9.0))
    a = ax[0, 0]
    for n, r in c4:
        a.plot(r.pos_xy[:, 0], r.pos_xy[:, 1], lw=1.2, label=label4(n))
    if c4:
        r = c4[0][1]
        ref = reference_path_xy(r.t, r.x_ref, r.dx_ref, r.pos_xy[0])
        a.plot(ref[:, 0], ref[:, 1], "k:", label="desired")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("(a) trajectories (floor, world frame) [m]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    for a, i, label in ((ax[0, 1], S.PSI, "(b) heading error [rad]"), (ax[1, 1], S.DPSI, "(d) yaw rate error [rad/s]")):
        for n, r in c4:
            a.plot(r.t, r.x[:, i] - r.x_ref[:, i], lw=1.0, label=label4(n))
        a.set_title(label)
        a.set_xlabel("t [s]")
        a.grid(alpha=0.3)
    a = ax[1, 0]
    if "paper_case4_tracking" in rs and not isinstance(rs["paper_case4_tracking"], Exception):
        r = rs["paper_case4_tracking"]
        a.plot(r.t, r.u[:, 0], label="τ_L")
        a.plot(r.t, r.u[:, 1], label="τ_R")
        a.legend(fontsize=8)
    a.set_title("(c) control signals of the tracking controller [N·m]")
    a.set_xlabel("t [s]")
    a.grid(alpha=0.3)
    fig.suptitle("Fig. 6 analogue: case 4 trajectory, heading and control")
    written.append(save_figure(fig, out / FIG_FILES["fig6"]))
    return written


# --------------------------------------------------------------------------------------------
# Report


def _matrix(K) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{v:+.3f}" for v in row) + "]" for row in K) + "]"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell (|x| would end the cell)."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _gain_section(gain: dict) -> list[str]:
    """The report's section on eq. (45) against the stated weights (lines of Markdown)."""
    if gain["alt_matches_printed_digits"]:
        how = "equal to eq. (45) when rounded to its printed three decimals"
    elif gain["alt_matches_truncated"]:
        how = ("equal to eq. (45) when *truncated* to three decimals (rounded, two entries differ by one "
               "unit in the last digit: the paper appears to have truncated)")
    elif gain["alt_within_last_digit"]:
        how = "eq. (45) to within one unit of its last printed digit"
    else:
        how = "**not** eq. (45) at its printed digits"
    return [
        "## Eq. (45) and the stated weights",
        "",
        f"The LQR gain of the stated Q_c = diag({', '.join(f'{v:g}' for v in gain['Q_stated'])}), R_c = I on the "
        "nominal A2, B2 (eq. 43–44), computed with `twir_mj.control.lqr_gain`, is",
        "",
        f"    K = {_matrix(gain['K_stated'])}",
        "",
        f"not the printed eq. (45) K = {_matrix(gain['K_eq45'])} (largest difference {gain['max_abs_diff_stated']:.3f}). "
        f"Q = diag({', '.join(f'{v:g}' for v in gain['Q_alt'])}), R = I gives",
        "",
        "    K = [" + ", ".join("[" + ", ".join(f"{v:+.5f}" for v in row) + "]" for row in gain["K_alt"]) + "]",
        "",
        f"(largest difference {gain['max_abs_diff_alt']:.1e}; {how}). All runs here use the printed eq. (45).",
        "",
    ]


def _report(claims: list[Claim], plants: list[str], notes: list[str], gain: dict, runs: dict, wall: float) -> str:
    mark = {True: "**holds**", False: "**does not hold**", None: "not measured"}
    lines = [
        "# Reproduction of the paper's §4",
        "",
        "Generated by `twir reproduce` (twir_mj/reproduce.py) from every `scenarios/paper_case*.yaml`, "
        f"on the plant(s): {', '.join(plants)}; {wall:.0f} s wall time. Figures: "
        + ", ".join(f"[{p}/{f}]({p}/{f})" for p in plants for f in (FIG_FILES["fig2"], FIG_FILES["fig4"], FIG_FILES["fig6"])) + " and the others in each plant's folder.",
        "",
        "## Claims",
        "",
        "| claim (§4) | measured | " + " | ".join(plants) + " |",
        "|---|---|" + "---|" * len(plants),
    ]
    for c in claims:
        cells = [f"{_cell(c.results[p][0])} — {mark[c.results[p][1]]}" for p in plants]
        lines.append(f"| {_cell(c.text)} | {_cell(c.measure)} | " + " | ".join(cells) + " |")
    lines += ["", "## Runs", "", "| scenario | controller | " + " | ".join(f"{p}: status, RMS x / θ / ψ" for p in plants) + " |",
              "|---|---|" + "---|" * len(plants)]
    names = list(dict.fromkeys(n for p in plants for n in runs[p]))
    for n in names:
        cells, ctrl = [], ""
        for p in plants:
            r = runs[p].get(n)
            if r is None:
                cells.append("—")
            elif isinstance(r, Exception):
                cells.append(_cell(f"failed: {type(r).__name__}: {r}"))
            else:
                ctrl = r.scenario.controller.kind
                cells.append(f"{r.status} ({r.t_end:.1f} s), " + " / ".join(f"{_rms(r, i):.3g}" for i in _NAMES))
        lines.append(f"| {n} | {ctrl} | " + " | ".join(cells) + " |")
    lines += ["", "## Ref. [20] comparator", ""]
    lines += [f"- {n}" for n in notes] or ["- `hinf_relin` scenario found in scenarios/ and run."]
    lines += ["", *_gain_section(gain)]
    return "\n".join(lines)


def reproduce(out: Path, plants: list[str], *, progress=None, jobs: int = 1, comparator: bool = True) -> dict[str, Any]:
    """Run everything, write figures, results.json and report.md into `out`; return the results.

    Args:
        out: output directory.
        plants: plant names ("mujoco", "analytic").
        progress: called as progress(scenario name, plant) after each run.
        jobs: runs at a time (worker processes; 1 = in this process).
        comparator: include the ref. [20] comparator (hinf_relin re-linearises every period: slow).
    """
    from twir_mj.outputs import write_atomic, write_json

    start = time.perf_counter()
    scenarios, notes = _scenarios(comparator)
    cb = progress or (lambda name, plant: None)
    runs = _run_all(scenarios, plants, cb, jobs)
    claims, figures = evaluate_claims(runs)
    gain = gain_finding()
    for p in plants:
        _figures(runs[p], Path(out) / p)
    wall = time.perf_counter() - start
    text = _report(claims, plants, notes, gain, runs, wall)
    write_atomic(Path(out) / "report.md", lambda fh: fh.write(text.encode("utf-8")), ".md")
    results = {
        "claims": [{"key": c.key, "text": c.text, "measure": c.measure,
                    "results": {p: {"value": v, "holds": h} for p, (v, h) in c.results.items()}} for c in claims],
        "figures": _jsonable(figures),
        "gain": gain,
        "notes": notes,
    }
    write_json(Path(out) / "results.json", results)
    return {"claims": claims, "runs": runs, "gain": gain, "notes": notes, "figures": figures}


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
