"""The whole validation: every section for the named parameter sets and the paper cases on them."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from twir_mj.plants.mjcf import build_model
from twir_mj.model.params import PERTURBATIONS, perturbed
from twir_mj.scenario.schema import Scenario, load_scenario, shortened
from twir_mj.studies.validation.checks import Check
from twir_mj.studies.validation.closed_loop import ClosedLoopRun, closed_loop, paper_cases
from twir_mj.studies.validation.linearisation import Linearisation, compare_linearization
from twir_mj.studies.validation.open_loop import OPEN_LOOP_INPUTS, OpenLoopRun, open_loop
from twir_mj.studies.validation.parameters import ModelFacts, check_parameters, model_facts, model_parameters
from twir_mj.studies.validation.variants import VARIANTS, OptionsRow, options_experiment

__all__ = ["Validation", "run_validation"]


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
