"""Errors a user's input can cause, and the exit codes of the `twir` command.

Exit codes: 0 success; 2 bad input (one line naming the file or option, the key and what was
expected; nothing written); 1 anything else. Library code raises `BadInput` (or a subclass) for
anything a user's value caused; the CLI turns it into exit 2 and one line.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "BadInput", "UsageError", "ScenarioError", "close_names", "did_you_mean"]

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


def close_names(word: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """The names among `candidates` a user most likely meant by `word`: the same ignoring case, those
    it is the start of, then difflib's closest; at most `n`, best first."""
    names = sorted(set(candidates))
    w = word.lower()
    prefixed = [c for c in names if c.lower() != w and c.lower().startswith(w) and len(w) >= 3]
    by_lower = {c.lower(): c for c in names}
    similar = [by_lower[c] for c in difflib.get_close_matches(w, list(by_lower), n=n, cutoff=0.6)]
    exact_case = [c for c in names if c.lower() == w and c != word]
    out: list[str] = []
    for c in exact_case + prefixed + similar:
        if c not in out and c != word:  # never the word itself
            out.append(c)
    return out[:n]


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """' (did you mean 'x'?)' for the name the user most likely meant (`close_names`), else ''."""
    close = close_names(word, candidates, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
