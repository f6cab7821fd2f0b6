"""`twir plot DIR`: the plots of an existing run directory (DIR/log.npz + DIR/summary.json).

DIR/log.npz and DIR/summary.json are read within bounds and validated first (`plots.load_run`:
one line and exit 2 for anything the plots cannot use); DIR is checked as an output folder; the
PNGs, and DIR/index.html rewritten to show them (`report_html`: a page of everything in DIR), are
drawn into a hidden folder beside DIR and moved in at the end, so a failure leaves DIR as it was
(no PNG of this call in it, its index.html unchanged). An index.html that twir did not write (the
user's own page) is left alone, and the command says so.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from twir_mj.errors import EXIT_OK

__all__ = ["add_parser", "GENERATOR_MARK", "written_by_twir", "stage_index"]

GENERATOR_MARK = b'<meta name="generator" content="twir_mj.output.report_html">'
"""What every page twir_mj.output.report_html writes holds in its <head>."""
_HEAD_BYTES = 4096
"""How much of an index.html is read to find GENERATOR_MARK [bytes]."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="plot an existing run (DIR/log.npz + summary.json) into DIR/*.png and DIR/index.html")
    p.add_argument("dir", help="output directory of `twir run`")
    p.set_defaults(func=_run)


def written_by_twir(page: Path) -> bool:
    """Whether the file `page` is a page twir_mj.output.report_html wrote (GENERATOR_MARK in its head)."""
    try:
        with open(page, "rb") as fh:
            return GENERATOR_MARK in fh.read(_HEAD_BYTES)
    except OSError:
        return False


def stage_index(directory: Path, staged: Path) -> Path | None:
    """Write into `staged` the index.html `directory` will have once the files in `staged` are moved
    into it (each replacing its namesake); return its path, or None when directory/index.html is
    not twir's (then nothing is written). The page is rendered from a throw-away folder of links
    to both folders' files, named so that the page shows `directory`'s name."""
    import os
    import shutil
    import tempfile

    from twir_mj.output.files import PARTIAL_MARK, write_atomic
    from twir_mj.output.report_html import INDEX_HTML, render_index

    directory, staged = Path(directory), Path(staged)
    current = directory / INDEX_HTML
    if current.exists() and not written_by_twir(current):
        return None
    name = Path(os.path.abspath(directory)).name
    view = Path(tempfile.mkdtemp(prefix=f".{name}{PARTIAL_MARK}{os.getpid()}-index-"))
    try:
        new = {p.name: p for p in staged.iterdir()}
        old = {p.name: p for p in directory.iterdir() if not p.name.startswith(".") and p.name != INDEX_HTML}
        for entry, source in (old | new).items():
            target = view / entry
            try:
                target.symlink_to(source.resolve(), target_is_directory=source.is_dir())
            except OSError:  # no symbolic links here: a copy of the file (a run folder holds files)
                if source.is_file():
                    shutil.copy2(source, target)
        text = render_index(view, kind="run")
    finally:
        shutil.rmtree(view, ignore_errors=True)
    path = staged / INDEX_HTML
    write_atomic(path, lambda fh: fh.write(text.encode("utf-8")), ".html")
    return path


def _run(args: argparse.Namespace) -> int:
    from twir_mj.output.files import RUN_FILES, RunDirectory
    from twir_mj.output.plots import load_run, plot_run

    directory = Path(args.dir)
    log, summary = load_run(directory)
    staged = RunDirectory(directory, RUN_FILES, what="a twir run", option="DIR", whole=False)
    with staged as tmp:
        names = [p.name for p in plot_run(log, summary, tmp)]
        index = stage_index(directory, tmp)  # last: the page shows the PNGs above
    for name in names:
        print(directory / name)
    if index is not None:
        print(directory / index.name)
    else:
        print(f"{directory / 'index.html'}: not written by twir; left as it is")
    return EXIT_OK
