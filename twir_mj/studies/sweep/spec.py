"""Robustness sweeps: one base scenario, axes over any scenario key, many runs, resumable results.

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

Every run is the base scenario (with the command line's `--set` overrides) with its controller
kind, then the sweep's `set`, then its values applied, and every run is validated like a file before any runs (`validate_runs`): a key
or value that makes every run holding it invalid is bad input (one line, nothing written); a
value invalid only in some combinations is that run's result, recorded as failed. Each
finished run appends one JSON line to DIR/results.jsonl at once (a stable id from its values,
the values, the controller, status, reason and summary figures); rerunning the same sweep into
DIR skips the ids already there, so a killed sweep loses only the runs in flight. DIR holds the
sweep's fingerprint (DIR/sweep.json: the sweep file's digest, the plant, the overrides, and the
files the sweep wrote): another sweep into it is refused unless `force`, which removes those
files first. What a sweep
may expand to is bounded (runs, characters of the values, of a run's scenario, of a result line
and of the results file: the MAX_* constants below), and so is what is read back. Runs execute in this process, in a local pool of worker
processes (`workers`) or on a Ray cluster (`executor="ray"`): see `twir_mj.studies.sweep.executors`.
"""

from __future__ import annotations

import contextlib
import hashlib
import sys
import itertools
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Callable, Iterator, Literal, Mapping, Sequence, overload

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator

from twir_mj.controllers.registry import CONTROLLER_KINDS, KIND_OPTIONS
from twir_mj.errors import BadInput, ScenarioError, UsageError
from twir_mj.scenario.overrides import MAX_OVERRIDES, Override, parse_override, set_key
from twir_mj.readers import read_bounded
from twir_mj.resources import resolve_scenario
from twir_mj.studies.sweep.executors import EXECUTORS, STATUSES, RayExecutor, Task, execute, run_local, task_duration
from twir_mj.scenario.yaml_input import MAX_BYTES as YAML_MAX_BYTES
from twir_mj.scenario.yaml_input import one_line, read_yaml

__all__ = ["SweepSpec", "Run", "load_sweep", "expand", "validate_runs", "run_sweep", "read_results", "execute",
           "parse_overrides", "run_kinds", "first_valid_scenarios", "record_files", "RESULTS_FILE", "FINGERPRINT_FILE",
           "SWEEP_COPY"]

RESULTS_FILE = "results.jsonl"
FINGERPRINT_FILE = "sweep.json"
"""The sweep's fingerprint in DIR (what sweep ran there, on which plant, with which overrides) and
the list of files it wrote there (what `force` removes)."""
SUMMARY_FILE = "summary.md"
"""The report of the sweep (twir_mj.studies.sweep.report)."""
SWEEP_COPY = "sweep.yaml"
"""DIR's copy of the sweep file, byte for byte as given."""
MAX_FINGERPRINT_BYTES = 1024**2
"""Most bytes of DIR/sweep.json read back (a few hundred bytes and the names of the files written)."""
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
MAX_LINE_BYTES = 8192
"""Most bytes of one line of results.jsonl read back (a line is its values, ≤ MAX_VALUES_CHARS, and
LINE_OVERHEAD): a longer line is not a sweep's, and is skipped."""
MAX_RESULTS_BYTES = 128 * 1024**2
"""Most bytes of results.jsonl, read back whole on a resume: 100,000 runs of ~1.3 KB (a line of
the shipped sweeps is ~700 bytes; 100,000 such rows take ~0.5 GB of memory as Python objects).
A sweep whose lines could add up to more (runs × (its values + LINE_OVERHEAD)) is refused."""
VALIDATION_CACHE_SIZE = 256
"""Validated controller specs kept while validating the runs (a gain design costs up to ~12 ms)."""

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


