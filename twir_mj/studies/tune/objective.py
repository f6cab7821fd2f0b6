"""What a trial runs and how it is scored: the conditions (`conditions`), a trial's options applied
to a condition's scenario (`with_params`), one condition run and measured (`evaluate`), and the
score of a set of conditions (`score`); `check_tune` refuses, before any run, what no trial could run.

Scoring (stated in docs/tuning.md): a condition violates the constraints when it did not complete
(with `constraints.completed`), when a figure of `constraints.below` is not under its bound, or
when the objective's figure is unmeasured (None: a settling time never reached). A trial whose
conditions all hold scores the objective's figure aggregated over them (mean, or the worst case:
max when minimising, min when maximising); a trial with k of n conditions violating scores
penalty × (1 + k / n) (negated when maximising): worse than any feasible trial whose score is
under the penalty, and less bad the fewer conditions fail, so the sampler still learns from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from twir_mj.errors import ScenarioError
from twir_mj.scenario.overrides import set_key
from twir_mj.scenario.yaml_input import one_line
from twir_mj.studies.sweep.expansion import Run, expand, scenario_data
from twir_mj.studies.sweep.spec import SweepSpec, _plain_copy
from twir_mj.studies.sweep.validate import validate_runs
from twir_mj.studies.tune.spec import CONTACT_METRICS, TuneSpec, search_key

__all__ = ["Condition", "conditions", "list_defaults", "with_params", "evaluate", "figure", "score", "check_tune",
           "Score", "value_at"]


@dataclass(frozen=True)
class Condition:
    """One condition of the distribution: the sweep's run (its values) and its scenario data with
    the base's controller (a trial's options are applied on top, `with_params`)."""

    run: Run
    data: dict[str, Any]


@dataclass(frozen=True)
class Score:
    """A set of conditions scored: the value, whether every condition held, and how many did not."""

    value: float
    feasible: bool
    violating: int
    n: int


def conditions(spec: SweepSpec, base: Mapping[str, Any], source: str) -> list[Condition]:
    """The conditions of `spec` (grid × draws, the sweep's order) with their scenario data."""
    return [Condition(r, scenario_data(base, spec, r, source)) for r in expand(spec, source=source)]


def value_at(data: Any, dotted: str) -> Any:
    """data[a][b]… for dotted "a.b…", None where a part is missing or not a mapping."""
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return None
        data = data[part]
    return data


def list_defaults(spec: TuneSpec, first: Condition, source: str) -> dict[str, list[Any]]:
    """For each searched list (controller.Q[1] → controller.Q): the whole list the other entries are
    taken from, the validated controller's (the base's, `set`'s, or the kind's default). ScenarioError
    naming the search key where no list is there, or the index lies outside it."""
    from twir_mj.scenario.schema import parse_scenario

    wanted = {k: search_key(k) for k in spec.search if search_key(k)[1] is not None}
    if not wanted:
        return {}
    controller = parse_scenario(first.data, source, default_name="run").controller.model_dump(mode="json")
    out: dict[str, list[Any]] = {}
    for key, (plain, index) in wanted.items():
        held = value_at({"controller": controller}, plain)
        if not isinstance(held, list):
            raise ScenarioError(source, f"search.{one_line(key, 60)}", f"expected {one_line(plain, 60)} to hold a list "
                                f"in the base's controller or set (it holds {one_line(repr(held), 40)}; e.g. set "
                                "controller.gain: {lqr: {Q: [...], R: [...]}})")
        if not 0 <= int(index) < len(held):  # type: ignore[arg-type]
            raise ScenarioError(source, f"search.{one_line(key, 60)}", f"expected an index below {len(held)} "
                                f"(the length of {one_line(plain, 60)})")
        out[plain] = held
    return out


def with_params(data: Mapping[str, Any], params: Mapping[str, Any], lists: Mapping[str, list[Any]],
                source: str = "<tune>") -> dict[str, Any]:
    """A condition's scenario data with a trial's options set (params: search key → value; an
    entry of a list replaces that entry of the list in `lists`)."""
    out = _plain_copy(dict(data))
    changed: dict[str, list[Any]] = {}
    for key, value in params.items():
        plain, index = search_key(key)
        if index is None:
            set_key(out, plain, value, source)
        else:
            changed.setdefault(plain, list(lists[plain]))[index] = value
    for plain, values in changed.items():
        set_key(out, plain, values, source)
    return out


def figure(summary: Mapping[str, Any], name: str) -> float | None:
    """A dotted figure of a summary (rms_error.theta), None where it is missing or not a finite number."""
    v = value_at(dict(summary), name)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def _bound(scenario: Any, bound: float | str) -> float | None:
    """A constraint's bound in one condition: the number, or the value of that scenario key."""
    if not isinstance(bound, str):
        return float(bound)
    v = value_at(scenario.model_dump(mode="json"), bound)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else None


def evaluate(data: dict[str, Any], source: str, plant: str, spec: TuneSpec) -> dict[str, Any]:
    """Run one condition and measure it: status, reason, the objective's figure (`value`), each
    constrained figure and its bound, and the constraints it violates (`violations`, words)."""
    from twir_mj.output.metrics import summarize
    from twir_mj.scenario.schema import parse_scenario
    from twir_mj.sim.loop import simulate
    from twir_mj.studies.sweep.executors import _plant

    try:
        scenario = parse_scenario(data, source, default_name=str(data.get("name", "run")))
        summary = summarize(simulate(scenario, _plant(scenario, plant)))
    except ScenarioError as exc:
        return {"status": "failed", "reason": f"invalid: {exc}"[:400], "value": None, "violations": ["invalid"]}
    except Exception as exc:  # noqa: BLE001 - a condition that raises is a violated condition
        return {"status": "failed", "reason": f"{type(exc).__name__}: {exc}"[:400], "value": None,
                "violations": ["raised"]}
    row: dict[str, Any] = {"status": summary["status"], "reason": summary.get("reason"),
                           "t_end": summary.get("t_end"), "value": figure(summary, spec.objective.metric)}
    violations = []
    if spec.constraints.completed and summary["status"] != "completed":
        violations.append(str(summary["status"]))
    if row["value"] is None:
        violations.append(f"{spec.objective.metric} unmeasured")
    for name, bound in spec.constraints.below.items():
        v, b = figure(summary, name), _bound(scenario, bound)
        row[name], row[f"{name}_bound"] = v, b
        if v is None or b is None or not v < b:
            violations.append(f"{name} {v if v is None else f'{v:.3g}'} not below {b}")
    row["violations"] = violations
    return row


def score(rows: Sequence[Mapping[str, Any]], spec: TuneSpec) -> Score:
    """The score of `rows` (module docstring): the aggregate when every row holds, else the penalty."""
    n = len(rows)
    bad = sum(1 for r in rows if r["violations"])
    sign = 1.0 if spec.objective.direction == "minimize" else -1.0
    if bad or n == 0:
        return Score(sign * spec.penalty * (1.0 + bad / max(n, 1)), False, bad, n)
    values = [float(r["value"]) for r in rows]
    if spec.objective.aggregate == "mean":
        value = sum(values) / n
    else:
        value = max(values) if sign > 0 else min(values)
    return Score(value, True, 0, n)


def check_tune(spec: TuneSpec, base: Mapping[str, Any], path: str, base_source: str, plant: str
               ) -> tuple[list[Condition], list[Condition], dict[str, list[Any]]]:
    """Everything that can be refused before a trial runs (ScenarioError, one line naming the tune
    file's key): every training and held-out condition with the base's controller (the sweep's
    validation), each searched option at both ends of its range (every choice), a figure the plant
    cannot measure, a bound that is no number. Returns the training and held-out conditions and
    the searched lists (`list_defaults`)."""
    from twir_mj.scenario.schema import parse_scenario

    if plant != "mujoco":
        for where, name in [("objective.metric", spec.objective.metric)] + [(f"constraints.below.{k}", k) for k in
                                                                            spec.constraints.below]:
            if name in CONTACT_METRICS:
                raise ScenarioError(path, where, f"expected --plant mujoco for {name} (the {plant} plant measures no "
                                    "contact forces)")
    train_spec, test_spec = spec.conditions(), spec.test_conditions()
    train = conditions(train_spec, base, path)
    test = conditions(test_spec, base, path)
    for sweep, conds in ((train_spec, train), (test_spec, test)):
        validate_runs(sweep, base, [c.run for c in conds], path, base_source, plant=plant)
    lists = list_defaults(spec, train[0], path)
    first = train[0].data
    for key, rng in spec.search.items():
        for value in rng.extremes():
            try:
                parse_scenario(with_params(first, {key: value}, lists, path), path, default_name="run")
            except ScenarioError as exc:
                raise ScenarioError(path, f"search.{one_line(key, 60)}", one_line(
                    f"{value!r} makes the first condition invalid ({exc.key}: {exc.expected})", 300)) from None
    for name, bound in spec.constraints.below.items():
        if isinstance(bound, str):
            for c in train + test:
                if _bound(parse_scenario(c.data, path, default_name="run"), bound) is None:
                    raise ScenarioError(path, f"constraints.below.{name}", f"expected a number or a scenario key "
                                        f"holding a number in every condition ({one_line(bound, 60)} does not)")
    return train, test, lists
