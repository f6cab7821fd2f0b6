"""`twir linearize [--plant mujoco|analytic] [--perturbation NAME] [--gain paper_eq45|lqr] [--json]`.

The linear model ẋ = A x + B u at the upright equilibrium, labelled: A (6×6) and B (6×2) with the
state names (x, theta, psi, dx, dtheta, dpsi) on rows and columns and the input names (tau_L,
tau_R) on B's columns; the eigenvalues of A (open loop) and of A − BK (closed loop) for the gain
chosen; the rank of the controllability matrix [B, AB, …, A⁵B]. `--json` prints the same with
names (`twir_mj.model.equations.linear_summary`; each eigenvalue as a [re, im] pair).

`--plant mujoco` (the default, as in every command): MuJoCo's own step differentiated
(`twir_mj.plants.linearize.mujoco_linearization`: soft contacts, so B is about 0.2 % off eq. 44);
`--plant analytic`: the closed form of eq. (13), which is the printed eq. (43)–(44).
`--gain paper_eq45` (default): eq. (45) as printed (`control.PAPER_K`); `--gain lqr`: the LQR gain
of §4's stated Q_c, R_c designed on the A, B shown (it is not eq. 45: docs/paper_notes.md).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from twir_mj.commands.options import deprecated_flag
from twir_mj.errors import EXIT_OK, UsageError
from twir_mj.plants.api import PLANTS

__all__ = ["add_parser", "GAINS", "format_number", "format_matrix", "format_eigenvalues", "json_summary"]

GAINS = ("paper_eq45", "lqr")
"""--gain: eq. (45) as printed, or LQR of the stated Q_c, R_c on the A, B shown."""
DECIMALS = 4
"""Digits after the point in the text output (the paper prints 2–4)."""

_PLANT_HELP = ("the model linearised (default: mujoco): mujoco = MuJoCo's step differentiated (soft contacts); "
               "analytic = the closed form of eq. (13), i.e. the printed eq. (43)-(44)")


def add_parser(sub: argparse._SubParsersAction) -> None:
    lin = sub.add_parser("linearize", help="print the labelled A, B at upright, eigenvalues and controllability")
    lin.add_argument("--plant", choices=PLANTS, default="mujoco", help=_PLANT_HELP)
    deprecated_flag(lin, "--source", "--plant", dest="plant", choices=PLANTS)
    lin.add_argument("--perturbation", default="none", help="named perturbation (none, case3)")
    lin.add_argument("--gain", choices=GAINS, default="paper_eq45",
                     help="K of the closed loop A - BK: paper_eq45 (default, eq. 45 as printed) or lqr "
                          "(LQR of the stated Q_c, R_c on the A, B shown)")
    lin.add_argument("--json", action="store_true",
                     help="print states, inputs, A, B, eig_A, K, eig_closed_loop ([re, im] pairs), controllability_rank")
    lin.set_defaults(func=_run)


def format_number(v: float, decimals: int = DECIMALS, *, strip: bool = False) -> str:
    """`v` with `decimals` digits after the point (trailing zeros dropped with `strip`); "0" for
    anything that rounds to zero (never "-0" or "-0.0000")."""
    r = round(float(v), decimals) + 0.0  # −0.0 + 0.0 is +0.0
    if r == 0.0:
        return "0"
    text = f"{r:.{decimals}f}"
    return text.rstrip("0").rstrip(".") if strip else text


def format_matrix(M: Any, rows: Sequence[str], cols: Sequence[str]) -> list[str]:
    """The lines of `M` as a table with row and column names, right-aligned."""
    import numpy as np

    cells = [[format_number(v) for v in row] for row in np.asarray(M, dtype=float)]
    width = max([len(c) for c in cols] + [len(v) for row in cells for v in row])
    lead = max(len(r) for r in rows)
    lines = [" " * lead + "".join(f"  {c:>{width}}" for c in cols)]
    lines += [f"{name:<{lead}}" + "".join(f"  {v:>{width}}" for v in row) for name, row in zip(rows, cells)]
    return lines


def format_eigenvalues(values: Sequence[complex]) -> str:
    """Eigenvalues [1/s] on one line, a conjugate pair as `re ± im j`."""
    parts: list[str] = []
    i = 0
    while i < len(values):
        v = complex(values[i])
        re_, im = format_number(v.real, strip=True), format_number(abs(v.imag), strip=True)
        if im == "0":
            parts.append(re_)
        else:
            parts.append(f"{re_} ± {im}j")
            nxt = complex(values[i + 1]) if i + 1 < len(values) else None
            if nxt is not None and abs(nxt - v.conjugate()) <= 1e-9 * max(1.0, abs(v)):
                i += 1  # the conjugate: shown by the ±
        i += 1
    return ", ".join(parts)


def _plain(value: Any) -> Any:
    """JSON-ready: complex → [re, im], −0.0 → 0.0, recursively."""
    if isinstance(value, complex):
        return [value.real + 0.0, value.imag + 0.0]
    if isinstance(value, float):
        return value + 0.0
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def json_summary(summary: dict[str, Any], **context: Any) -> dict[str, Any]:
    """`model.linear_summary`'s mapping as JSON-ready data (eigenvalues as [re, im] pairs),
    preceded by `context` (plant, perturbation, gain)."""
    return _plain({**context, **summary})


def _run(args: argparse.Namespace) -> int:
    from twir_mj.controllers.paper import PAPER_K, PAPER_QC, PAPER_RC, lqr_gain
    from twir_mj.model.equations import linear_summary
    from twir_mj.model.params import PERTURBATIONS, perturbed

    if args.perturbation not in PERTURBATIONS:
        raise UsageError(f"--perturbation: expected one of {', '.join(PERTURBATIONS)} (got {args.perturbation!r})")
    p = perturbed(args.perturbation)
    if args.plant == "analytic":
        from twir_mj.model.equations import linear_ab

        A, B = linear_ab(p)
    else:
        from twir_mj.plants.linearize import mujoco_linearization

        A, B = mujoco_linearization(p)
    K = PAPER_K if args.gain == "paper_eq45" else lqr_gain(A, B, PAPER_QC, PAPER_RC)
    s = linear_summary(A, B, K)
    if args.json:
        print(json.dumps(json_summary(s, plant=args.plant, perturbation=args.perturbation, gain=args.gain)))
        return EXIT_OK
    states, inputs = s["states"], s["inputs"]
    gain_text = "eq. (45) as printed" if args.gain == "paper_eq45" else "LQR of the stated Q_c, R_c on this A, B"
    lines = [
        f"Linear model at the upright equilibrium, dx/dt = A x + B u (plant {args.plant}, perturbation {args.perturbation})",
        "A (row i: d/dt of state i; SI units, rad):", *format_matrix(s["A"], states, states),
        "B (per N m of torque):", *format_matrix(s["B"], states, inputs),
        f"eigenvalues of A (open loop) [1/s]: {format_eigenvalues(s['eig_A'])}",
        f"K (--gain {args.gain}: {gain_text}; u = -K x):", *format_matrix(s["K"], inputs, states),
        f"eigenvalues of A - BK (closed loop) [1/s]: {format_eigenvalues(s['eig_closed_loop'])}",
        f"controllability rank: {s['controllability_rank']} of {len(states)} (rank of [B, AB, ..., A^5 B])",
    ]
    print("\n".join(lines))
    return EXIT_OK
