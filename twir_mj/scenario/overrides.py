"""Changing a scenario's keys without copying its file: `--set KEY=VALUE` (dotted keys, YAML values)
and `--duration S`, as Hydra's and the sweep tools' overrides.

`load_with_overrides(path, sets)` reads the file within the bounds of every scenario file, sets each
key, and validates the result like a file: an error in the file names the file; an error at a key
an override set (or below it) names the override (`--set plant.fricton=1: plant.fricton: unknown key
(did you mean 'friction'?)`). Each VALUE is read as YAML (`1.0` a number, `[0, 1]` a list, `{a: 1}` a
mapping, `null` removes nothing but sets null), within the same bounds as a file.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twir_mj.errors import ScenarioError
from twir_mj.scenario.paths import absolute_paths
from twir_mj.scenario.yaml_input import display_source, one_line, parse_yaml, read_yaml

if TYPE_CHECKING:
    from twir_mj.scenario.schema import Scenario

__all__ = ["Override", "parse_override", "set_key", "apply", "load_with_overrides", "MAX_OVERRIDES"]

MAX_OVERRIDES = 100
"""At most this many `--set` options at once (each is a dotted key and a YAML value)."""

Override = tuple[str, Any, str]
"""(dotted key, value, the option as the user wrote it, e.g. "--set plant.friction=1" — for error lines)."""


def parse_override(text: str, option: str = "--set") -> Override:
    """`KEY=VALUE` → (KEY, the YAML value of VALUE, the text). ScenarioError naming the option otherwise."""
    where = f"{option} {one_line(text, 60)}"
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(where, "(value)", "expected KEY=VALUE, e.g. plant.friction=1.0")
    parts = key.split(".")
    if any(not p for p in parts):
        raise ScenarioError(where, one_line(key, 80), "expected a dotted key such as controller.gain (no empty part)")
    return key, parse_yaml(value, where), where


def set_key(data: dict[str, Any], dotted: str, value: Any, source: str) -> None:
    """data[a][b][c] = value for dotted = "a.b.c", making missing mappings on the way.

    Raises ScenarioError(source, dotted, …) where a part on the way holds something that is not a mapping."""
    parts = dotted.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ScenarioError(source, one_line(dotted, 80), f"expected {one_line(part, 40)} to be a mapping (it holds {type(child).__name__})")
        node = child
    node[parts[-1]] = value


def apply(data: Mapping[str, Any], overrides: Sequence[Override]) -> dict[str, Any]:
    """A copy of scenario data with every override set, in order (a later one wins)."""
    out = copy.deepcopy(dict(data))
    for key, value, label in overrides:
        set_key(out, key, value, label)
    return out


def _related(a: str, b: str) -> bool:
    """Whether one dotted key is the other or lies under it."""
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


def load_with_overrides(path: str | Path, sets: Sequence[str] = (), *, duration: float | None = None,
                        seed: int | None = None) -> Scenario:
    """The Scenario of the file at `path` with `--set` texts (KEY=VALUE), `--seed` and `--duration` applied.

    Raises ScenarioError: the file's (naming the file), an override's (naming the option)."""
    from twir_mj.scenario.schema import parse_scenario  # on first use: parsing an override loads no schema

    if len(sets) > MAX_OVERRIDES:
        raise ScenarioError("--set", "(value)", f"expected at most {MAX_OVERRIDES} overrides (got {len(sets)})")
    path = Path(path)
    source = display_source(path)
    data = absolute_paths(read_yaml(path), path.parent)
    overrides = [parse_override(s) for s in sets]
    if duration is not None:
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
            raise ScenarioError("--duration", "(value)", f"expected a positive number of seconds (got {duration!r})")
        overrides.append(("duration", duration, f"--duration {duration:g}"))
    if seed is not None:
        overrides.append(("seed", seed, f"--seed {seed}"))
    if not overrides:
        return parse_scenario(data, source, default_name=path.stem)
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "expected a mapping of keys to values")
    changed = absolute_paths(apply(data, overrides), None)  # a path given on the command line: from the working directory
    try:
        return parse_scenario(changed, source, default_name=path.stem)
    except ScenarioError as err:
        for key, _value, label in reversed(overrides):  # the last override of a key is the one that holds
            if _related(err.key, key):
                raise ScenarioError(label, err.key, err.expected) from None
        raise
