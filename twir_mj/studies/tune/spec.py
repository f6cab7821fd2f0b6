"""The tune file: its schema (`TuneSpec`) and loading it with its base scenario (`load_tune`).

A tune file is a sweep file (base, set, grid, random: the scenario distribution the controller
must hold over, `twir_mj.studies.sweep.spec`) with what to search and how to score:

    base: ../realistic/case1.yaml
    set: {duration: 3.0}
    grid: {initial_state.theta: [0.1, 0.3]}                  # conditions in every draw
    random: {n: 4, seed: 0, ranges: {plant.friction: [0.6, 1.0]}}   # the training draws
    test_draws: {n: 4, seed: 1}                                # held-out draws of the same ranges
    search:                                                    # controller option → its range
      controller.q_bandwidth: {log: [20.0, 400.0]}             # float on a log scale
      controller.traction_mu: {float: [0.4, 1.0]}
      controller.relinearize_every: {int: [1, 10]}
      controller.estimate_limit: {choices: [0.5, 1.0, null]}
      controller.gain.lqr.Q[1]: {log: [1.0, 1000.0]}           # one entry of a list (Q's θ weight)
    objective: {metric: rms_error.theta, aggregate: mean, direction: minimize}
    constraints: {completed: true, below: {max_traction_ratio_after_50ms: plant.friction}}
    penalty: 1000.0
    trials: 30
    seed: 0

`TuneSpec.conditions()` and `TuneSpec.test_conditions()` are the sweep specs of the training and
held-out conditions; the training draws and the test draws share the ranges, not the seed.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator, model_validator

from twir_mj.errors import ScenarioError
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.paths import absolute_paths
from twir_mj.scenario.yaml_input import one_line, read_yaml
from twir_mj.studies.sweep.spec import FiniteValue, RandomSpec, SweepSpec, _check_keys, _check_sizes, _short, count_runs

__all__ = ["TuneSpec", "ParamRange", "Objective", "Constraints", "TestDraws", "load_tune", "search_key", "METRICS",
           "CONTACT_METRICS", "MAX_TRIALS", "MAX_CONDITIONS"]

METRICS = (
    *(f"{group}.{c}" for group in ("rms_error", "max_abs_error", "final_error", "settling_time_5pct")
      for c in ("x", "theta", "psi")),
    "max_abs_torque", "rms_torque_rate", "d_hat_rms_error_after_2s", "t_end",
    "max_traction_ratio", "max_traction_ratio_after_50ms", "wheel_lift_time", "slip_distance",
    "slip_time",
)
"""The figures of summary.json (`twir_mj.output.metrics.summarize`) a tune may score or bound (dotted:
rms_error.theta is summary["rms_error"]["theta"]); tests/test_tune.py checks each is there."""
CONTACT_METRICS = ("max_traction_ratio", "max_traction_ratio_after_50ms", "wheel_lift_time", "slip_distance",
                   "slip_time")
"""Figures only a plant with contact forces measures (MuJoCo; None on the analytic plant)."""
MAX_TRIALS = 100_000
"""Most trials one tune may ask for."""
MAX_CONDITIONS = 10_000
"""Most conditions (grid × draws) a trial runs, training or held-out."""
SEARCH_KEY = re.compile(r"^controller(\.[A-Za-z_]\w*)+(\[(\d+)\])?$")
"""A searched key: a dotted controller option, optionally one entry of a list there ([i])."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Number = Annotated[float, Field(allow_inf_nan=False)]


