"""Errors a user's input can cause, and the exit codes of the `twir` command.

Exit codes: 0 success; 2 bad input (one line naming the file or option, the key and what was
expected; nothing written); 1 anything else. Library code raises `BadInput` (or a subclass) for
anything a user's value caused; the CLI turns it into exit 2 and one line.
"""

from __future__ import annotations

__all__ = ["EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "BadInput", "UsageError", "ScenarioError"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class BadInput(ValueError):
    """Input the program cannot use: its message is the whole one-line explanation (exit 2)."""


class UsageError(BadInput):
    """Bad command-line input that argparse cannot see (an option's value, a missing file)."""


class ScenarioError(BadInput):
    """A scenario that cannot be used: names the file, the key and what was expected."""

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source, self.key, self.expected = source, key, expected
        super().__init__(f"{source}: {key}: {expected}")
