"""What a sweep expands to: its runs (`Run`, with a stable id), each run's scenario, and the
digests that tell runs apart (`context_digest`, part of every id; `simulation_digest`, equal for
two scenarios that simulate the same).

Every run is the base scenario (with the command line's `--set` overrides) with its controller
kind, then the sweep's `set`, then its values applied (`scenario_data`). The runs are the grid ×
the random draws × the controllers, in a fixed order (`expand`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from twir_mj.controllers.registry import CONTROLLER_KINDS, KIND_OPTIONS
from twir_mj.errors import ScenarioError
from twir_mj.scenario.overrides import set_key
from twir_mj.studies.sweep.spec import SweepSpec, Value, _plain_copy

__all__ = ["Run", "context_digest", "expand", "scenario_data", "draws_random_numbers", "simulation_digest",
           "first_valid_scenario", "first_valid_scenarios", "run_kinds"]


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


def _user_files(base: Mapping[str, Any], spec: "SweepSpec") -> dict[str, str]:
    """The sha256 of every file of the user's that the runs read (a robot file and its MJCF, a
    controller factory's .py), named in the base or in a grid axis; "missing" for one that is not
    there (the run's validation says so). So a resume after the user edited one of them runs again
    instead of reusing results of the old file. Files an MJCF includes are not followed."""
    from twir_mj.scenario.paths import is_robot_path, resolve, split_factory

    named: list[str] = []

    def add_robot(value: Any) -> None:
        if isinstance(value, str) and is_robot_path(value):
            named.append(resolve(value, None))
            if not value.lower().endswith(".xml"):
                try:
                    from twir_mj.scenario.robot_spec import read_robot_file

                    mjcf = read_robot_file(resolve(value, None)).mjcf
                except (ScenarioError, ValueError, OSError):  # refused by the runs' validation
                    mjcf = None
                if mjcf:
                    named.append(mjcf)
        elif isinstance(value, Mapping) and isinstance(value.get("mjcf"), str):
            named.append(resolve(value["mjcf"], None))

    def add_factory(value: Any) -> None:
        if isinstance(value, str):
            where, _, is_file = split_factory(value)
            if is_file:
                named.append(resolve(where, None))

    add_robot(base.get("robot"))
    controller = base.get("controller")
    if isinstance(controller, Mapping):
        add_factory(controller.get("factory"))
    for key, values in spec.grid.items():
        for value in values:
            if key == "robot":
                add_robot(value)
            elif key == "controller.factory":
                add_factory(value)
    out: dict[str, str] = {}
    for path in sorted(set(named)):
        try:
            out[path] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError:
            out[path] = "missing"
    return out


def context_digest(base: Mapping[str, Any], spec: "SweepSpec", plant: str) -> str:
    """What every run of a sweep shares, as a short digest (part of each run's id): the base, the
    sweep's `set`, the plant and the contents of the user's files the runs read (`_user_files`)."""
    data = {"base": base, "set": spec.set, "plant": plant}
    files = _user_files(base, spec)
    if files:  # only then: the ids of sweeps that read no user file stay what they were
        data["files"] = files
    try:
        text = json.dumps(data, sort_keys=True, default=str)
    except TypeError:  # keys of mixed types (YAML allows `1:` beside `name:`): not sortable
        text = json.dumps(data, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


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
    replaced by the parameters they give (`sim.robot.true_params`), the robot by its nominal
    parameters (`sim.robot.nominal_params`), the seed dropped where nothing
    draws random numbers (`draws_random_numbers`)."""
    from twir_mj.sim.robot import nominal_params, true_params

    data = scenario.model_dump(mode="python", round_trip=True)
    data.pop("name", None)
    data.pop("description", None)
    plant = data["plant"]
    plant.pop("perturbation", None)
    plant.pop("perturbation_scale", None)
    plant["params"] = true_params(scenario).as_dict()
    data["robot"] = nominal_params(scenario).as_dict()  # what the controller is designed on
    if not draws_random_numbers(scenario):
        data.pop("seed", None)
    text = json.dumps(data, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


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
