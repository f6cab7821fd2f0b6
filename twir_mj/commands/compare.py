"""`twir compare SCENARIO --controllers a,b,c [-o DIR] [--plant P] [--set KEY=VALUE] [--seed N] [--duration S]`:
one situation, several controllers.

With --out, DIR describes itself: compare.json, compare.png, scenario.yaml (the scenario as run,
overrides applied), provenance.json and index.html, all moved in together at the end."""

from __future__ import annotations

import argparse
from pathlib import Path

from twir_mj.commands.options import add_out, add_plant, add_scenario
from twir_mj.commands.options import load_scenario_arg
from twir_mj.controllers.registry import BUILTIN_KINDS
from twir_mj.errors import EXIT_OK, UsageError

__all__ = ["add_parser", "parse_kinds"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="run one scenario with several controllers; table, compare.json, plots")
    add_scenario(p, duration_help="set the scenario's duration [s] (the same as --set duration=S)")
    p.add_argument("--controllers", required=True,
                   help=f"comma-separated, of: {', '.join(BUILTIN_KINDS)}, a Python factory path/file.py:name or "
                        "pkg.module:name (its code runs), or python (the scenario's own python controller)")
    add_out(p, required=False, help="output directory for compare.json, compare.png, scenario.yaml, provenance.json "
                                    "and index.html (default: print the table only)")
    add_plant(p)
    p.set_defaults(func=_run)


def parse_kinds(text: str) -> list[str]:
    """The controllers of a comma-separated list: built-in kinds, `python`, and factory references
    (a file's path made absolute against the working directory); UsageError on an unknown or
    repeated one."""
    from twir_mj.controllers.python import is_factory_reference
    from twir_mj.scenario.paths import resolve, split_factory

    kinds = []
    for k in (k.strip() for k in text.split(",")):
        if k and is_factory_reference(k):
            where, name, is_file = split_factory(k)
            k = f"{resolve(where, None)}:{name}" if is_file and name else k
        if k:
            kinds.append(k)
    bad = [k for k in kinds if k not in BUILTIN_KINDS and k != "python" and not is_factory_reference(k)]
    if not kinds or bad:
        raise UsageError(f"--controllers: expected a comma-separated list of {', '.join(BUILTIN_KINDS)} or "
                         f"path/file.py:name (got {text!r})")
    if len(set(kinds)) != len(kinds):
        raise UsageError(f"--controllers: each controller once (got {text!r})")
    return kinds


def _run(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from twir_mj.output import provenance
    from twir_mj.output import report_html
    from twir_mj.commands.list import entries
    from twir_mj.studies.compare import COMPARE_JSON, COMPARE_PNG, compare, plot_compare, table
    from twir_mj.output.files import RunDirectory, write_json
    from twir_mj.progress import Progress

    started = provenance.collect()  # the command line and versions, as the command starts
    kinds = parse_kinds(args.controllers)
    scenario = load_scenario_arg(args)  # the file or shipped name, with --set (and --duration) applied
    staged = None
    if args.out:  # checked before any run; every file is moved in together at the end
        staged = RunDirectory(Path(args.out), (COMPARE_JSON, COMPARE_PNG), what="a twir compare", whole=False)
    with staged if staged is not None else nullcontext() as tmp:
        bar = Progress(f"compare {scenario.name} [{args.plant}]", "step")
        try:
            metrics, results = compare(scenario, kinds, args.plant, descriptions=dict(entries("controllers")),
                                       progress=bar.set)
        finally:
            bar.close()
        if tmp is not None:
            write_json(tmp / COMPARE_JSON, metrics)
            plot_compare(results, tmp / COMPARE_PNG)
            provenance.write_scenario(tmp, scenario)
            provenance.write(tmp, started)
            statuses = ", ".join(f"{k} {m['status']}" for k, m in metrics.items())
            report_html.write_index(  # last: the page shows what the folder holds
                tmp, title=f"twir compare: {scenario.name} on {args.plant}", kind="compare",
                intro=f"{scenario.name} on the {args.plant} plant, one run per controller: {statuses}.",
            )
    print(f"{scenario.name} on {args.plant}")
    print(table(metrics))
    if args.out:
        out = Path(args.out)
        print(f"→ {out / COMPARE_JSON}, {out / COMPARE_PNG}, {out / report_html.INDEX_HTML}")
    return EXIT_OK
