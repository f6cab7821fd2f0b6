"""report.md and results.json of `twir reproduce`: the claims table per plant (with each claim's
criterion and, where a claim is known not to hold, why), the runs, the figures (shown in place,
Markdown images), the ref. [20] comparator's state and the eq. (45) finding."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from twir_mj.studies.reproduce.claims import CLAIMS, claim
from twir_mj.output.metrics import rms_error
from twir_mj.studies.reproduce.figures import FIG_CAPTIONS, FIG_FILES
from twir_mj.model.state import S

__all__ = ["write_report", "report_text", "results_json", "figures_section"]

_MARK = {True: "**holds**", False: "**does not hold**", None: "not measured"}
_RUN_COLUMNS = (S.X, S.THETA, S.PSI)


def _matrix(K: Sequence[Sequence[float]], digits: int = 3) -> str:
    return "[" + ", ".join("[" + ", ".join(f"{v:+.{digits}f}" for v in row) + "]" for row in K) + "]"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell (|x| would end the cell)."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _gain_section(gain: Mapping[str, Any]) -> list[str]:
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
        "nominal A2, B2 (eq. 43–44), computed with `twir_mj.controllers.paper.lqr_gain`, is",
        "",
        f"    K = {_matrix(gain['K_stated'])}",
        "",
        f"not the printed eq. (45) K = {_matrix(gain['K_eq45'])} (largest difference {gain['max_abs_diff_stated']:.3f}). "
        f"Q = diag({', '.join(f'{v:g}' for v in gain['Q_alt'])}), R = I gives",
        "",
        f"    K = {_matrix(gain['K_alt'], 5)}",
        "",
        f"(largest difference {gain['max_abs_diff_alt']:.1e}; {how}). All runs here use the printed eq. (45).",
        "",
    ]


def _claims_section(claims: Sequence[Any], plants: Sequence[str]) -> list[str]:
    """The claims table (one row per claim, one column per plant) and the known failures."""
    lines = [
        "## Claims",
        "",
        "Criteria and thresholds: `twir_mj/studies/reproduce/claims.py` (`CLAIMS`), which says why each number.",
        "",
        "| claim (§4) | measured | " + " | ".join(plants) + " |",
        "|---|---|" + "---|" * len(plants),
    ]
    for c in claims:
        cells = []
        for p in plants:
            value, holds = c.results[p]
            known = holds is False and not claim(c.key).expected(p)
            cells.append(f"{_cell(value)} — {_MARK[holds]}" + (" (known, see below)" if known else ""))
        lines.append(f"| {_cell(c.text)} | {_cell(c.measure)} | " + " | ".join(cells) + " |")
    known = [c for c in CLAIMS if c.fails_on]
    if known:
        lines += ["", "Claims known not to hold here:", ""]
        lines += [f"- `{c.key}` ({', '.join(c.fails_on)}): {c.why_fails}." for c in known]
    return lines


def _runs_section(plants: Sequence[str], runs: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """One row per scenario: controller, and per plant the status and RMS errors of x, θ, ψ."""
    lines = ["## Runs", "", "| scenario | controller | " + " | ".join(f"{p}: status, RMS x / θ / ψ" for p in plants) + " |",
             "|---|---|" + "---|" * len(plants)]
    for n in dict.fromkeys(n for p in plants for n in runs[p]):
        cells, ctrl = [], ""
        for p in plants:
            r = runs[p].get(n)
            if r is None:
                cells.append("—")
            elif isinstance(r, Exception):
                cells.append(_cell(f"failed: {type(r).__name__}: {r}"))
            else:
                ctrl = r.scenario.controller.kind
                cells.append(f"{r.status} ({r.t_end:.1f} s), " + " / ".join(f"{rms_error(r, i):.3g}" for i in _RUN_COLUMNS))
        lines.append(f"| {n} | {ctrl} | " + " | ".join(cells) + " |")
    return lines


def figures_section(plants: Sequence[str], figure_files: Sequence[str] | None = None) -> list[str]:
    """The report's figures, each shown in place (`![caption](plant/file.png)`, one a line), per
    plant in FIG_FILES order; `figure_files` (folder-relative paths written) limits them to those
    (default: every FIG_FILES figure of every plant)."""
    written = None if figure_files is None else set(figure_files)
    lines = ["## Figures", ""]
    for p in plants:
        figs = [(key, f"{p}/{name}") for key, name in FIG_FILES.items() if written is None or f"{p}/{name}" in written]
        if not figs:
            continue
        lines += [f"### {p}", ""]
        for key, rel in figs:
            lines += [f"![{p}: {FIG_CAPTIONS[key]}]({rel})", ""]
    if len(lines) == 2:
        lines += ["No figure was written.", ""]
    return lines[:-1]


def report_text(claims: Sequence[Any], plants: Sequence[str], notes: Sequence[str], gain: Mapping[str, Any],
                runs: Mapping[str, Mapping[str, Any]], wall: float, figure_files: Sequence[str] | None = None) -> str:
    """report.md: header, claims, runs, figures (`figures_section`), the comparator's state, eq. (45);
    `wall` [s] is the run time."""
    lines = [
        "# Reproduction of the paper's §4",
        "",
        "Generated by `twir reproduce` (twir_mj/studies/reproduce/run.py) from every `scenarios/paper_case*.yaml`, "
        f"on the plant(s): {', '.join(plants)}; {wall:.0f} s wall time. The analogues of Figures 2–6 are shown "
        "below, under Figures (each plant's in its folder).",
        "",
        *_claims_section(claims, plants),
        "",
        *_runs_section(plants, runs),
        "",
        *figures_section(plants, figure_files),
        "",
        "## Ref. [20] comparator",
        "",
        *([f"- {n}" for n in notes] or ["- `hinf_relin` scenario found in scenarios/ and run."]),
        "",
        *_gain_section(gain),
    ]
    return "\n".join(lines)


def _jsonable(v: Any) -> Any:
    """`v` with non-finite floats as None (JSON has no NaN, inf)."""
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def results_json(claims: Sequence[Any], notes: Sequence[str], gain: Mapping[str, Any],
                 figures: Mapping[str, Any]) -> dict[str, Any]:
    """results.json: each claim (words, measurement, criterion, expected outcome, per-plant result),
    the figures measured per plant, the eq. (45) finding and the notes."""
    out = []
    for c in claims:
        spec = claim(c.key)
        out.append({
            "key": c.key, "text": c.text, "measure": c.measure,
            "criteria": [{"quantity": lim.quantity, "op": lim.op, "value": lim.value, "unit": lim.unit}
                         for lim in spec.limits],
            "expected": {p: spec.expected(p) for p in c.results},
            **({"why_fails": spec.why_fails} if spec.fails_on else {}),
            "results": {p: {"value": v, "holds": h} for p, (v, h) in c.results.items()},
        })
    return {"claims": out, "figures": _jsonable(figures), "gain": dict(gain), "notes": list(notes)}


def write_report(out: Path, claims: Sequence[Any], plants: Sequence[str], notes: Sequence[str],
                 gain: Mapping[str, Any], runs: Mapping[str, Mapping[str, Any]], figures: Mapping[str, Any],
                 wall: float, figure_files: Sequence[str] | None = None) -> None:
    """Write out/report.md and out/results.json (`figure_files`: the figures written, relative to `out`)."""
    from twir_mj.output.files import write_atomic, write_json

    text = report_text(claims, plants, notes, gain, runs, wall, figure_files)
    write_atomic(Path(out) / "report.md", lambda fh: fh.write(text.encode("utf-8")), ".md")
    write_json(Path(out) / "results.json", results_json(claims, notes, gain, figures))
