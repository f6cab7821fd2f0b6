"""Command line: `twir run`, `twir linearize` (and the commands other modules register).

Exit codes (DESIGN.md): 0 success; 2 bad input, with one line naming the file, the key and what
was expected, and nothing written; 1 anything else.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from twir_mj.plants import PLANTS
from twir_mj.scenario import ScenarioError

__all__ = ["main", "EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "UsageError"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(ValueError):
    """Bad command-line input that argparse cannot see (exit 2, one line)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def progress_bar(total_label: str) -> tuple[Callable[[int, int], None], Callable[[], None]]:
    """A tqdm progress callback on stderr when it is a terminal (silent otherwise), and a closer."""
    from tqdm import tqdm

    bar: list[tqdm] = []

    def update(done: int, total: int) -> None:
        if not bar:
            bar.append(tqdm(total=total, desc=total_label, unit="step", disable=not sys.stderr.isatty(), leave=False))
        bar[0].update(done - bar[0].n)

    def close() -> None:
        if bar:
            bar[0].close()

    return update, close


def _cmd_run(args: argparse.Namespace) -> int:
    from twir_mj.metrics import summarize
    from twir_mj.outputs import write_json, write_log
    from twir_mj.scenario import load_scenario
    from twir_mj.sim import simulate

    scenario = load_scenario(args.scenario)
    hooks = [hook for hook in RUN_HOOKS if hook.wanted(args)]
    for hook in hooks:
        hook.check(args)
    update, close = progress_bar(f"{scenario.name} [{args.plant}]")
    try:
        result = simulate(scenario, args.plant, progress=update)
    finally:
        close()
    summary = summarize(result)
    out = Path(args.out)
    write_log(out / "log.npz", result.arrays())
    write_json(out / "summary.json", summary)
    for hook in hooks:
        hook.run(args, result, out)
    _print_summary(summary, out)
    return EXIT_OK


def _print_summary(s: dict, out: Path) -> None:
    status = s["status"] if s["status"] == "completed" else f"{s['status'].upper()} at t = {s['t_end']:.3f} s ({s['reason']})"
    print(f"{s['scenario']} on {s['plant']} ({s['controller']}): {status}")
    print(f"  {'':8s}{'rms':>10s}{'final':>10s}")
    for k in ("x", "theta", "psi"):
        rms, fin = s["rms_error"][k], s["final_error"][k]
        print(f"  {k:8s}{rms if rms is not None else float('nan'):10.4f}{fin if fin is not None else float('nan'):10.4f}")
    print(f"  max |u| = {s['max_abs_torque']:.3f} N·m, wall time {s['wall_time_s']:.2f} s → {out}")


def _cmd_linearize(args: argparse.Namespace) -> int:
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


class RunHook:
    """An optional output of `twir run` (video, plots), registered by the module that makes it."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def wanted(self, args: argparse.Namespace) -> bool:
        return False

    def check(self, args: argparse.Namespace) -> None:
        """Raise UsageError before the run if this output cannot be made (nothing written yet)."""

    def run(self, args: argparse.Namespace, result: object, out: Path) -> None: ...


RUN_HOOKS: list[RunHook] = []
"""Extra outputs of `twir run`; see RunHook."""

COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []
"""Functions adding further subcommands (each sets `func` on its parser)."""


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="twir", description="MuJoCo testbed for two-wheeled inverted robots.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run one scenario headless, write log.npz and summary.json")
    run.add_argument("scenario", help="scenario YAML file")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--plant", choices=PLANTS, default="mujoco", help="plant to simulate (default: mujoco)")
    for hook in RUN_HOOKS:
        hook.add_arguments(run)
    run.set_defaults(func=_cmd_run)

    lin = sub.add_parser("linearize", help="print A, B at the upright equilibrium")
    lin.add_argument("--source", choices=("analytic", "mujoco"), default="analytic")
    lin.add_argument("--perturbation", default="none", help="named perturbation (none, case3)")
    lin.add_argument("--json", action="store_true", help='print {"A": 6×6, "B": 6×2} as JSON')
    lin.set_defaults(func=_cmd_linearize)

    for add in COMMANDS:
        add(sub)
    return parser


def _register_plugins() -> None:
    """Import the modules that register commands and run outputs (kept out of the import graph)."""
    import importlib

    for name in PLUGIN_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise


PLUGIN_MODULES: tuple[str, ...] = ("twir_mj.render", "twir_mj.plots", "twir_mj.reproduce", "twir_mj.validate", "twir_mj.compare")
"""Modules whose import registers CLI commands (render, plots, reproduce, validate, compare)."""


def main(argv: Sequence[str] | None = None) -> int:
    _register_plugins()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ScenarioError, UsageError) as exc:
        print(f"twir: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("twir: interrupted", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001 - one line for the user; details with TWIR_DEBUG=1
        import os

        if os.environ.get("TWIR_DEBUG"):
            raise
        print(f"twir: error: {type(exc).__name__}: {exc} (set TWIR_DEBUG=1 for a traceback)", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
