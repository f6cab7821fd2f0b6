"""Property-based fuzz of scenario input (hypothesis, derandomized: the same examples every run).

Whatever the file, `load_scenario` returns a Scenario (whose controller and environment can be
built) or raises ScenarioError with one line under 300 characters that starts with the file's
name — never another exception. Inputs: (a) random bytes and text, (b) YAML documents built from
the schema's own keys (found by introspecting the pydantic models) with values of every kind —
wrong types, huge, tiny, NaN and boundary numbers, nesting, shared objects written as YAML
aliases, (c) mutations of the shipped scenarios, as text and as data. And at the CLI level,
`twir run` on generated valid short scenarios exits 0 with a summary.json or 2 with nothing
written, never 1.

Figures (examples, time) are in docs/reliability.md ("Fuzzing"); the whole file runs in CI in
well under a minute.
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
import types
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.sim.environment import Environment
from twir_mj.errors import ScenarioError
from twir_mj.scenario.schema import Scenario, build_controller, load_scenario

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = {p.stem: p.read_text(encoding="utf-8") for p in sorted((ROOT / "scenarios").glob("*.yaml"))}


def fuzz_settings(n: int) -> settings:
    """Reproducible in CI (derandomized, no example database), no deadline on a shared CPU."""
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.data_too_large],
    )


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="twir-fuzz-") as d:
        yield Path(d)


def check_load(path: Path) -> Scenario | None:
    """The contract of load_scenario on `path`; the Scenario when it is valid."""
    try:
        scenario = load_scenario(path)
    except ScenarioError as exc:
        text = str(exc)
        assert len(text.splitlines()) == 1, text
        assert len(text) < 300, text
        assert text.startswith(f"{path}: "), text
        event(f"refused: {'line N' if exc.key.startswith('line ') else exc.key.split('.')[0]}")  # --hypothesis-show-statistics
        return None
    assert isinstance(scenario, Scenario)
    event("valid scenario")
    build_controller(scenario.controller, scenario.control_period)  # a valid design builds
    try:
        env = Environment(scenario, "analytic")
    except ScenarioError as exc:  # a condition the analytic plant cannot represent: bad input too
        assert exc.key in ("environment.friction_change", "sensor.model", "plant.friction"), str(exc)
        assert "--plant mujoco" in exc.expected, str(exc)
    else:
        env.reset()
    return scenario


def write(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    return path


# (a) random bytes and text --------------------------------------------------------------------
@fuzz_settings(150)
@given(data=st.binary(max_size=600))
def test_random_bytes(workdir: Path, data: bytes) -> None:
    check_load(write(workdir / "bytes.yaml", data))


YAML_ALPHABET = st.sampled_from(list(":-[]{},&*!|>'\"#%@`?\n\t <=~.") + ["<<", "&a", "*a", "!!", "---", "...", "1e9"])


@fuzz_settings(150)
@given(text=st.one_of(st.text(max_size=300), st.lists(st.one_of(YAML_ALPHABET, st.text(max_size=4)), max_size=80).map("".join)))
def test_random_text(workdir: Path, text: str) -> None:
    check_load(write(workdir / "text.yaml", text))


# (b) documents from the schema's keys, values of every kind -----------------------------------
def _named_bounds(metadata: list) -> list[tuple[str, float]]:
    """(ge|gt|le|lt, bound) of a field's annotated_types metadata."""
    return [(a, getattr(m, a)) for m in metadata for a in ("ge", "gt", "le", "lt") if isinstance(getattr(m, a, None), (int, float))]


def numbers(metadata: list, integer: bool = False, quiet: bool = False) -> st.SearchStrategy:
    """Ordinary values inside the field's bounds; unless quiet, also values at and just beyond
    each bound, extremes, subnormals, NaN and inf, huge integers, and ints for floats."""
    bounds = _named_bounds(metadata)
    lo = max([b for m, b in bounds if m in ("ge", "gt")], default=None)
    hi = min([b for m, b in bounds if m in ("le", "lt")], default=None)
    if integer:
        low = int(lo) if lo is not None else -100
        inside = st.integers(low, min(int(hi) if hi is not None else 100, max(low, 0) + 100))
    else:  # small values first: ranges like [1e-6, 3600] are mostly used near their bottom
        low = float(lo) if lo is not None else -10.0
        high = min(float(hi) if hi is not None else 10.0, max(low, 0.0) + 10.0)
        inside = st.floats(low, high, exclude_min=True, exclude_max=True) if low < high else st.just(low)
    if quiet:
        return inside
    edges: list[Any] = [0, 1, -1, 1e-300, 5e-324, 1.7e308, -1.7e308, math.inf, -math.inf, math.nan, 2**64, 10**400]
    for _, b in bounds:
        edges += [b, -b, math.nextafter(float(b), math.inf), math.nextafter(float(b), -math.inf)]
        if isinstance(b, int):
            edges += [b - 1, b + 1]
    anything = st.integers() if integer else st.floats(allow_nan=True, allow_infinity=True)
    return st.one_of(st.sampled_from(edges), anything, inside, inside, inside, st.integers(-1000, 1000))


SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.floats(),
    st.text(max_size=12),
    st.sampled_from(["yes", "no", "on", "~", "1e400", ".nan", "0x1F", "1:30", "2001-02-30", "paper_eq45", "lqr"]),
)
GARBAGE = st.recursive(
    SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)), max_leaves=12
)


def _strip(tp: Any) -> tuple[Any, list]:
    """The type under Annotated[…], and its metadata (bounds included, from nested FieldInfos)."""
    metadata: list = []
    while get_origin(tp) is Annotated:
        args = get_args(tp)
        tp, metadata = args[0], metadata + list(args[1:])
        for m in args[1:]:
            metadata += list(getattr(m, "metadata", []) or [])
    return tp, metadata


def for_type(tp: Any, metadata: list, quiet: bool) -> st.SearchStrategy:
    """Values for annotation `tp`: plausible ones (its metadata's bounds) and, unless quiet, an
    eighth of the time garbage of any type and shape."""
    tp, more = _strip(tp)
    metadata = metadata + more
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        plausible = st.one_of(*[for_type(a, [], quiet) for a in get_args(tp)])
    elif origin is Literal:
        plausible = st.sampled_from(get_args(tp))
    elif origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            plausible = st.lists(for_type(args[0], [], quiet), max_size=3)
        else:
            items = [for_type(a, [], quiet) for a in args]
            exact = st.tuples(*items).map(list)
            plausible = exact if quiet else st.one_of(exact, exact, st.lists(items[0], max_size=len(items) + 2))
    elif isinstance(tp, type) and issubclass(tp, BaseModel):
        plausible = model_doc(tp, quiet)
    elif tp in (float, int):
        plausible = numbers(metadata, integer=tp is int, quiet=quiet)
    elif tp is str:
        plausible = st.sampled_from(["none", "case3"]) if quiet else st.one_of(st.text(max_size=20), st.sampled_from(["none", "case3", ""]))
    elif tp is type(None):
        plausible = st.none()
    else:  # pragma: no cover - a type the fuzz does not know yet: garbage only
        plausible = GARBAGE
    return plausible if quiet else st.one_of(*[plausible] * 7, GARBAGE)


_MODEL_CACHE: dict[tuple[type, bool], st.SearchStrategy] = {}


def model_doc(model: type[BaseModel], quiet: bool = False) -> st.SearchStrategy:
    """A mapping with `model`'s required keys and some of the others; unless quiet, at times an
    unknown key too."""
    if (model, quiet) not in _MODEL_CACHE:
        fields = {name: for_type(f.annotation, list(f.metadata), quiet) for name, f in model.model_fields.items()}
        needed = {name for name, f in model.model_fields.items() if f.is_required() and name != "name"}
        if quiet:  # the free-text and the slip-only keys say nothing of robustness, and block runs
            fields = {k: v for k, v in fields.items() if k not in ("name", "description", "friction_change")}
        required = {k: v for k, v in fields.items() if k in needed}
        optional = {k: v for k, v in fields.items() if k not in needed}
        doc = st.fixed_dictionaries(required, optional=optional)
        if not quiet:
            stranger = st.tuples(doc, st.sampled_from(["bogus", "Duration", "gamma", "K", "lqr", 1, None, True]), GARBAGE)
            doc = st.one_of(*[doc] * 7, stranger.map(lambda t: t[0] | {t[1]: t[2]}))
        _MODEL_CACHE[model, quiet] = doc
    return _MODEL_CACHE[model, quiet]


def containers(value: Any, out: list) -> list:
    if isinstance(value, dict):
        out.append(value)
        for v in value.values():
            containers(v, out)
    elif isinstance(value, list):
        out.append(value)
        for v in value:
            containers(v, out)
    return out


