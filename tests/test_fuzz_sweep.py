"""Property-based fuzz of `twir sweep` (hypothesis, derandomized: the same examples every run).

(a) Sweep files of the sweep schema's shape — any key of it, the scenario's dotted keys and typos
as axes, values of the wrong types, huge, tiny and non-finite numbers, duplicates, shared objects
(YAML aliases), unknown keys — run by the CLI's `main(argv)` in this process with runs of a few
milliseconds: `twir sweep` exits 0 with one result line per run and a summary.md, or 2 with one
line `twir: error: …` and nothing written; never 1 (a traceback), never another outcome.
(b) Damage to a finished sweep's results.jsonl (truncated at any byte, bytes flipped, lines
duplicated, deleted or added): a resume completes every run exactly once — the runs whose line
survived are not run again, each other run is appended once — with at most one warning line,
and a second resume appends nothing.

Figures (examples, time) are in docs/reliability.md ("Sweeps"); the file runs in well under a minute.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import event, given
from hypothesis import strategies as st

from test_fuzz import fuzz_settings
from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.controllers.registry import CONTROLLER_KINDS
from twir_mj.studies.sweep import RESULTS_FILE, context_digest, expand, load_sweep, read_results, run_sweep

ROOT = Path(__file__).resolve().parent.parent
CASE1 = str(ROOT / "scenarios" / "paper_case1.yaml")

NUMBERS = st.one_of(
    st.sampled_from([0, 1, -1, 0.1, 0.2, 1e-300, 5e-324, 1.7e308, -1e12, math.inf, -math.inf, math.nan, 2**64, 10**40]),
    st.floats(-2.0, 2.0),
    st.integers(-3, 200),
)
SCALARS = st.one_of(NUMBERS, NUMBERS, st.booleans(), st.none(), st.text(max_size=8),
                    st.sampled_from(["case3", "none", "lqr", "paper_eq45", "setpoint", "1e400", "~"]))
ANY = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                    st.dictionaries(st.text(max_size=5), inner, max_size=2)),
                   max_leaves=6)
AXIS_KEYS = st.sampled_from([
    "initial_state.theta", "initial_state.x", "plant.friction", "plant.perturbation", "plant.perturbation_scale.M",
    "plant.perturbation_scale.l", "sensor.noise_std.theta", "actuator.latency_periods", "seed", "controller.gain",
    "controller.q_bandwidth", "controller.gamma", "reference.x", "reference.kind", "plant.fricton", "plant", "x..y",
    "", "initial_state", "controller.kind", "disturbances",
])
TINY_DURATIONS = st.sampled_from([0.002, 0.003, 0.005, 0.0025, -1.0, 0.0, "0.01", True, None, math.nan, 1e9])
"""Only durations that run in milliseconds or are refused: a valid long one would only be slow."""


PLAUSIBLE = {
    "initial_state.theta": st.floats(-0.6, 0.6), "initial_state.x": st.floats(-1.0, 1.0),
    "plant.friction": st.floats(0.05, 2.0), "plant.perturbation": st.sampled_from(["none", "case3", "case4"]),
    "plant.perturbation_scale.M": st.floats(0.0, 12.0), "plant.perturbation_scale.l": st.floats(0.0, 3.0),
    "sensor.noise_std.theta": st.floats(0.0, 0.01), "actuator.latency_periods": st.integers(0, 3),
    "seed": st.integers(0, 5), "controller.q_bandwidth": st.floats(0.1, 100.0), "reference.x": st.floats(-1.0, 1.0),
    "plant.fricton": st.floats(0.5, 1.0), "duration": st.sampled_from([0.002, 0.003, 0.003, 0.0025]),
}
"""Keys and values a real sweep would use (some still invalid: a typo, a scale beyond 10, a
perturbation that does not exist, an option of one kind only, a period that does not divide)."""


@st.composite
def quiet_docs(draw: st.DrawFn) -> dict[str, Any]:
    """A sweep file a user could write: plausible keys and values, now and then one that is not."""
    keys = st.sampled_from(list(PLAUSIBLE))
    doc: dict[str, Any] = {"base": draw(st.sampled_from(["paper_case1", CASE1, "paper_case3"])),
                           "set": {"duration": draw(PLAUSIBLE["duration"])}}
    if draw(st.booleans()):
        doc["controllers"] = draw(st.lists(st.sampled_from(list(CONTROLLER_KINDS)), min_size=1, max_size=2, unique=True))
    grid = {}
    for key in draw(st.lists(keys, max_size=2, unique=True)):
        grid[key] = draw(st.lists(st.one_of(*[PLAUSIBLE[key]] * 15, SCALARS), min_size=1, max_size=3,
                                  unique_by=lambda v: (type(v) is bool, v if v == v else "nan")))
    doc["grid"] = grid
    if draw(st.integers(0, 3)) == 0:
        key = draw(st.sampled_from([k for k, v in PLAUSIBLE.items() if "floats" in repr(v)]))
        lo = draw(PLAUSIBLE[key])
        hi = lo + draw(st.sampled_from([0.1, 0.5, 1.0, 0.0]))
        doc["random"] = {"n": draw(st.integers(1, 3)), "seed": draw(st.integers(0, 3)),
                         "method": draw(st.sampled_from(["uniform", "latin_hypercube"])), "ranges": {key: [lo, hi]}}
    return doc


@st.composite
def wild_docs(draw: st.DrawFn) -> dict[str, Any]:
    """A sweep file's data: the schema's keys with plausible or wrong values of any type."""
    doc: dict[str, Any] = {}
    doc["base"] = draw(st.sampled_from(["paper_case1", CASE1, CASE1, "nope", "../missing.yaml", 3, None, ["a"]]))
    if draw(st.booleans()):
        doc["description"] = draw(st.one_of(st.text(max_size=20), st.text(max_size=20), ANY))
    settings_ = {"duration": draw(TINY_DURATIONS)} if draw(st.integers(0, 7)) else {}
    settings_ |= {k: v for k, v in draw(st.dictionaries(AXIS_KEYS, ANY, max_size=2)).items() if k != "duration"}
    doc["set"] = settings_ if draw(st.integers(0, 9)) else draw(ANY)
    if draw(st.booleans()):
        kinds = st.sampled_from(list(CONTROLLER_KINDS) + ["pid", ""])
        doc["controllers"] = draw(st.one_of(st.lists(kinds, max_size=2), ANY) if draw(st.integers(0, 5)) else ANY)
    if draw(st.integers(0, 3)):
        values = st.lists(st.one_of(NUMBERS, SCALARS), min_size=0, max_size=3)
        grid = draw(st.dictionaries(AXIS_KEYS, values, max_size=2))
        doc["grid"] = grid if draw(st.integers(0, 9)) else draw(ANY)
    if draw(st.integers(0, 3)) == 0:
        lo = draw(NUMBERS)
        rng = draw(st.one_of(st.tuples(NUMBERS, NUMBERS).map(list), st.just([lo, lo]), ANY))
        doc["random"] = {"n": draw(st.one_of(st.integers(0, 3), ANY)), "seed": draw(st.one_of(st.integers(0, 5), ANY)),
                         "method": draw(st.sampled_from(["uniform", "latin_hypercube", "sobol"])),
                         "ranges": draw(st.dictionaries(AXIS_KEYS, st.just(rng), max_size=2))}
    if draw(st.integers(0, 9)) == 0:
        doc[draw(st.sampled_from(["grdi", "sets", "controller"]))] = draw(ANY)
    if draw(st.integers(0, 5)) == 0:  # one object shared by two entries: YAML writes an anchor and an alias
        shared = draw(ANY)
        doc["set"] = {"initial_state": shared} if draw(st.booleans()) else doc.get("set", {})
        doc["description"] = shared
    return doc


@pytest.fixture(scope="module")
def workdir():
    with tempfile.TemporaryDirectory(prefix="twir-fuzz-sweep-") as d:
        yield Path(d)


@fuzz_settings(80)
@given(doc=st.one_of(quiet_docs(), quiet_docs(), wild_docs()))
def test_twir_sweep_on_generated_sweep_files_is_0_or_2_never_1(workdir: Path, doc: dict[str, Any], capsys) -> None:
    path = workdir / "sweep.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
    out = workdir / "out"
    shutil.rmtree(out, ignore_errors=True)
    capsys.readouterr()
    rc = main(["sweep", str(path), "--out", str(out), "--plant", "analytic", "--workers", "1", "--quiet"])
    captured = capsys.readouterr()
    assert rc in (EXIT_OK, EXIT_BAD_INPUT), captured.err
    if rc == EXIT_BAD_INPUT:
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("twir: error: "), captured.err
        assert not out.exists(), "exit 2 wrote something"
        key = lines[0].removeprefix("twir: error: ").split(": ")[1] if ": " in lines[0] else "?"
        event(f"exit 2 at {key.split('.')[0]}")
        return
    rows = [json.loads(line) for line in (out / RESULTS_FILE).read_text(encoding="utf-8").splitlines()]
    assert len({r["id"] for r in rows}) == len(rows) and rows
    assert (out / "summary.md").is_file() and captured.err == ""
    event(f"exit 0: {len(rows)} runs, " + ", ".join(sorted({r['status'] for r in rows})))


# (b) damage to results.jsonl ------------------------------------------------------------------
@pytest.fixture(scope="module")
def finished(workdir: Path) -> tuple[Path, bytes, list]:
    """A finished 6-run sweep: (its file, its results.jsonl, its runs)."""
    path = workdir / "small.yaml"
    path.write_text(yaml.safe_dump({"base": CASE1, "set": {"duration": 0.005}, "controllers": ["lqr_dob", "lqr"],
                                    "grid": {"initial_state.theta": [0.1, 0.2, 0.3]},
                                    "description": "θ π — a sweep whose lines hold multi-byte characters"},
                                   allow_unicode=True), encoding="utf-8")
    run_sweep(path, workdir / "template", plant="analytic")
    data = (workdir / "template" / RESULTS_FILE).read_bytes()
    spec, base, _ = load_sweep(path)
    return path, data, expand(spec, context_digest(base, spec, "analytic"))


DAMAGE = st.one_of(
    st.tuples(st.just("truncate"), st.integers(0, 10**6)),
    st.tuples(st.just("flip"), st.integers(0, 10**6), st.integers(1, 255)),
    st.tuples(st.just("duplicate"), st.integers(0, 10)),
    st.tuples(st.just("delete"), st.integers(0, 10)),
    st.tuples(st.just("insert"), st.integers(0, 10), st.binary(max_size=40)),
)


def damaged(data: bytes, ops: list[tuple]) -> bytes:
    for op in ops:
        if op[0] == "truncate":
            data = data[: op[1] % (len(data) + 1)]
        elif op[0] == "flip" and data:
            i = op[1] % len(data)
            data = data[:i] + bytes([data[i] ^ op[2]]) + data[i + 1:]
        else:
            lines = data.split(b"\n")
            i = op[1] % len(lines)
            if op[0] == "duplicate":
                lines.insert(i, lines[i])
            elif op[0] == "delete":
                del lines[i]
            else:
                lines.insert(i, op[2])
            data = b"\n".join(lines)
    return data


def valid_lines(data: bytes, runs: list) -> dict[str, int]:
    """How many lines of `data` are a valid result of each run (as the sweep's reader judges a line)."""
    from twir_mj.studies.sweep.results import _parse_results

    by_id = {r.id: r for r in runs}
    counts: dict[str, int] = {}
    for line in data.split(b"\n"):
        for rid in _parse_results(line + b"\n", by_id)[0]:
            counts[rid] = counts.get(rid, 0) + 1
    return counts


@fuzz_settings(120)
@given(ops=st.lists(DAMAGE, min_size=1, max_size=4))
def test_a_resume_after_any_damage_to_results_completes_every_run_exactly_once(
        workdir: Path, finished: tuple[Path, bytes, list], ops: list[tuple]) -> None:
    path, data, runs = finished
    ids = [r.id for r in runs]
    out = workdir / "resume"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir()
    (out / RESULTS_FILE).write_bytes(damaged(data, ops))
    kept = set(read_results(out, runs))  # what survived, as the resume will read it
    warnings: list[str] = []
    run_sweep(path, out, plant="analytic", warn=warnings.append)
    assert len(warnings) <= 1 and all("\n" not in w for w in warnings)
    done = read_results(out, runs)
    assert sorted(done) == sorted(ids), "a run is missing after the resume"
    before = valid_lines(damaged(data, ops), runs)
    gained = {i: n - before.get(i, 0) for i, n in valid_lines((out / RESULTS_FILE).read_bytes(), runs).items()}
    assert gained == {i: int(i not in kept) for i in ids}, "a run was run again, or not once"
    event(f"{len(set(ids) - kept)} of {len(ids)} runs run again, {len(warnings)} warning")
    size = len((out / RESULTS_FILE).read_bytes())
    run_sweep(path, out, plant="analytic", warn=warnings.append)
    assert len((out / RESULTS_FILE).read_bytes()) == size, "a second resume ran something"
