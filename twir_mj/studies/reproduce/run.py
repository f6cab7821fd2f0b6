"""One-command reproduction of the paper's §4: `twir reproduce [--out DIR] [--plant mujoco|analytic]`.

Runs every scenarios/paper_case*.yaml (and the ref. [20] comparator, controller kind `hinf_relin`,
on the case-4 circle) on each plant asked for, evaluates the claims table of twir_mj/studies/reproduce/claims.py on
the runs, and writes DIR/<plant>/fig*.png (analogues of Figures 2–6, twir_mj/studies/reproduce/figures.py),
DIR/report.md (the figures shown in it) and DIR/results.json (twir_mj/studies/reproduce/report.py), and
DIR/provenance.json and DIR/index.html (the folder as one page). Each claim's criterion and
thresholds are in twir_mj/studies/reproduce/claims.py, once; the report prints them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twir_mj.studies.reproduce.claims import CLAIMS, COMPARATOR_RUN, evaluate
from twir_mj.errors import ScenarioError, UsageError
from twir_mj.progress import ProgressFn
from twir_mj.studies.reproduce.figures import FIG_FILES
from twir_mj.resources import scenarios_dir
from twir_mj.scenario.schema import Scenario, load_scenario, with_changes

__all__ = [
    "reproduce", "evaluate_claims", "gain_finding", "comparator_scenario", "ClaimResult",
    "SCENARIO_GLOB", "COMPARATOR_KIND", "ALT_Q", "FIG_FILES", "REPORT_FILES",
]

REPORT_FILES = ("report.md", "results.json")
"""What makes a folder a reproduction's (renders/ holds one, beside videos and sweeps)."""

SCENARIO_DIR = scenarios_dir()
SCENARIO_GLOB = "paper_case*.yaml"
COMPARATOR_KIND = "hinf_relin"
COMPARATOR_BASE = "paper_case4_tracking.yaml"
"""The comparator runs on the case-4 circle: this scenario with `controller: {kind: COMPARATOR_KIND}`."""

ALT_Q = (1.50, 0.535, 1.00, 3.00, 0.249, 0.50)
"""A diagonal Q (with R = I) whose LQR gain matches eq. (45) to its printed digits."""


@dataclass
class ClaimResult:
    """One claim of §4 as reproduced: its key, words, measurement, and per plant (value, holds)."""

    key: str
    text: str
    measure: str
    results: dict[str, tuple[str, bool | None]]


# --------------------------------------------------------------------------------------------
# Scenarios and runs


def comparator_scenario(kind: str | None = None) -> Scenario:
    """The case-4 tracking scenario with `controller: {kind}` (default COMPARATOR_KIND), named
    COMPARATOR_RUN. Raises ScenarioError if `kind` is not an accepted controller kind."""
    kind = COMPARATOR_KIND if kind is None else kind
    base = load_scenario(SCENARIO_DIR / COMPARATOR_BASE)
    return with_changes(
        base, f"{COMPARATOR_BASE} with controller {kind}", name=COMPARATOR_RUN, controller={"kind": kind},
        description="Case 4, ref. [20] comparator (derived by twir reproduce: no scenario file)",
    )


def _scenarios(comparator: bool = True) -> tuple[list[Scenario], list[str]]:
    """The paper scenarios (validated) and notes about the comparator (left out if not `comparator`)."""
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
        try:
            scenarios.append(comparator_scenario())
            notes.append(
                f"no scenarios/{SCENARIO_GLOB} uses `{COMPARATOR_KIND}`; the comparator ran on the case-4 "
                f"tracking scenario with `controller: {{kind: {COMPARATOR_KIND}}}` (its default options)"
            )
        except ScenarioError:
            notes.append(
                f"the ref. [20] comparator is missing: `{COMPARATOR_KIND}` is not an accepted controller kind "
                "in twir_mj.scenario.schema, so the paper's comparison with [20] is not reproduced"
            )
    return scenarios, notes


def _simulate(sc: Scenario, plant: str) -> Any:
    """The SimResult of `sc` on `plant`, or the exception its run raised (reported, not fatal)."""
    from twir_mj.sim.loop import simulate

    try:
        return simulate(sc, plant)
    except Exception as exc:  # noqa: BLE001 - one failed run is reported, not fatal
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _run_all(scenarios: list[Scenario], plants: list[str], progress: ProgressFn, workers: int) -> dict[str, dict[str, Any]]:
    """{plant: {scenario name: SimResult or the exception}}, `workers` runs at a time (processes);
    progress(done, total) in runs, after each."""
    tasks = [(sc, p) for p in plants for sc in scenarios]
    # Longest first (the re-linearising comparator), so the pool stays busy.
    tasks.sort(key=lambda t: t[0].controller.kind != COMPARATOR_KIND)
    out: dict[str, dict[str, Any]] = {p: {} for p in plants}
    progress(0, len(tasks))
    if workers <= 1:
        for done, (sc, p) in enumerate(tasks, start=1):
            out[p][sc.name] = _simulate(sc, p)
            progress(done, len(tasks))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            futures = {pool.submit(_simulate, sc, p): (sc, p) for sc, p in tasks}
            for done, fut in enumerate(as_completed(futures), start=1):
                sc, p = futures[fut]
                out[p][sc.name] = fut.result()
                progress(done, len(tasks))
    order = [sc.name for sc in scenarios]
    return {p: {n: out[p][n] for n in order} for p in plants}