@dataclass(frozen=True)
class Run:
    """One run of a sweep: the values it sets (dotted key → value), its controller kind, and the
    context every run shares (a digest of the base scenario, the sweep's `set` and the plant)."""

    values: Mapping[str, Value]
    controller: str | None
    context: str = ""

    @property
    def id(self) -> str:
        """A stable id: the same values, controller and context give the same id in every sweep
        run; another plant, base or `set` gives other ids (so a resume never reuses them)."""
        text = json.dumps({"values": dict(self.values), "controller": self.controller, "context": self.context},
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def context_digest(base: Mapping[str, Any], spec: "SweepSpec", plant: str) -> str:
    """What every run of a sweep shares, as a short digest (part of each run's id)."""
    data = {"base": base, "set": spec.set, "plant": plant}
    try:
        text = json.dumps(data, sort_keys=True, default=str)
    except TypeError:  # keys of mixed types (YAML allows `1:` beside `name:`): not sortable
        text = json.dumps(data, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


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
    base_data = read_yaml(base_path)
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


def count_runs(spec: SweepSpec) -> int:
    """Runs of the sweep, counted without building them."""
    n = math.prod(len(v) for v in spec.grid.values())
    return n * (spec.random.n if spec.random is not None else 1) * max(1, len(spec.controllers))


def expand(spec: SweepSpec, context: str = "", source: str = "<sweep>") -> list[Run]:
    """Every run of the sweep: grid × random draws × controllers, in a fixed order; each distinct
    (two draws that coincide would be one run counted twice: ScenarioError)."""
    keys = list(spec.grid)
    grid = [dict(zip(keys, combo)) for combo in itertools.product(*(spec.grid[k] for k in keys))] or [{}]
    draws: list[dict[str, Value]] = [{}]
    if spec.random is not None:
        r = spec.random
        rng = np.random.default_rng(r.seed)
        names = list(r.ranges)
        if r.method == "uniform":
            u = rng.random((r.n, len(names)))
        else:  # Latin hypercube: one draw in each of n equal strata per key, strata shuffled
            u = (np.argsort(rng.random((len(names), r.n)), axis=1).T + rng.random((r.n, len(names)))) / r.n
        draws = [
            {k: float(lo + (hi - lo) * u[i, j]) for j, (k, (lo, hi)) in enumerate(r.ranges.items())} for i in range(r.n)
        ]
    controllers: Sequence[str | None] = spec.controllers or (None,)
    runs = [Run(g | d, c, context) for g in grid for d in draws for c in controllers]
    if len({r.id for r in runs}) != len(runs):
        raise ScenarioError(source, "random", "expected distinct draws (a range too narrow for n draws gives the same "
                            "run twice)")
    return runs


def _plain_copy(value: Any) -> Any:
    """A copy of plain YAML data with nothing shared (an aliased mapping set in one place must not
    change the other), leaves as they are."""
    if isinstance(value, dict):
        return {k: _plain_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain_copy(v) for v in value]
    return value


def scenario_data(base: Mapping[str, Any], spec: SweepSpec, run: Run, source: str = "<sweep>") -> dict[str, Any]:
    """The raw scenario mapping of `run`: the base, its controller replaced by the run's kind (the
    base's `gain` kept when both are of the paper's gain family), then the sweep's `set` and the
    run's values applied, in that order, so that a `controller.<option>` of `set` or an axis is
    applied to the run's kind (and is that run's error when the kind lacks it)."""
    data = _plain_copy(dict(base))
    if run.controller is not None:
        own = data.get("controller", {})
        kind = own.get("kind") if isinstance(own, dict) else None
        gain_family = {k for k, options in KIND_OPTIONS.items() if "gain" in options}
        if kind != run.controller:
            keep = {"gain": own["gain"]} if kind in gain_family and run.controller in gain_family and "gain" in own else {}
            data["controller"] = {"kind": run.controller, **keep}
    for key, value in {**spec.set, **run.values}.items():
        set_key(data, key, _plain_copy(value), source)
    return data


def _spellings(key: str) -> list[str]:
    """An error's key and the same key with one inner part dropped: a union's tag the file does not
    write (reference.setpoint.x for reference.x)."""
    parts = key.split(".")
    return [key] + [".".join(parts[:i] + parts[i + 1:]) for i in range(1, len(parts) - 1)]


def _sweep_key(spec: SweepSpec, key: str) -> str:
    """The entry of the sweep file that set the scenario key `key` (grid.…, random.ranges.…,
    set.…, controllers), else "base". An error's key may hold a union's tag the file does not
    write (reference.setpoint.x for reference.x): each key with one part dropped is tried too."""
    keys = _spellings(key)
    for k in spec.grid:
        if any(_related(k, e) for e in keys):
            return f"grid.{k}"
    for k in spec.random.ranges if spec.random else {}:
        if any(_related(k, e) for e in keys):
            return f"random.ranges.{k}"
    for k in spec.set:
        if any(_related(k, e) for e in keys):
            return f"set.{k}"
    if spec.controllers and _related("controller", key):
        return "controllers"
    return "base"


def _refusal(spec: SweepSpec, source: str, err: ScenarioError, where: str, base_source: str,
             overrides: Sequence[Override] = ()) -> ScenarioError:
    """The one-line error of a key or value that makes every run holding it invalid (naming the
    `--set` override where the key is one it set)."""
    entry = _sweep_key(spec, err.key)
    if entry == "base":
        for key, _value, label in reversed(overrides):  # the last override of a key is the one that holds
            if any(_related(k, key) for k in _spellings(err.key)):
                return ScenarioError(label, err.key, one_line(f"{err.expected} (in every run{where})", 240))
    own = entry.split(".", 1)[-1] if entry.startswith(("grid.", "set.")) else entry.removeprefix("random.ranges.")
    text = err.expected if own == err.key else f"{err.key}: {err.expected}"
    if entry == "base":
        text = f"{Path(base_source).name}: {text}"
    return ScenarioError(source, one_line(entry, 80), one_line(f"{text} (in every run{where})", 240))


def draws_random_numbers(scenario: Any) -> bool:
    """Whether a run of `scenario` draws from its seed's generator (`twir_mj.sim.environment.Environment.reset`):
    sensor noise (sensor.noise_std, `conditions.Sensor`), or with sensor.model imu the gyro's or
    accelerometer's noise (and the gyro's calibrated bias, drawn with the gyro's noise,
    `conditions.ImuSensor`). Nothing else of a run is random (disturbances, references, plants
    and controllers are deterministic); the seed of a run that draws nothing does nothing."""
    sensor = scenario.sensor
    if any(v > 0 for v in sensor.noise_std.vector()):
        return True
    return sensor.model == "imu" and (sensor.imu.gyro_noise_std > 0 or sensor.imu.accel_noise_std > 0)


def simulation_digest(scenario: Any) -> str:
    """A digest equal for two validated Scenarios exactly when they simulate the same, as far as
    their data tells: name and description dropped, the plant's perturbation and its scale
    replaced by the parameters they give (`PlantSpec.params()`), the seed dropped where nothing
    draws random numbers (`draws_random_numbers`)."""
    from dataclasses import asdict

    data = scenario.model_dump(mode="python", round_trip=True)
    data.pop("name", None)
    data.pop("description", None)
    plant = data["plant"]
    plant.pop("perturbation", None)
    plant.pop("perturbation_scale", None)
    plant["params"] = asdict(scenario.plant.params())
    if not draws_random_numbers(scenario):
        data.pop("seed", None)
    text = json.dumps(data, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _run_text(run: Run) -> str:
    """A run's values (and controller) in words, for an error."""
    parts = [f"{one_line(k, 40)} = {_short(v, 24)}" for k, v in run.values.items()]
    if run.controller is not None:
        parts.append(f"controller {run.controller}")
    return ", ".join(parts) or "the base"


def _same_runs(spec: SweepSpec, source: str, a: Run, b: Run, sa: Any, sb: Any) -> ScenarioError:
    """The one-line error of two runs that simulate the same (naming the first axis they differ in)."""
    differ = [k for k in a.values if a.values.get(k) != b.values.get(k)]
    key = next((f"grid.{k}" for k in differ if k in spec.grid), None) or next(
        (f"random.ranges.{k}" for k in differ), "grid" if spec.grid else "random")
    why = []
    if sa.seed != sb.seed and not draws_random_numbers(sa):
        why.append("the seed does nothing where nothing draws random numbers (no sensor noise)")
    if (sa.plant.perturbation, sa.plant.perturbation_scale) != (sb.plant.perturbation, sb.plant.perturbation_scale):
        why.append("their perturbations give the same plant parameters")
    because = f": {'; '.join(why)}" if why else ""
    return ScenarioError(source, one_line(key, 80), one_line(
        f"expected runs that simulate differently (the run with {_run_text(a)} and the run with {_run_text(b)} "
        f"are the same simulation{because})", 400))


def validate_runs(spec: SweepSpec, base: Mapping[str, Any], runs: Sequence[Run], source: str,
                  base_source: str = "<base>", overrides: Sequence[Override] = (),
                  plant: str | None = "mujoco") -> list[float]:
    """Validate the scenario of every run before any runs; return each run's duration [s] (0 for an
    invalid one). A run is valid when its scenario is (the schema) and `plant` can represent it
    (`twir_mj.plants.api.check_plant_conditions`; None: the schema only). ScenarioError (bad input:
    refuse the sweep) when a key cannot be set, when a value of a grid axis or a controller kind
    makes every run holding it invalid (a typo'd key, a value out of range, a condition the plant
    cannot represent), when every run is invalid, or when two valid runs simulate the same
    (`simulation_digest`: a scale of no perturbation, a seed where nothing is random); an invalid
    run otherwise is a combination, recorded as that run's failed result. Costs ~0.1 ms a run
    (controller designs cached)."""
    from twir_mj.plants.api import check_plant_conditions
    from twir_mj.scenario.schema import parse_scenario

    seen: dict[str, tuple[Run, Any]] = {}
    same: ScenarioError | None = None

    cache: dict[str, Any] = {}
    n_valid = 0
    any_valid: dict[tuple[str, Value | None], bool] = {}
    first_error: dict[tuple[str, Value | None], ScenarioError] = {}
    first_any: ScenarioError | None = None
    durations: list[float] = []
    for run in runs:
        try:
            data = scenario_data(base, spec, run, source)
        except ScenarioError as exc:
            raise ScenarioError(source, one_line(_sweep_key(spec, exc.key), 80), exc.expected) from None
        error = None
        controller = data.get("controller")
        cache_key = repr(controller)
        known = cache.get(cache_key)
        try:
            scenario = parse_scenario(data if known is None else data | {"controller": known}, base_source,
                                      default_name="run")
        except ScenarioError as exc:
            error = exc
        else:
            if known is None:
                cache[cache_key] = scenario.controller
                while len(cache) > VALIDATION_CACHE_SIZE:
                    cache.pop(next(iter(cache)))
            try:
                if plant is not None:
                    check_plant_conditions(scenario, plant)
            except ScenarioError as exc:
                error = ScenarioError(base_source, exc.key, exc.expected)
            else:
                n_valid += 1
                if same is None:
                    digest = simulation_digest(scenario)
                    if digest in seen:
                        same = _same_runs(spec, source, seen[digest][0], run, seen[digest][1], scenario)
                    else:
                        seen[digest] = (run, scenario)
        durations.append(task_duration(data))
        groups = [(k, run.values[k]) for k in spec.grid] + ([("controllers", run.controller)] if spec.controllers else [])
        for group in groups:
            any_valid[group] = any_valid.get(group, False) or error is None
            if error is not None:
                first_error.setdefault(group, error)
        if error is not None and first_any is None:
            first_any = error
    if n_valid == 0 and first_any is not None:
        raise _refusal(spec, source, first_any, "", base_source, overrides)
    failing = [g for g, ok in any_valid.items() if not ok]
    own = [g for g in failing if _sweep_key(spec, first_error[g].key) == f"grid.{g[0]}"]  # the axis at fault first
    for group in (own + failing)[:1]:
        what = f" of {group[1]}" if group[0] == "controllers" else f" with {one_line(group[0], 60)} = {_short(group[1])}"
        raise _refusal(spec, source, first_error[group], what, base_source, overrides)
    if same is not None:
        raise same
    return durations


class _Bad:
    """Bad lines of a results file: how many, and the first (its line number and why)."""

    def __init__(self) -> None:
        self.count = 0
        self.first = ""

    def add(self, number: int, why: str) -> None:
        self.count += 1
        self.first = self.first or f"line {number}: {why}"


def _row_problem(row: Any, runs: Mapping[str, Run] | None) -> str | None:
    """Why a parsed line is not a result of this sweep's (None: it is one, or another sweep's)."""
    if not isinstance(row, dict):
        return "not a JSON object"
    rid = row.get("id")
    if not isinstance(rid, str):
        return "no id string"
    if row.get("status") not in STATUSES:
        return f"no status of {', '.join(STATUSES)}"
    if not isinstance(row.get("values"), dict):
        return "values is not a mapping"
    controller = row.get("controller")
    if controller is not None and not isinstance(controller, str):
        return "controller is not a string"
    run = runs.get(rid) if runs is not None else None
    if run is not None and (row["values"] != dict(run.values) or controller != run.controller):
        return "its values or controller are not those of its id"
    return None


def _parse_results(data: bytes, runs: Mapping[str, Run] | None) -> tuple[dict[str, dict[str, Any]], _Bad, int]:
    """(the rows by id, the bad lines, the length of the whole lines): the rows of `runs` only when
    given. A torn last line (no newline) is not counted bad: it is what a kill leaves."""
    done: dict[str, dict[str, Any]] = {}
    bad = _Bad()
    whole = data.rfind(b"\n") + 1
    lines = data.split(b"\n")
    for number, raw in enumerate(lines, 1):
        torn = number == len(lines)
        if not raw.strip():
            continue
        why = None
        row: Any = None
        if len(raw) > MAX_LINE_BYTES:
            why = f"longer than {MAX_LINE_BYTES} bytes"
        else:
            try:
                row = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError):
                why = "not JSON text"
        why = why or _row_problem(row, runs)
        if why is None:
            if runs is None or row["id"] in runs:
                done[row["id"]] = row
            if torn:
                whole = len(data)  # a complete line that only lacks its newline
        elif not torn:
            bad.add(number, why)
    return done, bad, whole


def _results_fail(path: Path) -> Callable[[str, str], BadInput]:
    return lambda key, expected: ScenarioError(str(path), key, expected)


def _read_results_file(path: Path) -> bytes:
    """The bytes of results.jsonl (b"" when absent), bounded; ScenarioError when it is unusable."""
    if not os.path.lexists(path):
        return b""
    return read_bounded(path, MAX_RESULTS_BYTES, _results_fail(path),
                        limit_text=f"expected at most {MAX_RESULTS_BYTES >> 20} MiB (one sweep's results); "
                                   "choose a new --out")


def read_results(out: Path, runs: Sequence[Run] | None = None) -> dict[str, dict[str, Any]]:
    """The finished runs of DIR/results.jsonl by id (of `runs` only, when given); bad lines and a
    torn last line are skipped. ScenarioError when the file is not a regular file or too large."""
    by_id = {r.id: r for r in runs} if runs is not None else None
    return _parse_results(_read_results_file(Path(out) / RESULTS_FILE), by_id)[0]


def first_valid_scenario(spec: SweepSpec, base: Mapping[str, Any], source: str = "<sweep>") -> Any | None:
    """The first run's Scenario that is valid (the plant and period the report's theory is drawn
    for), or None."""
    from twir_mj.scenario.schema import parse_scenario

    for run in expand(spec, source=source):
        try:
            return parse_scenario(scenario_data(base, spec, run, source), source)
        except ScenarioError:
            continue
    return None


def first_valid_scenarios(spec: SweepSpec, base: Mapping[str, Any], runs: Sequence[Run], kinds: Mapping[str, str],
                          source: str = "<sweep>") -> dict[str, Any]:
    """Each controller kind's first valid run's Scenario (kinds: run id → kind, `run_kinds`): the
    plant, period and controller the report's theory is drawn for. A kind without one is left out."""
    from twir_mj.scenario.schema import parse_scenario

    found: dict[str, Any] = {}
    wanted = set(kinds.values())
    for run in runs:
        kind = kinds.get(run.id)
        if kind is None or kind in found:
            continue
        try:
            found[kind] = parse_scenario(scenario_data(base, spec, run, source), source)
        except ScenarioError:
            continue
        if len(found) == len(wanted):
            break
    return found


def run_kinds(spec: SweepSpec, base: Mapping[str, Any], runs: Sequence[Run], source: str = "<sweep>") -> dict[str, str]:
    """The controller kind each run (by id) runs: its `controllers` entry, else its scenario's own
    (the base's, or a `set` or an axis of controller.kind); "base" where the scenario names none."""
    if spec.controllers:
        return {r.id: str(r.controller) for r in runs}
    kinds = {}
    for run in runs:
        controller = scenario_data(base, spec, run, source).get("controller")
        kind = controller.get("kind") if isinstance(controller, dict) else None
        kinds[run.id] = kind if isinstance(kind, str) and kind in CONTROLLER_KINDS else "base"
    return kinds


# --- the folder's fingerprint ------------------------------------------------------------------------


def fingerprint(sweep_bytes: bytes, context: str, plant: str, overrides: Sequence[Override]) -> dict[str, Any]:
    """What identifies a sweep in DIR: the sweep file's content digest, the context every run
    shares (`context_digest`: the base with the overrides, `set`, the plant), the plant and the
    overrides as given; `digest` over all of them."""
    data = {"sweep_sha256": hashlib.sha256(sweep_bytes).hexdigest(), "context": context, "plant": plant,
            "overrides": [label.removeprefix("--set ") for _k, _v, label in overrides]}
    data["digest"] = hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]
    return data


def _read_fingerprint(out: Path) -> dict[str, Any] | None:
    """DIR/sweep.json as written by a sweep (None when absent); UsageError when it is not one."""
    path = out / FINGERPRINT_FILE
    if not os.path.lexists(path):
        return None
    fail = lambda key, expected: UsageError(f"--out: {path}: {expected}; choose a new --out, or --force to start "  # noqa: E731
                                            "it afresh")
    data = read_bounded(path, MAX_FINGERPRINT_BYTES, fail)
    try:
        stored = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        stored = None
    if not (isinstance(stored, dict) and isinstance(stored.get("digest"), str) and isinstance(stored.get("files"), list)
            and all(isinstance(f, str) for f in stored["files"])):
        raise fail("(file)", "expected a sweep's fingerprint (JSON with digest and files)")
    return stored


def _differs(stored: Mapping[str, Any], mine: Mapping[str, Any]) -> str:
    """What tells the stored sweep from this one, in a few words."""
    parts = []
    if stored.get("sweep_sha256") != mine["sweep_sha256"]:
        parts.append(f"another sweep file ({one_line(str(stored.get('sweep_file', '?')), 60)})")
    if stored.get("plant") != mine["plant"]:
        parts.append(f"on {one_line(str(stored.get('plant')), 20)}, not {mine['plant']}")
    if stored.get("overrides") != mine["overrides"]:
        parts.append("other --set overrides")
    return ", ".join(parts) or "another base scenario"


def map_name(controller: str) -> str:
    """The file name of a controller's map in DIR: map_<kind>.png (characters other than letters,
    digits, `_`, `-` and `.` replaced by `_`)."""
    return "map_" + re.sub(r"[^A-Za-z0-9_.-]", "_", controller).lstrip(".") + ".png"


def _safe_name(name: str) -> bool:
    """A plain file name directly in DIR (what a sweep writes there), nothing with a path in it."""
    return bool(name) and Path(name).name == name and name not in (".", "..") and "/" not in name and "\\" not in name


def _written_before(out: Path, stored: Mapping[str, Any] | None, force: bool) -> list[str]:
    """The files an earlier sweep wrote in DIR that `force` removes: those its fingerprint lists;
    without one (a folder of an earlier version of twir), results.jsonl, summary.md and the maps
    of the controllers its results name."""
    if stored is not None and "files" in stored:
        return [f for f in stored["files"] if _safe_name(f)]
    names = [RESULTS_FILE, SUMMARY_FILE, FINGERPRINT_FILE]
    if force and (out / RESULTS_FILE).is_file():
        rows = _parse_results(_read_results_file(out / RESULTS_FILE), None)[0]
        names += sorted({map_name(str(r.get("controller"))) for r in rows.values()})
    return names


def check_folder(out: Path, mine: Mapping[str, Any], by_id: Mapping[str, Run], force: bool) -> list[str]:
    """Whether `out` may receive this sweep (UsageError, one line, when it holds another one and
    not `force`); the files to remove first (with `force`: what the earlier sweep wrote)."""
    try:
        stored = _read_fingerprint(out)
    except UsageError:
        if not force:
            raise
        stored = None
    if force:
        return _written_before(out, stored, force) if out.is_dir() else []
    if stored is not None:
        if stored["digest"] != mine["digest"]:
            raise UsageError(f"--out: {out} holds another sweep ({_differs(stored, mine)}); choose a new --out, or "
                             "--force to start it afresh (its results and maps are removed)")
        return []
    if (out / RESULTS_FILE).is_file():  # an earlier version's sweep, without a fingerprint: this one if
        rows = _parse_results(_read_results_file(out / RESULTS_FILE), None)[0]  # any of its runs is (a damaged
        if rows and not any(rid in by_id for rid in rows):  # line of another id is skipped, as ever)
            raise UsageError(f"--out: {out} holds another sweep's results (none of its {len(rows)} runs is this "
                             "sweep's); choose a new --out, or --force to start it afresh")
    return []


def record_files(out: Path, names: Sequence[str]) -> None:
    """Add file names to those DIR/sweep.json lists as the sweep's (what `force` removes)."""
    path = Path(out) / FINGERPRINT_FILE
    stored = _read_fingerprint(Path(out)) or {}
    files = list(dict.fromkeys([*stored.get("files", []), *(n for n in names if _safe_name(n))]))
    from twir_mj.output.files import write_json

    write_json(path, {**stored, "files": files})


def run_sweep(
    path: str | Path,
    out: str | Path,
    *,
    plant: str = "mujoco",
    workers: int | None = 1,
    executor: str = "local",
    address: str | None = None,
    progress: Callable[[dict[str, int], int], None] | None = None,
    warn: Callable[[str], None] | None = None,
    overrides: Sequence[str] = (),
    force: bool = False,
    provenance: Mapping[str, Any] | None = None,
    announce: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every unfinished run of the sweep file `path` into `out`; returns all result lines.

    `overrides`: `--set KEY=VALUE` texts applied to the base scenario. `out` holds this sweep's
    fingerprint (FINGERPRINT_FILE), a copy of the sweep file (SWEEP_COPY), the base scenario
    resolved (scenario.yaml) and `provenance` (provenance.json; default: collected now); an `out`
    holding another sweep is refused unless `force`, which removes the files that sweep wrote
    first. `announce(done, to_run)` is called once before any run; `progress(counts, total)` after
    each.

    executor "local": `workers` processes (≤ 1: in this process; at most the CPUs this process may
    use); "ray": Ray tasks on the cluster at `address` (None: a local Ray), at most `workers` in
    flight (None: two per cluster CPU). Everything that can be refused is refused before anything
    is written (BadInput): the options, `out` (a folder of the user's), the sweep and every run's
    scenario (`validate_runs`), an unusable results.jsonl. Bad lines of results.jsonl are skipped,
    and said in one line to `warn` (default: stderr); their runs run again.
    """
    from twir_mj.output.files import check_output_folder

    if executor not in EXECUTORS:
        raise UsageError(f"--executor: expected one of {', '.join(EXECUTORS)} (got {executor!r})")
    if address is not None and executor != "ray":
        raise UsageError("--address: only with --executor ray")
    from twir_mj.output import provenance as prov

    info = dict(provenance) if provenance is not None else prov.collect()
    out = Path(out)
    check_output_folder(out, (RESULTS_FILE,), what="a twir sweep")
    parsed = parse_overrides(overrides)
    spec, base, source = load_sweep(path, parsed)
    sweep_bytes = read_bounded(Path(path), YAML_MAX_BYTES, _results_fail(Path(path)))
    context = context_digest(base, spec, plant)
    runs = expand(spec, context, str(path))
    durations = validate_runs(spec, base, runs, str(path), source, parsed, plant=plant)
    by_id = {r.id: r for r in runs}
    mine = fingerprint(sweep_bytes, context, plant, parsed) | {"sweep_file": str(path)}
    stale = check_folder(out, mine, by_id, force)
    results = out / RESULTS_FILE
    data = _read_results_file(results)
    done, bad, whole = _parse_results(data, by_id)
    if force:
        done, bad, whole = {}, _Bad(), len(data)
    if bad.count:
        say = warn or (lambda text: print(text, file=sys.stderr))
        say(f"twir: warning: {results}: {bad.count} bad line{'s' * (bad.count > 1)} skipped ({bad.first}); "
            "their runs run again")
    with contextlib.ExitStack() as stack:  # Ray is reached (or refused) before anything is written
        ray = stack.enter_context(RayExecutor(address)) if executor == "ray" else None
        described = _Described(mine, sweep_bytes, base, source, info, stale)
        return _run(spec, base, runs, durations, done, whole if len(data) != whole else None, source, str(path), out,
                    plant, workers, ray, progress, described, announce)


@dataclass(frozen=True)
class _Described:
    """What makes DIR self-describing, written once the sweep is accepted: its fingerprint, the
    sweep file's bytes, the base (resolved), provenance; and the earlier sweep's files to remove."""

    fingerprint: Mapping[str, Any]
    sweep_bytes: bytes
    base: Mapping[str, Any]
    base_source: str
    provenance: Mapping[str, Any]
    stale: Sequence[str]

    def write(self, out: Path) -> None:
        """Remove the stale files, then write sweep.json, sweep.yaml, scenario.yaml, provenance.json."""
        from twir_mj.output import provenance as prov
        from twir_mj.output.files import write_atomic, write_json

        for name in self.stale:
            target = out / name
            if target.is_file() or target.is_symlink():
                target.unlink()
        (out / RESULTS_FILE).touch()  # first: a folder with it is a sweep's, whatever a kill leaves
        written = [RESULTS_FILE, FINGERPRINT_FILE, SWEEP_COPY, prov.SCENARIO_YAML, prov.PROVENANCE_JSON]
        stored = {} if self.stale else (_read_fingerprint(out) or {})
        write_json(out / FINGERPRINT_FILE, dict(self.fingerprint) | {
            "files": list(dict.fromkeys([*stored.get("files", []), *written]))})
        write_atomic(out / SWEEP_COPY, lambda fh: fh.write(self.sweep_bytes), ".yaml")
        prov.write_scenario(out, _resolved(self.base, self.base_source))
        prov.write(out, self.provenance)


def _resolved(base: Mapping[str, Any], source: str) -> Any:
    """The base scenario as a Scenario (every default filled in), or its mapping as it is when the
    base alone is not a valid scenario (only the sweep's `set` or axes make it one)."""
    from twir_mj.scenario.schema import parse_scenario

    try:
        return parse_scenario(dict(base), source)
    except ScenarioError:
        return dict(base)


class _Tasks(Sequence[Task]):
    """The tasks of `runs`, built one at a time as they are submitted (a sweep's scenarios are
    never all held at once)."""

    def __init__(self, build: Callable[[Run], Task], runs: list[Run]) -> None:
        self._build, self._runs = build, runs

    def __len__(self) -> int:
        return len(self._runs)

    @overload
    def __getitem__(self, i: int) -> Task: ...

    @overload
    def __getitem__(self, i: slice) -> list[Task]: ...

    def __getitem__(self, i: int | slice) -> Task | list[Task]:
        if isinstance(i, slice):
            return [self._build(r) for r in self._runs[i]]
        return self._build(self._runs[i])

    def __iter__(self) -> Iterator[Task]:
        return (self._build(r) for r in self._runs)


def _run(
    spec: SweepSpec,
    base: dict[str, Any],
    runs: list[Run],
    durations: list[float],
    done: dict[str, dict[str, Any]],
    torn_at: int | None,
    source: str,
    path: str,
    out: Path,
    plant: str,
    workers: int | None,
    ray: RayExecutor | None,
    progress: Callable[[dict[str, int], int], None] | None,
    described: _Described,
    announce: Callable[[int, int], None] | None,
) -> list[dict[str, Any]]:
    """run_sweep's work once the sweep is loaded and validated, results read and the executor open."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot write {out} ({exc.strerror or exc})") from None
    order = sorted(range(len(runs)), key=lambda i: -durations[i])  # longest first, ties in sweep order
    todo = [runs[i] for i in order if runs[i].id not in done]
    counts = {"done": len(runs) - len(todo), "fell": 0, "failed": 0}
    for row in done.values():
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    tasks = _Tasks(lambda r: (scenario_data(base, spec, r, path), f"{source} [{r.id}]", plant, r.id), todo)
    by_id = {r.id: r for r in runs}
    results = out / RESULTS_FILE
    described.write(out)
    if announce is not None:
        announce(counts["done"], len(todo))
    if torn_at is not None:  # the line a kill tore: cut off, so no later resume meets it again
        os.truncate(results, torn_at)
    if results.is_file() and results.stat().st_size:
        with open(results, "rb") as fh:
            fh.seek(-1, os.SEEK_END)
            ended = fh.read(1) == b"\n"
        if not ended:  # a whole last line without its newline: end it
            with open(results, "a", encoding="utf-8") as fh:
                fh.write("\n")
    with open(results, "a", encoding="utf-8") as fh:

        def record(row: dict[str, Any]) -> None:
            run = by_id[row["id"]]
            line = {"id": run.id, "values": dict(run.values), "controller": run.controller, "plant": plant} | row
            fh.write(json.dumps(_finite(line), ensure_ascii=False, allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            done[run.id] = line
            counts["done"] += 1
            counts[line["status"]] = counts.get(line["status"], 0) + 1
            if progress is not None:
                progress(counts, len(runs))

        if ray is not None:
            ray.run(tasks, record, max_in_flight=workers, ordered=True)
        else:
            run_local(tasks, record, workers or 1, ordered=True)
    return [done[r.id] for r in runs]


def _finite(v: Any) -> Any:
    """Plain JSON: numpy scalars as numbers, non-finite numbers as null."""
    if isinstance(v, dict):
        return {str(k): _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
