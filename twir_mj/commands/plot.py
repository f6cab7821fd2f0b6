"""`twir plot DIR`: the plots of an existing run directory (DIR/log.npz + DIR/summary.json)."""

from __future__ import annotations

import argparse
from pathlib import Path

from twir_mj.errors import EXIT_OK

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="plot an existing run (DIR/log.npz + summary.json) into DIR/*.png")
    p.add_argument("dir", help="output directory of `twir run`")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.plots import load_run, plot_run

    log, summary = load_run(Path(args.dir))
    for p in plot_run(log, summary, Path(args.dir)):
        print(p)
    return EXIT_OK