# --------------------------------------------------------------------------------------------
# Claims and the eq. (45) finding


def _with_comparator(rs: Mapping[str, Any]) -> Mapping[str, Any]:
    """`rs`, with a scenario file's `hinf_relin` run also under COMPARATOR_RUN (the claims' name)."""
    if COMPARATOR_RUN in rs:
        return rs
    for r in rs.values():
        if not isinstance(r, Exception) and r.scenario.controller.kind == COMPARATOR_KIND:
            return {**rs, COMPARATOR_RUN: r}
    return rs


def _merge(into: dict[str, Any], new: Mapping[str, Any]) -> None:
    """Add `new` to `into`, one level deep (d_conv_time gathers cases 1–3 from two claims)."""
    for k, v in new.items():
        into[k] = {**into[k], **v} if isinstance(v, dict) and isinstance(into.get(k), dict) else v


def evaluate_claims(runs: Mapping[str, Mapping[str, Any]]) -> tuple[list[ClaimResult], dict[str, Any]]:
    """twir_mj.studies.reproduce.claims.CLAIMS on `runs` ({plant: {scenario name: SimResult}}): per claim the value and
    verdict per plant, and per plant the figures measured (for results.json)."""
    figures: dict[str, dict[str, Any]] = {p: {} for p in runs}
    out = []
    for c in CLAIMS:
        results = {}
        for p, rs in runs.items():
            o = evaluate(c, _with_comparator(rs))
            results[p] = (o.value, o.holds)
            _merge(figures[p], o.figures)
        out.append(ClaimResult(c.key, c.paper, f"{c.how} (holds: {c.criterion()})", results))
    return out, figures


def gain_finding() -> dict[str, Any]:
    """Eq. (45) against the LQR gains of the stated Q_c, R_c and of ALT_Q, R = I (control.lqr_gain)."""
    from twir_mj.controllers.paper import PAPER_K, PAPER_QC, PAPER_RC, lqr_gain
    from twir_mj.model.equations import linear_ab
    from twir_mj.model.params import PAPER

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
# The command


def reproduce(out: Path, plants: list[str], *, progress: ProgressFn | None = None, workers: int = 1,
              comparator: bool = True, option: str = "out",
              provenance: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run everything, write figures, results.json, report.md, provenance.json and index.html into
    `out`; return the results.

    Args:
        out: output directory: new, empty, or an earlier reproduction's (REPORT_FILES); UsageError
            otherwise, before any run. Files of the same names are replaced, nothing else is touched.
        plants: plant names ("mujoco", "analytic"); UsageError for none or an unknown one.
        progress: called as progress(done, total) in runs, once before the first and after each.
        workers: runs at a time (worker processes; 1 = in this process); UsageError if < 1.
        comparator: include the ref. [20] comparator (hinf_relin re-linearises every period: slow).
        option: the name `out` goes by in error messages (the CLI's "--out").
        provenance: provenance.json's content (`twir_mj.output.provenance.collect()` at the command's
            start); collected here, as this call starts, when None.
    """
    from twir_mj.plants.api import PLANTS
    from twir_mj.studies.reproduce.figures import write_figures
    from twir_mj.studies.reproduce.report import write_report

    if not plants or any(p not in PLANTS for p in plants):
        raise UsageError(f"plants: expected one or more of {', '.join(PLANTS)} (got {', '.join(map(str, plants)) or 'none'})")
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise UsageError(f"workers: expected a positive number of processes (got {workers!r})")
    from twir_mj.output import provenance as prov
    from twir_mj.output import report_html
    from twir_mj.output.files import RunDirectory

    started = dict(prov.collect() if provenance is None else provenance)
    start = time.perf_counter()
    # `out` is checked before any run (not a file, not the user's folder, writable); everything is
    # written into a hidden folder beside it and moved in at the end: a failure leaves `out` as it was.
    with RunDirectory(Path(out), REPORT_FILES, what="a twir reproduce", option=option, whole=False) as tmp:
        scenarios, notes = _scenarios(comparator)
        runs = _run_all(scenarios, list(plants), progress or (lambda done, total: None), workers)
        claims, figures = evaluate_claims(runs)
        gain = gain_finding()
        shown = [path.relative_to(tmp).as_posix() for p in plants for path in write_figures(runs[p], tmp / p)]
        write_report(tmp, claims, list(plants), notes, gain, runs, figures, time.perf_counter() - start,
                     figure_files=shown)
        prov.write(tmp, started)
        report_html.write_index(tmp, kind="reproduce")  # last: the page shows what the folder holds
    return {"claims": claims, "runs": runs, "gain": gain, "notes": notes, "figures": figures}
