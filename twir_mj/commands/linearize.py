"""`twir linearize [--source analytic|mujoco] [--perturbation NAME] [--json]`: A, B at upright."""

from __future__ import annotations

import argparse
import json

from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    lin = sub.add_parser("linearize", help="print A, B at the upright equilibrium")
    lin.add_argument("--source", choices=("analytic", "mujoco"), default="analytic")
    lin.add_argument("--perturbation", default="none", help="named perturbation (none, case3)")
    lin.add_argument("--json", action="store_true", help='print {"A": 6×6, "B": 6×2} as JSON')
    lin.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from twir_mj.params import PERTURBATIONS, perturbed

    if args.perturbation not in PERTURBATIONS:
        raise UsageError(f"--perturbation: expected one of {', '.join(PERTURBATIONS)} (got {args.perturbation!r})")
    p = perturbed(args.perturbation)
    if args.source == "analytic":
        from twir_mj.model import linear_ab

        A, B = linear_ab(p)
    else:
        from twir_mj.linearize import mujoco_linearization

        A, B = mujoco_linearization(p)
    if args.json:
        print(json.dumps({"A": np.asarray(A).tolist(), "B": np.asarray(B).tolist()}))
    else:
        with np.printoptions(precision=4, suppress=True, linewidth=120):
            print(f"A ({args.source}, perturbation {args.perturbation}):\n{A}\nB:\n{B}")
    return EXIT_OK
