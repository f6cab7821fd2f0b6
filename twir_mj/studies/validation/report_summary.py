"""The short summary `twir validate` prints: one line per parameter set and per paper case."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from twir_mj.studies.validation.report_markdown import best_variant, format_value

__all__ = ["print_table"]


def print_table(data: dict[str, Any], out: Path) -> None:
    """A short summary of to_json's content on stdout: one line per parameter set and case."""
    checks = data["checks"]

    def status(pred: Callable[[dict[str, Any]], bool]) -> str:
        sel = [c for c in checks if pred(c)]
        bad = sum(not c["ok"] for c in sel)
        return f"{len(sel) - bad}/{len(sel)} ok"

    print(f"validation: {'PASSED' if data['passed'] else 'FAILED'} ({data['n_checks'] - data['n_failed']}/{data['n_checks']} checks) → {out}")
    for name in data["perturbations"]:
        lin = data["linearisation"][name]["entries"]
        worst = max(lin, key=lambda r: abs(r["rel_diff_damping_part"]))
        pc = data["parameters"][name]["checks"]
        params_status = f"{sum(c['ok'] for c in pc)}/{len(pc)} ok"
        print(f"  {name:6s} parameters {params_status:10s}"
              f" linearisation {status(lambda c: c['section'] in ('linearisation', 'eigenvalues') and c['case'] == name):10s}"
              f" (worst {worst['entry']} {100 * worst['rel_diff_damping_part']:+.2f} %)"
              f" open loop {status(lambda c: c['section'] == 'open_loop' and c['case'] == name)}")
    print(f"  {'case':28s}{'|Δx| m':>10s}{'|Δθ| rad':>10s}{'|Δψ| rad':>10s}{'|Δd̂| N·m':>11s}{'max Ft/Fn':>10s}  checks")
    for cl in data["closed_loop"]:
        d = cl["diffs"]
        print(f"  {cl['scenario']:28s}{d['x']['max']:10.2e}{d['theta']['max']:10.2e}{d['psi']['max']:10.2e}{d['d_hat']['max']:11.2e}"
              f"{cl['contact']['max_friction_ratio']:10.3g}  {status(lambda c, n=cl['scenario']: c['case'] == n)}")
    for c in data["failed"]:
        print(f"  FAILED {c['section']}/{c['case']}: {c['name']} = {format_value(c['measured'])} {c['unit']} (tol {format_value(c['tol'])})")
    if data.get("options"):
        best = best_variant(data["options"])
        print(f"  options: best-ranked variant {best['variant']} (score {format_value(best['score'], '.3g')}, "
              f"case 3 from {-best['rank_key'][1]}/{len(best.get('case3_robustness') or {})} nearby starts)")
