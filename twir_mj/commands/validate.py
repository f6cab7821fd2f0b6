"""`twir validate [-o DIR] [--perturbation NAME] [--options] [--duration S] [--robot ROBOT]`: MuJoCo vs the analytic model.

DIR (default `validation` in the working directory; the committed report is regenerated with
`--out renders/validation`) gets validation.json, validation.md, the figures, provenance.json and
index.html, moved in at the end. `--robot` (a shipped robot's name, a robot YAML or an MJCF)
validates that robot instead of the paper's: its parameters (an MJCF's as extracted, with where
each came from), linearisation, open loop and its closed-loop scenarios."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from twir_mj.commands.options import add_out
from twir_mj.errors import EXIT_FAILURE, EXIT_OK, UsageError

__all__ = ["add_parser", "DEFAULT_OUT"]

DEFAULT_OUT = "validation"
"""--out when none is given: a folder of the working directory, never the committed renders/validation."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="cross-validate MuJoCo against the paper's analytic model; write a report")
    add_out(p, required=False, help=f"output directory (default: {DEFAULT_OUT}; the committed report: "
                                    "--out renders/validation)")
    p.add_argument("--perturbation", default="all", help="parameter set: none, case3 or all (default: all)")
    p.add_argument("--options", action="store_true", help="also compare contact-model variants side by side (slow)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="shorten each closed-loop case to S seconds")
    p.add_argument("--robot", default=None, metavar="ROBOT",
                   help="validate this robot (a shipped name, a robot YAML or an MJCF file) instead of the paper's")
    p.set_defaults(func=_run, out=DEFAULT_OUT)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.output import provenance
    from twir_mj.output import report_html
    from twir_mj.output.files import RunDirectory
    from twir_mj.model.params import PERTURBATIONS
    from twir_mj.progress import progress_bar
    from twir_mj.studies.validation import print_table, run_validation, write_report
    from twir_mj.studies.validation.run import robot_scenarios, run_robot_validation
    from twir_mj.studies.validation.report import REPORT_FILES

    started = provenance.collect()  # the command line and versions, as the command starts
    if args.perturbation == "all":
        perts = list(PERTURBATIONS)
    elif args.perturbation in PERTURBATIONS:
        perts = [args.perturbation]
    else:
        raise UsageError(f"--perturbation: expected all or one of {', '.join(PERTURBATIONS)} (got {args.perturbation!r})")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration: expected a positive number of seconds (got {args.duration!r})")
    if args.robot is not None:
        if args.perturbation != "all" or args.options:
            raise UsageError("--robot: validates the robot's nominal parameters (without --perturbation and --options)")
        from twir_mj.sim.robot import nominal_params

        nominal_params(robot_scenarios(args.robot)[0])  # a robot it cannot read: exit 2 before any work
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
            f"--robot {args.robot}" if args.robot is not None else "",
        )
        if part
    )
    with staged as tmp:
        update, close = progress_bar("validate")
        try:
            if args.robot is not None:
                v = run_robot_validation(args.robot, duration=args.duration, progress=update)
            else:
                v = run_validation(perts, duration=args.duration, options=args.options, progress=update)
        finally:
            close()
        data = write_report(v, tmp, command)
        provenance.write(tmp, started)
        verdict = "PASSED" if data["passed"] else "FAILED"
        report_html.write_index(  # last: the page shows what the folder holds
            tmp, kind="validate",
            intro=f"{verdict}: {data['n_checks'] - data['n_failed']} of {data['n_checks']} checks within their tolerances.",
        )
    print_table(data, out)
    if data.get("robot"):
        _print_robot(data["robot"])
    return EXIT_OK if data["passed"] else EXIT_FAILURE


def _print_robot(rec: dict) -> None:
    """The robot's nominal parameters as validated (an MJCF's as extracted), and where each came from."""
    where = rec.get("mjcf") or rec.get("source") or "inline"
    print(f"  robot {rec['name']} ({rec['kind']}, {where}):")
    sources = rec.get("parameter_sources") or {}
    for key, value in rec["nominal"].items():
        came = sources.get(key, "")
        print(f"    {key:2s} = {value:.6g}  ({came})")
