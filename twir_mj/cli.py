"""The `twir` command: parses the command line and runs one subcommand of `twir_mj.commands`.

Exit codes (`twir_mj.errors`): 0 success; 2 bad input, with one line naming the file, the key and
what was expected, and nothing written; 1 anything else (`TWIR_DEBUG=1` shows the traceback).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import Sequence

from twir_mj.commands import compare, linearize, plot, render, reproduce, robot, run, sweep, tune, validate, view
from twir_mj.commands import list as list_
from twir_mj.errors import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, BadInput, UsageError
from twir_mj.progress import is_quiet, set_quiet
from twir_mj.output.provenance import set_command

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "UsageError"]

COMMAND_MODULES = (run, linearize, render, view, plot, reproduce, validate, compare, sweep, tune, robot, list_)
"""The subcommands, in the order `twir --help` lists them."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as every other bad input
        self.exit(EXIT_BAD_INPUT, f"twir: error: {_with_hint(message)}\n")


def _with_hint(message: str) -> str:
    """argparse's message, with "did you mean" after an invalid choice (`twir list robts`)."""
    import re

    from twir_mj.errors import close_names

    m = re.match(r"argument (.+): invalid choice: '(.*)' \(choose from (.*)\)$", message)
    if not m:
        return message
    choices = re.findall(r"'([^']*)'", m[3])
    close = close_names(m[2], choices, n=1)
    return f"{message} (did you mean {close[0]!r}?)" if close else message


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="twir", description="MuJoCo testbed for two-wheeled inverted robots.")
    parser.add_argument("--version", action="version", version=f"twir_mj {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in COMMAND_MODULES:
        module.add_parser(sub)
    for command in sub.choices.values():  # the same flag after any subcommand
        command.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                             help="no progress output (a bar on a terminal, a line per tenth of the work elsewhere)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


def _version() -> str:
    """The installed twir_mj's version (the package metadata's)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("twir_mj")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree that is not installed
        return "unknown (not installed)"


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: outputs in progress are removed, nothing half-written stays."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    was_quiet = is_quiet()
    set_quiet(bool(getattr(args, "quiet", False)))
    set_command(["twir", *(sys.argv[1:] if argv is None else argv)])  # what provenance.json records
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args.func(args))
    except BadInput as exc:
        print(f"twir: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # `twir run … | head`: the reader left; the outputs are already in place
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_FAILURE
    except KeyboardInterrupt as exc:
        print(f"twir: {'terminated' if isinstance(exc, Terminated) else 'interrupted'}", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001 - one line for the user; details with TWIR_DEBUG=1
        if os.environ.get("TWIR_DEBUG"):
            raise
        print(f"twir: error: {type(exc).__name__}: {exc} (set TWIR_DEBUG=1 for a traceback)", file=sys.stderr)
        return EXIT_FAILURE
    finally:
        set_command(None)  # an in-process caller's next collect() records its own argv
        set_quiet(was_quiet)  # --quiet is this command's, not the calling program's


if __name__ == "__main__":
    sys.exit(main())
