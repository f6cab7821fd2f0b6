"""`twir plot DIR`: the plots of an existing run directory (DIR/log.npz + DIR/summary.json).

DIR/log.npz and DIR/summary.json are read within bounds and validated first (`plots.load_run`:
one line and exit 2 for anything the plots cannot use); DIR is checked as an output folder; the
PNGs are drawn into a hidden folder beside DIR and moved in at the end, so a failure leaves DIR
as it was (no PNG of this call in it).
"""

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
    from twir_mj.outputs import RUN_FILES, RunDirectory
    from twir_mj.plots import load_run, plot_run

    directory = Path(args.dir)
    log, summary = load_run(directory)
    staged = RunDirectory(directory, RUN_FILES, what="a twir run", option="DIR", whole=False)
    with staged as tmp:
        names = [p.name for p in plot_run(log, summary, tmp)]
    for name in names:
        print(directory / name)
    return EXIT_OK