class ParamRange(_Strict):
    """One searched option: exactly one of float [low, high], log [low, high] (low > 0), int
    [low, high], or choices [a, b, …] (numbers, strings, booleans, null)."""

    float_: tuple[Number, Number] | None = Field(None, alias="float")
    log: tuple[Number, Number] | None = None
    int_: tuple[Annotated[int, Strict()], Annotated[int, Strict()]] | None = Field(None, alias="int")
    choices: tuple[FiniteValue | None, ...] | None = None

    @model_validator(mode="after")
    def _one(self) -> "ParamRange":
        given = [k for k in ("float_", "log", "int_", "choices") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("expected exactly one of float: [low, high], log: [low, high], int: [low, high], "
                             "choices: [...]")
        bounds = self.float_ or self.log or self.int_
        if bounds is not None and not bounds[0] < bounds[1]:
            raise ValueError(f"expected low < high (got {list(bounds)}; a constant belongs in set)")
        if self.log is not None and self.log[0] <= 0:
            raise ValueError(f"log: expected 0 < low (got {self.log[0]})")
        if self.choices is not None and (len(self.choices) < 2 or len(set(map(repr, self.choices))) != len(self.choices)):
            raise ValueError("choices: expected at least two distinct values")
        return self

    def extremes(self) -> tuple[Any, ...]:
        """The values whose validity is checked up front: the ends of a range, every choice."""
        return self.choices if self.choices is not None else tuple(self.float_ or self.log or self.int_)  # type: ignore[arg-type]


class Objective(_Strict):
    """The score of a trial: `metric` of every condition, aggregated (mean, or the worst case)."""

    metric: Annotated[str, Strict()]
    aggregate: Literal["mean", "worst"] = "mean"
    direction: Literal["minimize", "maximize"] = "minimize"

    @field_validator("metric")
    @classmethod
    def _known(cls, v: str) -> str:
        return _metric(v)


def _metric(v: str) -> str:
    if v not in METRICS:
        from twir_mj.errors import close_names

        close = close_names(v, METRICS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"expected a figure of summary.json, one of {', '.join(METRICS)}{hint}")
    return v


class Constraints(_Strict):
    """What a feasible trial holds in every condition: completed (no fall, no divergence) and each
    figure of `below` under its bound (a number, or a scenario key whose value in the condition is
    the bound: max_traction_ratio_after_50ms: plant.friction)."""

    completed: bool = True
    below: dict[str, Number | Annotated[str, Strict()]] = {}

    @field_validator("below")
    @classmethod
    def _figures(cls, v: dict[str, Any]) -> dict[str, Any]:
        for key in v:
            try:
                _metric(key)
            except ValueError as exc:
                raise ValueError(f"{one_line(key, 60)}: {exc}") from None
        return v


class TestDraws(_Strict):
    """The held-out draws: n draws of the training ranges with another seed."""

    n: Annotated[int, Strict(), Field(ge=1, le=MAX_CONDITIONS)]
    seed: Annotated[int, Strict(), Field(ge=0)]


class TuneSpec(_Strict):
    """A tune file, validated (see the module docstring)."""

    base: Annotated[str, Strict()]
    description: str = ""
    set: dict[str, Any] = {}
    grid: dict[str, tuple[FiniteValue, ...]] = {}
    random: RandomSpec
    test_draws: TestDraws
    search: dict[str, ParamRange]
    objective: Objective
    constraints: Constraints = Constraints()
    penalty: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1000.0
    trials: Annotated[int, Strict(), Field(ge=1, le=MAX_TRIALS)]
    seed: Annotated[int, Strict(), Field(ge=0)] = 0
    startup_trials: Annotated[int, Strict(), Field(ge=1)] = 10
    prune: bool = True

    @field_validator("search")
    @classmethod
    def _keys(cls, v: dict[str, ParamRange]) -> dict[str, ParamRange]:
        if not v:
            raise ValueError("expected at least one controller option to search")
        for key in v:
            m = SEARCH_KEY.match(key)
            if m is None or key.split("[")[0] == "controller.kind":
                raise ValueError(f"{one_line(key, 60)}: expected a controller option, controller.<option> or "
                                 "controller.<option>[i] for one entry of a list (the kind is the base's)")
        return v

    @model_validator(mode="after")
    def _seed_apart(self) -> "TuneSpec":
        if self.test_draws.seed == self.random.seed:
            raise ValueError("test_draws.seed: expected a seed other than random.seed (the same seed draws the "
                             "training conditions again: nothing is held out)")
        return self

    def conditions(self) -> SweepSpec:
        """The training conditions as a sweep spec (grid × the random draws)."""
        return SweepSpec(base=self.base, set=self.set, grid=self.grid, random=self.random)

    def test_conditions(self) -> SweepSpec:
        """The held-out conditions: the grid × test_draws.n draws of the same ranges, seed test_draws.seed."""
        draws = self.random.model_copy(update={"n": self.test_draws.n, "seed": self.test_draws.seed})
        return SweepSpec(base=self.base, set=self.set, grid=self.grid, random=draws)


def search_key(key: str) -> tuple[str, int | None]:
    """A searched key as (the dotted scenario key, the list index or None): controller.Q[1] → (controller.Q, 1)."""
    m = SEARCH_KEY.match(key)
    if m is None:  # pragma: no cover - TuneSpec validated it
        raise ValueError(key)
    return (key[: m.start(2)], int(m[3])) if m[2] else (key, None)


def _validation_error(exc: ValidationError, source: str) -> ScenarioError:
    err = exc.errors()[0]
    loc = [str(p) for p in err["loc"]]
    loc = [p.removesuffix("_") if p in ("float_", "int_") else p for p in loc]
    if loc and loc[-1] in ("function-after[_one()]",):
        loc = loc[:-1]
    msg = err["msg"].removeprefix("Value error, ")
    key = ".".join(one_line(p, 60) for p in loc) or "(top level)"
    if err["type"] == "value_error" and (named := re.match(r"(\S+): (.*)", msg)) and not named[1].startswith("expected"):
        key, msg = f"{key}.{named[1]}" if key != "(top level)" else named[1], named[2]
    elif err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {_short(err['input'])})"
    return ScenarioError(source, one_line(key, 80), one_line(msg))


