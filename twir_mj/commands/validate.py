"""`twir validate [--out DIR] [--perturbation NAME] [--options] [--duration S]`: MuJoCo vs the analytic model."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from twir_mj.errors import EXIT_FAILURE, EXIT_OK, UsageError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="cross-validate MuJoCo against the paper's analytic model; write a report")
    p.add_argument("--out", default="renders/validation", help="output directory (default: renders/validation)")
    p.add_argument("--perturbation", default="all", help="parameter set: none, case3 or all (default: all)")
    p.add_argument("--options", action="store_true", help="also compare contact-model variants side by side (slow)")
    p.add_argument("--duration", type=float, default=None, help="shorten each closed-loop case to this many seconds")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.outputs import RunDirectory
    from twir_mj.params import PERTURBATIONS
    from twir_mj.progress import progress_bar
    from twir_mj.validation import print_table, run_validation, write_report
    from twir_mj.validation.report import REPORT_FILES

    if args.perturbation == "all":
        perts = list(PERTURBATIONS)
    elif args.perturbation in PERTURBATIONS:
        perts = [args.perturbation]
    else:
        raise UsageError(f"--perturbation: expected all or one of {', '.join(PERTURBATIONS)} (got {args.perturbation!r})")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration: expected a positive number of seconds (got {args.duration!r})")
    out = Path(args.out)
    # Checked before any work (not a file, not the user's folder, writable); the report is written
    # into a hidden folder beside it and moved in at the end: a failure leaves `out` as it was.
    staged = RunDirectory(out, REPORT_FILES, what="a twir validate", whole=False)
    command = "twir validate " + " ".join(
        part
        for part in (
            f"--out {args.out}",
            f"--perturbation {args.perturbation}" if args.perturbation != "all" else "",
            f"--duration {args.duration:g}" if args.duration is not None else "",
            "--options" if args.options else "",
        )
        if part
    )
    with staged as tmp:
        update, close = progress_bar("validate")
        try:
            v = run_validation(perts, duration=args.duration, options=args.options, progress=update)
        finally:
            close()
        data = write_report(v, tmp, command)
    print_table(data, out)
    return EXIT_OK if data["passed"] else EXIT_FAILURE
