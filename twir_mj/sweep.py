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

Every run is the base scenario with its keys set, validated like a file (an invalid combination
is reported as failed, the sweep goes on). Each finished run appends one JSON line to
DIR/results.jsonl at once (a stable id from its values, the values, the controller, status,
reason and summary figures); rerunning the same sweep into DIR skips the ids already there, so a
killed sweep loses only the runs in flight. Runs execute in this process, in a local pool of worker
processes (`workers`) or on a Ray cluster (`executor="ray"`): see `twir_mj.sweep_exec`.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Callable, Literal, Mapping, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator

from twir_mj.controller_specs import CONTROLLER_KINDS, KIND_OPTIONS
from twir_mj.errors import ScenarioError
from twir_mj.resources import resolve_scenario
from twir_mj.sweep_exec import EXECUTORS, RayExecutor, Task, execute, run_local
from twir_mj.yaml_input import read_yaml

__all__ = ["SweepSpec", "Run", "load_sweep", "expand", "run_sweep", "read_results", "execute", "RESULTS_FILE"]

RESULTS_FILE = "results.jsonl"
MAX_RUNS = 100_000
"""Most runs one sweep may expand to (each is a whole simulation)."""

Value = float | int | str | bool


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
        for key, (lo, hi) in v.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"{key}: expected a finite range [low, high] with low ≤ high (got [{lo}, {hi}])")
        return v


class SweepSpec(_Strict):
    """A sweep file, validated (see the module docstring)."""

    base: Annotated[str, Strict()]
    description: str = ""
    set: dict[str, Any] = {}
    controllers: tuple[str, ...] = ()
    grid: dict[str, tuple[Value, ...]] = {}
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
                raise ValueError(f"{key}: expected at least one value")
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
    text = json.dumps({"base": base, "set": spec.set, "plant": plant}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_sweep(path: str | Path) -> tuple[SweepSpec, dict[str, Any], str]:
    """The sweep spec, the base scenario's raw mapping, and the base's source name. ScenarioError."""
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(str(path), "(top level)", "expected a mapping of keys to values")
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"]) or "(top level)"
        raise ScenarioError(str(path), key, err["msg"].removeprefix("Value error, ")[:160]) from None
    base = Path(spec.base)
    base_path = resolve_scenario(spec.base) if len(base.parts) == 1 and not base.suffix else path.parent / base
    base_data = read_yaml(base_path)
    if not isinstance(base_data, dict):
        raise ScenarioError(str(base_path), "(top level)", "expected a mapping of keys to values")
    base_data.setdefault("name", base_path.stem)
    n_runs = count_runs(spec)
    if n_runs > MAX_RUNS:
        raise ScenarioError(str(path), "grid", f"expected at most {MAX_RUNS} runs in all (got {n_runs})")
    return spec, base_data, str(base_path)


def count_runs(spec: SweepSpec) -> int:
    """Runs of the sweep, counted without building them."""
    n = math.prod(len(v) for v in spec.grid.values())
    return n * (spec.random.n if spec.random is not None else 1) * max(1, len(spec.controllers))


def expand(spec: SweepSpec, context: str = "") -> list[Run]:
    """Every run of the sweep: grid × random draws × controllers, in a fixed order."""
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
    return [Run(g | d, c, context) for g in grid for d in draws for c in controllers]


def _set_key(data: dict[str, Any], dotted: str, value: Any, source: str) -> None:
    parts = dotted.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {} if child is None else child
            if not isinstance(child, dict):
                raise ScenarioError(source, dotted, f"expected {part} to be a mapping in the base scenario")
            node[part] = child
        node = child
    node[parts[-1]] = value


def scenario_data(base: Mapping[str, Any], spec: SweepSpec, run: Run, source: str = "<sweep>") -> dict[str, Any]:
    """The raw scenario mapping of `run`: the base with the sweep's `set`, the run's values and controller."""
    data = json.loads(json.dumps(base))  # a deep copy of plain YAML data
    for key, value in {**spec.set, **run.values}.items():
        _set_key(data, key, value, source)
    if run.controller is not None:
        own = data.get("controller", {})
        kind = own.get("kind") if isinstance(own, dict) else None
        gain_family = {k for k, options in KIND_OPTIONS.items() if "gain" in options}
        if kind != run.controller:
            keep = {"gain": own["gain"]} if kind in gain_family and run.controller in gain_family and "gain" in own else {}
            data["controller"] = {"kind": run.controller, **keep}
    return data


def read_results(out: Path) -> dict[str, dict[str, Any]]:
    """The finished runs of DIR/results.jsonl by id (a torn last line from a kill is ignored)."""
    path = Path(out) / RESULTS_FILE
    done: dict[str, dict[str, Any]] = {}
    if path.is_file():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if isinstance(row, dict) and "id" in row:
                done[row["id"]] = row
    return done


def run_sweep(
    path: str | Path,
    out: str | Path,
    *,
    plant: str = "mujoco",
    workers: int | None = 1,
    executor: str = "local",
    address: str | None = None,
    progress: Callable[[dict[str, int], int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every unfinished run of the sweep file `path` into `out`; returns all result lines.

    executor "local": `workers` processes (≤ 1: in this process); "ray": Ray tasks on the cluster
    at `address` (None: a local Ray), at most `workers` in flight (None: two per cluster CPU).
    """
    from twir_mj.errors import UsageError

    if executor not in EXECUTORS:
        raise UsageError(f"--executor: expected one of {', '.join(EXECUTORS)} (got {executor!r})")
    if address is not None and executor != "ray":
        raise UsageError("--address: only with --executor ray")
    spec, base, source = load_sweep(path)
    runs = expand(spec, context_digest(base, spec, plant))
    for r in runs[:1]:
        scenario_data(base, spec, r, str(path))  # a key that cannot be set is bad input, before any run
    with contextlib.ExitStack() as stack:  # Ray is reached (or refused) before anything is written
        ray = stack.enter_context(RayExecutor(address)) if executor == "ray" else None
        return _run(spec, base, runs, source, str(path), Path(out), plant, workers, ray, progress)


def _run(
    spec: SweepSpec,
    base: dict[str, Any],
    runs: list[Run],
    source: str,
    path: str,
    out: Path,
    plant: str,
    workers: int | None,
    ray: RayExecutor | None,
    progress: Callable[[dict[str, int], int], None] | None,
) -> list[dict[str, Any]]:
    """run_sweep's work once the sweep is loaded and the executor open."""
    from twir_mj.errors import UsageError

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot write {out} ({exc.strerror or exc})") from None
    done = read_results(out)
    todo = [r for r in runs if r.id not in done]
    counts = {"done": len(runs) - len(todo), "fell": 0, "failed": 0}
    for row in done.values():
        counts[row.get("status", "")] = counts.get(row.get("status", ""), 0) + 1
    tasks: list[Task] = [(scenario_data(base, spec, r, path), f"{source} [{r.id}]", plant, r.id) for r in todo]
    by_id = {r.id: r for r in runs}
    results = out / RESULTS_FILE
    if results.is_file() and results.stat().st_size and not results.read_bytes().endswith(b"\n"):
        with open(results, "a", encoding="utf-8") as fh:  # a line torn by a kill: end it, so the
            fh.write("\n")  # next result starts a line of its own (the torn one is skipped)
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
            ray.run(tasks, record, max_in_flight=workers)
        else:
            run_local(tasks, record, workers or 1)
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