def load_tune(path: str | Path) -> tuple[TuneSpec, dict[str, Any], str]:
    """The tune spec, its base scenario's raw mapping and the base's source. ScenarioError (one line
    naming the file and the key) for a bad tune file; the runs themselves are checked by
    `twir_mj.studies.tune.objective.check_tune`."""
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(str(path), "(top level)", "expected a mapping of keys to values")
    try:
        spec = TuneSpec.model_validate(data)
    except ValidationError as exc:
        raise _validation_error(exc, str(path)) from None
    for which, sweep in (("random", spec.conditions()), ("test_draws", spec.test_conditions())):
        if count_runs(sweep) > MAX_CONDITIONS:
            raise ScenarioError(str(path), which, f"expected at most {MAX_CONDITIONS} conditions (grid × draws; got "
                                f"{count_runs(sweep)})")
    _check_keys(spec.conditions(), str(path))
    for key in spec.search:  # inside a key of set is fine (set: {controller.gain: {lqr: …}}, then Q[1] searched)
        plain = search_key(key)[0]
        for name, other in [*(("set", k) for k in spec.set), *(("grid", k) for k in spec.grid),
                            *(("random.ranges", k) for k in spec.random.ranges)]:
            inside_set = name == "set" and plain.startswith(other + ".")
            if not inside_set and (plain == other or plain.startswith(other + ".") or other.startswith(plain + ".")):
                raise ScenarioError(str(path), f"search.{one_line(key, 60)}", f"expected a key no other entry sets "
                                    f"({name} sets {one_line(other, 60)})")
    base = Path(spec.base)
    base_path = resolve_scenario(spec.base) if len(base.parts) == 1 and not base.suffix else path.parent / base
    base_data = absolute_paths(read_yaml(base_path), base_path.parent)
    if not isinstance(base_data, dict):
        raise ScenarioError(str(base_path), "(top level)", "expected a mapping of keys to values")
    base_data.setdefault("name", base_path.stem)
    _check_sizes(spec.conditions(), base_data, str(path))
    if not math.isfinite(spec.penalty):  # pragma: no cover - the schema refuses it
        raise ScenarioError(str(path), "penalty", "expected a finite number")
    return spec, base_data, str(base_path)
