"""The sweep file: its schema (`SweepSpec`), its bounds, and loading it with its base scenario.

A sweep file (YAML) names a base scenario and how to vary it:

    base: paper_case3                  # a shipped scenario's name, or a path relative to this file
    set: {duration: 5.0}               # dotted keys set in every run (optional)
    controllers: [lqr_dob, lqr]        # each run once per controller kind (optional)
    grid:                              # full factorial (optional)
      plant.perturbation_scale.M: [0.0, 0.5, 1.0, 1.5]
      initial_state.theta: [0.2, 0.3]
    random:                            # seeded draws, crossed with the grid (optional)
      n: 20
      seed: 0
      method: latin_hypercube          # or uniform
      ranges: {plant.friction: [0.6, 1.0], sensor.noise_std.theta: [0.0, 0.002]}

`load_sweep` validates the file, reads its base scenario and applies the command line's `--set`
overrides to it (`parse_overrides`), and refuses (one line) keys of the sweep that overlap and a
sweep larger than its bounds: what a sweep may expand to is bounded (runs, characters of the
values, of a run's scenario, of the results file: the MAX_* constants below). What the file
expands to is `twir_mj.studies.sweep.expansion`; the rest of the sweep is described in the
package's docstring (`twir_mj.studies.sweep`).
"""

from __future__ import annotations

import importlib
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Sequence

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator

from twir_mj._moved import warn_moved
from twir_mj.controllers.registry import CONTROLLER_KINDS
from twir_mj.errors import ScenarioError
from twir_mj.scenario.overrides import MAX_OVERRIDES, Override, parse_override, set_key
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.paths import absolute_paths, absolute_value
from twir_mj.scenario.yaml_input import one_line, read_yaml

__all__ = ["SweepSpec", "RandomSpec", "load_sweep", "parse_overrides", "count_runs", "MAX_RUNS", "MAX_AXIS_CHARS",
           "MAX_VALUES_CHARS", "MAX_SCENARIO_CHARS", "LINE_OVERHEAD", "MAX_RESULTS_BYTES"]

MAX_RUNS = 100_000
"""Most runs one sweep may expand to (each is a whole simulation)."""
MAX_AXIS_CHARS = 100_000
"""Most characters of all the axes' keys and values together, as JSON (a grid of 10⁵ short values)."""
MAX_VALUES_CHARS = 4096
"""Most characters of one run's values as JSON (what each result line repeats): ~100 short axes."""
MAX_SCENARIO_CHARS = 64 * 1024
"""Most characters of one run's scenario as JSON, aliases expanded (the base with the sweep's
`set`): each run's copy is built, validated and sent to a worker; shipped scenarios are < 2 KB."""
LINE_OVERHEAD = 1200
"""Bytes of a result line besides its values, at most about: id, controller, plant, status, the
summary figures (~600 bytes), a reason (a failed run's is cut to 400 characters)."""
MAX_RESULTS_BYTES = 128 * 1024**2
"""Most bytes of results.jsonl, read back whole on a resume: 100,000 runs of ~1.3 KB (a line of
the shipped sweeps is ~700 bytes; 100,000 such rows take ~0.5 GB of memory as Python objects).
A sweep whose lines could add up to more (runs × (its values + LINE_OVERHEAD)) is refused."""

Value = float | int | str | bool
FiniteValue = Annotated[float, Field(allow_inf_nan=False)] | int | str | bool


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RandomSpec(_Strict):
    """Seeded draws over ranges [low, high] of each key (uniform or Latin hypercube)."""

    n: Annotated[int, Strict(), Field(ge=1, le=MAX_RUNS)]
    seed: Annotated[int, Strict(), Field(ge=0)] = 0
    method: Literal["uniform", "latin_hypercube"] = "latin_hypercube"
    ranges: dict[str, tuple[float, float]]

    @field_validator("ranges")
    @classmethod
    def _ordered(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        if not v:
            raise ValueError("expected at least one key with its range (n draws of nothing are n identical runs)")
        for key, (lo, hi) in v.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{one_line(key, 80)}: expected a finite range [low, high] with low < high "
                                 f"(got [{lo}, {hi}]; a constant belongs in set)")
        return v


