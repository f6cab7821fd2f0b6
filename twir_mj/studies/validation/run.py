"""The whole validation: every section for the named parameter sets and the paper cases on them."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from twir_mj.plants.mjcf import build_model
from twir_mj.model.params import PERTURBATIONS, perturbed
from twir_mj.scenario.schema import Scenario, load_scenario, shortened
from twir_mj.studies.validation.checks import Check
from twir_mj.studies.validation.closed_loop import ClosedLoopRun, closed_loop, paper_cases
from twir_mj.studies.validation.linearisation import Linearisation, compare_linearization
from twir_mj.studies.validation.open_loop import OPEN_LOOP_INPUTS, OpenLoopRun, open_loop
from twir_mj.studies.validation.parameters import ModelFacts, check_parameters, model_facts, model_parameters
from twir_mj.studies.validation.variants import VARIANTS, OptionsRow, options_experiment

__all__ = ["Validation", "run_validation", "run_robot_validation", "robot_scenarios", "ROBOT_CHECK"]


@dataclass(frozen=True)
class Validation:
    """Everything run_validation measured, by parameter set (arrays kept for the plots)."""

    perturbations: tuple[str, ...]
    model: dict[str, ModelFacts]
    measured_parameters: dict[str, dict[str, float]]  # model_parameters of build_model(set)
    parameters: dict[str, tuple[Check, ...]]
    linearisation: dict[str, Linearisation]
    open_loop: dict[str, tuple[OpenLoopRun, ...]]
    closed_loop: tuple[ClosedLoopRun, ...]
    options: tuple[OptionsRow, ...] | None
    wall_time: float  # [s]
    robot: dict[str, Any] | None = None  # `--robot`: sim.robot.robot_record (parameters and their sources)

    def checks(self) -> list[Check]:
        """Every check, section by section: parameters, linearisation, open loop, closed loop."""
        out: list[Check] = []
        for c in self.parameters.values():
            out += c
        for lin in self.linearisation.values():
            out += lin.checks
        for runs in self.open_loop.values():
            for run in runs:
                out += run.checks
        for cl in self.closed_loop:
            out += cl.checks
        return out

    @property
    def passed(self) -> bool:
        """Every check within its tolerance."""
        return all(c.ok for c in self.checks())


def _scenarios(files: Sequence[Path], perturbations: Sequence[str], duration: float | None) -> list[Scenario]:
    """The scenarios of `files` whose plant uses one of `perturbations`, shortened to `duration` [s]."""
    out = []
    for f in files:
        sc = load_scenario(f)
        if sc.plant.perturbation not in perturbations:
            continue
        out.append(sc if duration is None else shortened(sc, duration))
    return out


def run_validation(
    perturbations: Sequence[str] = tuple(PERTURBATIONS),
    *,
    scenario_files: Sequence[Path] | None = None,
    duration: float | None = None,
    options: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> Validation:
    """Run all sections for the named parameter sets and the paper cases on them.

    Args:
        perturbations: parameter sets for the parameter, linearisation and open-loop sections;
            the closed loop runs the paper cases whose plant uses one of them.
        scenario_files: the closed-loop scenarios (default: scenarios/paper_case*.yaml).
        duration: if given, shorten every closed-loop scenario to this many seconds.
        options: also run the modelling-options experiment (section 6).
        progress: progress(done, total) over the tasks.
    """
    start = time.perf_counter()
    files = paper_cases() if scenario_files is None else list(scenario_files)
    scenarios = _scenarios(files, perturbations, duration)
    total = len(perturbations) * (2 + len(OPEN_LOOP_INPUTS)) + len(scenarios)
    if options:
        total += len(VARIANTS) * len(scenarios)
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done, total)

    facts: dict[str, ModelFacts] = {}
    measured: dict[str, dict[str, float]] = {}
    parameters: dict[str, tuple[Check, ...]] = {}
    linearisation: dict[str, Linearisation] = {}
    open_loops: dict[str, tuple[OpenLoopRun, ...]] = {}
    for name in perturbations:
        p = perturbed(name)
        model = build_model(p)
        facts[name] = model_facts(p)
        measured[name] = model_parameters(model)
        parameters[name] = tuple(check_parameters(model, p, case=name))
        tick()
        linearisation[name] = compare_linearization(p, case=name)
        tick()
        runs = []
        for exp in OPEN_LOOP_INPUTS:
            runs.append(open_loop(p, exp, case=name))
            tick()
        open_loops[name] = tuple(runs)
    closed = []
    for sc in scenarios:
        closed.append(closed_loop(sc))
        tick()
    rows = None
    if options:
        analytic = {cl.scenario: cl.result_analytic for cl in closed}
        rows = tuple(options_experiment(scenarios, analytic, tick=tick))
    return Validation(
        perturbations=tuple(perturbations),
        model=facts,
        measured_parameters=measured,
        parameters=parameters,
        linearisation=linearisation,
        open_loop=open_loops,
        closed_loop=tuple(closed),
        options=rows,
        wall_time=time.perf_counter() - start,
    )


ROBOT_CHECK: dict[str, Any] = {
    "description": "validation of a robot: setpoint from a tilt, LQR designed on its nominal parameters + observer",
    "duration": 3.0,
    "initial_state": {"theta": 0.05},
    "reference": {"kind": "setpoint", "x": 0.5, "psi": 0.2},
    "controller": {"kind": "lqr_dob", "gain": {"lqr": {"Q": [1.0, 10.0, 1.0, 0.1, 0.1, 0.1], "R": [10.0, 10.0]}}},
}
"""The closed-loop case `twir validate --robot` runs on a robot without shipped scenarios: from a
0.05 rad tilt to x = 0.5 m, ψ = 0.2 rad in 3 s, an LQR designed on the robot's own eq. (13) A, B
(R = 10 keeps the fastest pole of robots from 0.4 kg up well inside the 1 ms period)."""


def robot_scenarios(robot: str, files: Sequence[Path] | None = None) -> list[Scenario]:
    """The closed-loop scenarios of `robot` (a shipped name or a robot file): `files` if given
    (their robot replaced by this one), else the shipped robot's scenarios/robots/<name>_*.yaml,
    else ROBOT_CHECK on it. ScenarioError naming `--robot` for a robot that cannot be read."""
    from twir_mj.resources import scenarios_dir, shipped_robots
    from twir_mj.scenario.paths import is_robot_path, resolve
    from twir_mj.scenario.schema import parse_scenario, with_changes

    if is_robot_path(robot):
        robot = resolve(robot, None)  # given on the command line: relative to the working directory
    if files is None and robot in shipped_robots():
        return [load_scenario(f) for f in sorted((scenarios_dir() / "robots").glob(f"{robot}_*.yaml"))] or [
            parse_scenario(ROBOT_CHECK | {"robot": robot}, "--robot", default_name=f"{robot}_check")]
    if files:
        return [with_changes(load_scenario(f), f"--robot {robot}", robot=robot) for f in files]
    return [parse_scenario(ROBOT_CHECK | {"robot": robot}, "--robot", default_name=f"{Path(robot).stem}_check")]


def run_robot_validation(
    robot: str,
    *,
    scenario_files: Sequence[Path] | None = None,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Validation:
    """Sections 1–5 for one robot (a shipped name, a robot YAML or an MJCF; `sim.robot`): its
    MuJoCo model (build_model's, or the user's MJCF prepared) against its nominal parameters
    (an MJCF's as extracted), the linearisation against eq. (13) of those parameters (nothing
    printed to compare with), the open-loop inputs, and its closed-loop scenarios
    (`robot_scenarios`) on both plants. Parameter-set names in the result are the robot's name."""
    from twir_mj.sim.robot import nominal_params, robot_record, scenario_model

    start = time.perf_counter()
    scenarios = robot_scenarios(robot, scenario_files)
    if duration is not None:
        scenarios = [shortened(sc, duration) for sc in scenarios]
    first = scenarios[0]
    name = first.robot.label
    p = nominal_params(first)
    model = scenario_model(first, p)
    total = 2 + len(OPEN_LOOP_INPUTS) + len(scenarios)
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done, total)

    mjcf = first.robot.kind == "mjcf"
    # An MJCF robot's parameters are what the importer extracted from this very model (stated in
    # `robot`, with their sources); section 1's single-body measurement in the chassis frame does
    # not apply to a chassis of several bodies facing another way: the other sections test them.
    parameters = () if mjcf else tuple(check_parameters(model, p, case=name))
    tick()
    lin = compare_linearization(p, model=model, case=name, printed=False)
    tick()
    runs = []
    for exp in OPEN_LOOP_INPUTS:
        runs.append(open_loop(p, exp, model=model, case=name))
        tick()
    closed = []
    for sc in scenarios:
        closed.append(closed_loop(sc))
        tick()
    return Validation(
        perturbations=(name,),
        model={name: model_facts(p, model)},
        measured_parameters={name: p.as_dict() if mjcf else model_parameters(model)},
        parameters={name: parameters},
        linearisation={name: lin},
        open_loop={name: tuple(runs)},
        closed_loop=tuple(closed),
        options=None,
        wall_time=time.perf_counter() - start,
        robot=robot_record(first),
    )