def share(doc: Any, data: st.DataObject) -> Any:
    """Make one container hold another one again: yaml.safe_dump writes it as an anchor and alias."""
    found = containers(doc, [])
    if len(found) >= 2:
        holder = data.draw(st.sampled_from(found))
        shared = data.draw(st.sampled_from(found))
        if holder is not shared and not any(c is holder for c in containers(shared, [])):
            if isinstance(holder, dict) and holder:
                holder[data.draw(st.sampled_from(sorted(holder, key=repr)))] = shared
            elif isinstance(holder, list) and holder:
                holder[data.draw(st.integers(0, len(holder) - 1))] = shared
    return doc


def dump(doc: Any) -> str:
    return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)


@fuzz_settings(200)
@given(doc=st.one_of(model_doc(Scenario), model_doc(Scenario, quiet=True)), data=st.data())
def test_schema_shaped_documents(workdir: Path, doc: dict, data: st.DataObject) -> None:
    period = doc.get("control_period", 0.001)
    if isinstance(period, float) and 1e-6 <= period <= 1.0 and data.draw(st.booleans()):
        doc["duration"] = period * data.draw(st.integers(1, 1000))  # a whole number of periods
    if data.draw(st.booleans()):
        doc = share(doc, data)
    check_load(write(workdir / "schema.yaml", dump(doc)))


# (c) mutations of the shipped scenarios -------------------------------------------------------
TOKENS = st.sampled_from(
    [": ", "- ", "[", "]", "{", "}", ",", "&a ", "*a", "!!str ", "!!float ", "\t", "\n", "'", '"', "1e999", "1.0e+999", ".nan",
     "~", "<<: *a", "? ", "#", "  ", "-1", "0", "1e-320", "true", "\x00", "\ufeff", "é", "duration: 1.0\n", "kind: lqr\n"]
)


@st.composite
def text_mutation(draw) -> str:
    text = SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))]
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "replace", "duplicate-line"]))
        if op == "insert":
            text = text[:i] + draw(st.one_of(TOKENS, st.text(max_size=3))) + text[i:]
        elif op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 20)) :]
        elif op == "replace":
            text = text[:i] + draw(TOKENS) + text[i + 1 :]
        else:
            lines = text.splitlines(keepends=True)
            k = draw(st.integers(0, max(0, len(lines) - 1)))
            text = "".join(lines[: k + 1] + lines[k:])
    return text


@fuzz_settings(200)
@given(text=text_mutation())
def test_text_mutations_of_the_shipped_scenarios(workdir: Path, text: str) -> None:
    check_load(write(workdir / "mutated.yaml", text))


def _paths(value: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _paths(v, prefix + (i,))
    return out


NEW_VALUES = st.one_of(
    GARBAGE,
    numbers([]),
    st.sampled_from([[0.1, 0.2], [1e308, -1e308], [[1] * 6, [1] * 6], {"lqr": {"Q": [0] * 6, "R": [1, 1]}}, {"K": [[0] * 6]}]),
)


@fuzz_settings(200)
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_data_mutations_of_the_shipped_scenarios(workdir: Path, name: str, data: st.DataObject) -> None:
    doc = copy.deepcopy(yaml.safe_load(SHIPPED[name]))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(_paths(doc)[1:]))
        parent = doc
        for step in path[:-1]:
            parent = parent[step]
        if data.draw(st.integers(0, 4)) == 0 and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = copy.deepcopy(data.draw(NEW_VALUES))  # sampled_from shares its values
    check_load(write(workdir / f"{name}.yaml", dump(doc)))