class SweepSpec(_Strict):
    """A sweep file, validated (see the module docstring)."""

    base: Annotated[str, Strict()]
    description: str = ""
    set: dict[str, Any] = {}
    controllers: tuple[str, ...] = ()
    grid: dict[str, tuple[FiniteValue, ...]] = {}
    random: RandomSpec | None = None

    @field_validator("controllers")
    @classmethod
    def _kinds(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        bad = [k for k in v if k not in CONTROLLER_KINDS]
        if bad or len(set(v)) != len(v):
            raise ValueError(f"expected distinct controller kinds of {', '.join(CONTROLLER_KINDS)} (got {list(v)})")
        return v

    @field_validator("grid")
    @classmethod
    def _nonempty(cls, v: dict[str, tuple[Value, ...]]) -> dict[str, tuple[Value, ...]]:
        for key, values in v.items():
            if not values:
                raise ValueError(f"{one_line(key, 80)}: expected at least one value")
            seen: dict[Value, int] = {}
            for i, value in enumerate(values):  # 1, 1.0 and true are one value: one run, not two
                if value in seen:
                    raise ValueError(f"{one_line(key, 80)}: expected distinct values (item {i}, {_short(value)}, "
                                     f"repeats item {seen[value]}: the same run twice)")
                seen[value] = i
        return v


def _short(value: Any, limit: int = 40) -> str:
    from twir_mj.scenario.schema import _short as short

    return short(value, limit)


def _json_chars(value: Any, budget: int) -> int:
    """About how many characters `value` takes as JSON, aliases expanded; stops counting once past
    `budget` (so a shared 10,000-character string under 20,000 keys costs a few steps, not 200 MB)."""
    total = 0
    stack = [value]
    while stack and total <= budget:
        v = stack.pop()
        if isinstance(v, str):
            total += len(v) + 2
        elif isinstance(v, dict):
            total += 2 + 4 * len(v)
            stack.extend(v.keys())
            stack.extend(v.values())
        elif isinstance(v, (list, tuple)):
            total += 2 + 2 * len(v)
            stack.extend(v)
        elif isinstance(v, int) and not isinstance(v, bool):
            total += 1 + v.bit_length() * 3 // 10  # digits of |v|, without printing it
        else:
            total += 24  # a float, a bool, null, a date
    return total


def _related(a: str, b: str) -> bool:
    """Whether dotted keys a and b name the same value or one lies inside the other."""
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


def _check_keys(spec: SweepSpec, source: str) -> None:
    """Each value recorded as applied is applied: no axis key equal to another key of the sweep or
    lying inside or around one (one of them would overwrite the other), and no controller kind
    set in `set` or an axis when `controllers` names the kinds. ScenarioError otherwise."""
    axes = [(f"grid.{k}", k) for k in spec.grid] + [(f"random.ranges.{k}", k) for k in (spec.random.ranges if spec.random else {})]
    sets = [(f"set.{k}", k) for k in spec.set]
    for i, (name, key) in enumerate(axes):
        for other_name, other in axes[i + 1:] + sets:
            if _related(key, other) and not (other_name.startswith("set.") and key.startswith(other + ".")):
                raise ScenarioError(source, one_line(name, 80), f"expected each scenario key set by one entry of the "
                                    f"sweep (it overlaps {one_line(other_name, 60)})")
    for i, (name, key) in enumerate(sets):
        for other_name, other in sets[i + 1:]:
            if _related(key, other):
                raise ScenarioError(source, one_line(name, 80), f"expected each scenario key set once (it overlaps "
                                    f"{one_line(other_name, 60)})")
    if spec.controllers:
        for name, key in axes + sets:
            if key in ("controller", "controller.kind"):
                raise ScenarioError(source, one_line(name, 80), "expected no controller kind here: controllers: "
                                    "names the kinds (set the controller's options as controller.<option>)")


def _check_sizes(spec: SweepSpec, base: Mapping[str, Any], source: str) -> None:
    """The bounds on what the sweep expands to (MAX_AXIS_CHARS, MAX_VALUES_CHARS,
    MAX_SCENARIO_CHARS, MAX_RESULTS_BYTES), before anything is built. ScenarioError otherwise."""
    per_run = 2
    total = 0
    for key, values in spec.grid.items():
        sizes = [_json_chars(v, MAX_AXIS_CHARS) for v in values]
        total += sum(sizes) + _json_chars(key, MAX_AXIS_CHARS)
        per_run += _json_chars(key, MAX_AXIS_CHARS) + 2 + max(sizes)
        if total > MAX_AXIS_CHARS:
            raise ScenarioError(source, f"grid.{one_line(key, 60)}", f"expected at most {MAX_AXIS_CHARS} characters "
                                "of axis keys and values in all")
    for key in spec.random.ranges if spec.random else {}:
        per_run += _json_chars(key, MAX_AXIS_CHARS) + 2 + 24
    if per_run > MAX_VALUES_CHARS:
        raise ScenarioError(source, "grid", f"expected at most {MAX_VALUES_CHARS} characters of one run's values as "
                            f"JSON, each result line repeats them (got about {per_run})")
    scenario = _json_chars(base, MAX_SCENARIO_CHARS) + _json_chars(spec.set, MAX_SCENARIO_CHARS) + per_run
    if scenario > MAX_SCENARIO_CHARS:
        raise ScenarioError(source, "set" if spec.set else "base", f"expected a run's scenario of at most "
                            f"{MAX_SCENARIO_CHARS // 1024} KiB as JSON, aliases expanded (the base with set)")
    n_runs = count_runs(spec)
    if n_runs * (per_run + LINE_OVERHEAD) > MAX_RESULTS_BYTES:
        raise ScenarioError(source, "grid", f"expected results of at most {MAX_RESULTS_BYTES >> 20} MiB ({n_runs} "
                            f"runs × about {per_run + LINE_OVERHEAD} bytes a line)")


def parse_overrides(texts: Sequence[str]) -> list[Override]:
    """`--set KEY=VALUE` texts as overrides (ScenarioError naming the option when one is malformed)."""
    if len(texts) > MAX_OVERRIDES:
        raise ScenarioError("--set", "(value)", f"expected at most {MAX_OVERRIDES} overrides (got {len(texts)})")
    return [parse_override(t) for t in texts]


def _check_overrides(spec: SweepSpec, overrides: Sequence[Override]) -> None:
    """An override of the base must hold in every run: not a key an entry of the sweep sets (it
    would overwrite the override), nor the controller when `controllers` replaces it. ScenarioError."""
    entries = [(f"grid.{k}", k) for k in spec.grid] + [(f"random.ranges.{k}", k) for k in
                                                        (spec.random.ranges if spec.random else {})]
    entries += [(f"set.{k}", k) for k in spec.set]
    for key, _value, label in overrides:
        for name, other in entries:
            if _related(key, other):
                raise ScenarioError(label, one_line(key, 80), f"expected a key the sweep does not set (its "
                                    f"{one_line(name, 60)} sets it in every run)")
        if spec.controllers and _related(key, "controller"):
            raise ScenarioError(label, one_line(key, 80), "expected no controller key: the sweep's controllers: "
                                "replaces the base's controller (set its options in the sweep's set)")


def load_sweep(path: str | Path, overrides: Sequence[Override] = ()) -> tuple[SweepSpec, dict[str, Any], str]:
    """The sweep spec, the base scenario's raw mapping (with `overrides` applied, `parse_overrides`),
    and the base's source name. ScenarioError."""
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(str(path), "(top level)", "expected a mapping of keys to values")
    data = _absolute_sweep_paths(data, path.parent)
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = list(err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if len(loc) == 4 and loc[0] == "grid" and isinstance(loc[2], int):  # the value union's member: dropped
            loc, msg = loc[:3], "expected a finite number, a string or a boolean"
        key = ".".join(one_line(str(p), 40) for p in loc) or "(top level)"
        if err["type"] == "value_error" and (named := re.match(r"(\S+): (.*)", msg)):  # a validator naming its key
            key, msg = f"{key}.{named[1]}", named[2]
        elif err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif "input" in err and err["type"] != "missing":
            msg = f"{msg} (got {_short(err['input'])})"
        raise ScenarioError(str(path), one_line(key, 80), one_line(msg)) from None
    n_runs = count_runs(spec)
    if n_runs > MAX_RUNS:
        raise ScenarioError(str(path), "grid", f"expected at most {MAX_RUNS} runs in all (got {n_runs})")
    _check_keys(spec, str(path))
    base = Path(spec.base)
    base_path = resolve_scenario(spec.base) if len(base.parts) == 1 and not base.suffix else path.parent / base
    base_data = absolute_paths(read_yaml(base_path), base_path.parent)
    if not isinstance(base_data, dict):
        raise ScenarioError(str(base_path), "(top level)", "expected a mapping of keys to values")
    base_data.setdefault("name", base_path.stem)
    _check_overrides(spec, overrides)
    if overrides:
        base_data = _plain_copy(base_data)  # an aliased mapping set in one place must not change the other
    for key, value, label in overrides:
        set_key(base_data, key, _plain_copy(value), label)
    _check_sizes(spec, base_data, str(path))
    return spec, base_data, str(base_path)


def _absolute_sweep_paths(data: dict[str, Any], base_dir: Path) -> dict[str, Any]:
    """The sweep file's data with the file paths its grid values and `set:` entries name (a robot
    file, an MJCF, a controller factory's .py) made absolute against the sweep file's folder:
    paths written in a file are relative to that file (`scenario.paths`)."""
    out = dict(data)
    grid, sets = out.get("grid"), out.get("set")
    if isinstance(grid, dict):
        out["grid"] = {k: [absolute_value(k, v, base_dir) for v in vs] if isinstance(k, str) and isinstance(vs, list) else vs
                       for k, vs in grid.items()}
    if isinstance(sets, dict):
        out["set"] = {k: absolute_value(k, v, base_dir) if isinstance(k, str) else v for k, v in sets.items()}
    return out


def count_runs(spec: SweepSpec) -> int:
    """Runs of the sweep, counted without building them."""
    n = math.prod(len(v) for v in spec.grid.values())
    return n * (spec.random.n if spec.random is not None else 1) * max(1, len(spec.controllers))


def _plain_copy(value: Any) -> Any:
    """A copy of plain YAML data with nothing shared (an aliased mapping set in one place must not
    change the other), leaves as they are."""
    if isinstance(value, dict):
        return {k: _plain_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain_copy(v) for v in value]
    return value


def __getattr__(name: str) -> Any:
    """The names that moved out of this module into the package's others (issue 18: the sweep split
    by what each part holds), with a DeprecationWarning naming the new place; the package
    (`twir_mj.studies.sweep`) provides them all without one."""
    from twir_mj.studies.sweep import _FACE

    module = _FACE.get(name)
    if module is None or module == __name__:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warn_moved(f"{__name__}.{name}", f"{module}.{name}")
    return getattr(importlib.import_module(module), name)
