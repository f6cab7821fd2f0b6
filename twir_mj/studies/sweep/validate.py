"""Validating every run of a sweep before any runs (`validate_runs`).

Every run is validated like a file: a key or value that makes every run holding it invalid is
bad input (one line naming the sweep's entry that set it, nothing written); a value invalid only
in some combinations is that run's result, recorded as failed; two valid runs that are the same
simulation are refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from twir_mj.errors import ScenarioError
from twir_mj.scenario.overrides import Override
from twir_mj.scenario.yaml_input import one_line
from twir_mj.studies.sweep.executors import task_duration
from twir_mj.studies.sweep.expansion import Run, draws_random_numbers, scenario_data, simulation_digest
from twir_mj.studies.sweep.spec import SweepSpec, Value, _related, _short

__all__ = ["validate_runs", "VALIDATION_CACHE_SIZE"]

VALIDATION_CACHE_SIZE = 256
"""Validated controller specs kept while validating the runs (a gain design costs up to ~12 ms)."""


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


def _build_python(scenario: Any, built: dict[tuple[Any, ...], ScenarioError | None]) -> None:
    """A python controller built once per distinct spec, period and robot, before any run: its
    factory is called (`controllers.python`), so one that raises or returns the wrong type for some
    options is found here (ScenarioError), not in a worker. Built-in kinds: nothing to do."""
    if scenario.controller.kind != "python":
        return
    from twir_mj.sim.robot import nominal_params, scenario_controller

    key = (repr(scenario.controller), scenario.control_period, repr(nominal_params(scenario)))
    if key not in built:
        try:
            scenario_controller(scenario)
            built[key] = None
        except ScenarioError as exc:  # under the options' key where there are options: what a sweep varies
            built[key] = ScenarioError(exc.source, "controller.options", exc.expected) if scenario.controller.options else exc
        while len(built) > VALIDATION_CACHE_SIZE:
            built.pop(next(iter(built)))
    if built[key] is not None:
        raise built[key]  # type: ignore[misc]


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
    run otherwise is a combination, recorded as that run's failed result. Costs ~0.5 ms a run (docs/sweeps.md: how it was measured)
    (controller designs cached)."""
    from twir_mj.plants.api import check_plant_conditions
    from twir_mj.scenario.schema import parse_scenario

    seen: dict[str, tuple[Run, Any]] = {}
    same: ScenarioError | None = None

    cache: dict[str, Any] = {}
    built: dict[tuple[Any, ...], ScenarioError | None] = {}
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
                _build_python(scenario, built)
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