# CLI: valid short scenarios run (exit 0) or are bad input (exit 2), never exit 1 ---------------
PERIODS = [0.001, 0.0005, 0.002, 0.0025, 0.005]
SMALL = st.floats(-2.0, 2.0, allow_nan=False)
PAIR = st.lists(SMALL, min_size=2, max_size=2)
REFERENCES = st.one_of(
    st.fixed_dictionaries({"kind": st.just("setpoint")}, optional={"x": SMALL, "theta": SMALL, "psi": SMALL}),
    st.fixed_dictionaries({"kind": st.just("circle")}, optional={"speed": SMALL, "yaw_rate": SMALL}),
    st.fixed_dictionaries({"kind": st.just("figure_eight")}, optional={"period": st.floats(1e-6, 100), "amplitude": SMALL}),
    st.fixed_dictionaries({"kind": st.just("rounded_square")}, optional={"side": st.floats(1e-3, 5), "radius": st.floats(1e-3, 2)}),
    st.fixed_dictionaries({"kind": st.just("speed_profile")}, optional={"distance": st.floats(1e-6, 1e6), "max_accel": st.floats(1e-6, 1e6)}),
)
GAINS = st.one_of(
    st.just("paper_eq45"),
    st.builds(lambda q: {"lqr": {"Q": q, "R": [1.0, 1.0]}}, st.lists(st.floats(0.01, 100), min_size=6, max_size=6)),
    st.builds(lambda k: {"K": [k[:6], k[6:]]}, st.lists(st.floats(-1e12, 1e12), min_size=12, max_size=12)),
)
CONTROLLERS = st.one_of(
    st.fixed_dictionaries({"kind": st.sampled_from(["lqr", "lqr_dob", "tracking", "tracking_dob"])}, optional={"gain": GAINS}),
    st.fixed_dictionaries({"kind": st.just("hinf_relin")}, optional={"gamma": st.floats(2.0, 100.0), "relinearize_every": st.integers(1, 20)}),
    st.fixed_dictionaries({"kind": st.sampled_from(["pd_cascade", "pd_cascade_dob"])}, optional={"kp_theta": st.floats(-10, 1e6)}),
)
DISTURBANCES = st.lists(
    st.one_of(
        st.builds(lambda a, w: {"kind": "sinusoid", "amplitude": a, "frequency": w}, PAIR, st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=2)),
        st.builds(lambda v: {"kind": "constant", "value": v}, PAIR),
        st.builds(lambda v, t: {"kind": "step", "value": v, "t_on": t, "t_off": t + 0.01}, PAIR, st.floats(0, 0.05)),
        st.builds(lambda v, r: {"kind": "ramp", "value": v, "rise_time": r}, PAIR, st.floats(1e-9, 1.0)),
        st.builds(lambda f, t: {"kind": "push", "force": f, "t_on": t, "duration": 0.01}, st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2), st.floats(0, 0.05)),
    ),
    max_size=3,
)


@st.composite
def valid_short_scenario(draw) -> dict:
    period = draw(st.sampled_from(PERIODS))
    periods = draw(st.integers(1, int(round(0.05 / period))))
    doc: dict[str, Any] = {
        "duration": periods * period,
        "control_period": period,
        "seed": draw(st.integers(0, 2**64 - 1)),
        "initial_state": draw(st.fixed_dictionaries({}, optional={"x": SMALL, "theta": st.floats(-1.5, 1.5), "dtheta": st.floats(-1e3, 1e3)})),
        "reference": draw(REFERENCES),
        "controller": draw(CONTROLLERS),
        "disturbances": draw(DISTURBANCES),
    }
    doc["sensor"] = draw(st.fixed_dictionaries({}, optional={"noise_std": st.fixed_dictionaries({}, optional={"theta": st.floats(0, 1e300)})}))
    doc["actuator"] = draw(st.fixed_dictionaries({}, optional={"torque_limit": st.floats(1e-6, 1e3), "latency_periods": st.integers(0, 20)}))
    doc["environment"] = draw(
        st.fixed_dictionaries(
            {},
            optional={
                "slope": st.builds(lambda a: {"angle": a}, st.floats(-0.7, 0.7)),
                "payload": st.builds(lambda m, h: {"mass": m, "height": h, "t": 0.01}, st.floats(0.01, 10), st.floats(0.01, 1)),
            },
        )
    )
    if draw(st.sampled_from(range(6))) == 3:  # the analytic plant refuses it: exit 2
        doc["environment"]["friction_change"] = {"t": 0.01, "friction": 1.0}
    return doc


@fuzz_settings(30)
@given(doc=valid_short_scenario())
def test_cli_run_on_valid_short_scenarios_is_0_or_2_never_1(workdir: Path, doc: dict, capsys) -> None:
    path = write(workdir / "run.yaml", dump(doc))
    out = workdir / "out"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    code = main(["run", str(path), "--out", str(out), "--plant", "analytic"])
    captured = capsys.readouterr()
    assert code in (EXIT_OK, EXIT_BAD_INPUT), captured.err
    if code == EXIT_OK:
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] in ("completed", "fell", "diverged")
        event(f"exit 0, {summary['status']}")
    else:
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1, captured.err
        # env.Environment names the scenario (the file's stem), not the file, for a condition the
        # plant cannot represent: the only bad input the validation cannot see (it needs the plant)
        assert str(path) in lines[0] or lines[0].startswith(f"twir: error: {path.stem}: environment.friction_change"), lines
        assert not out.exists()
        event(f"exit 2: {lines[0].split(': ')[3]}")
