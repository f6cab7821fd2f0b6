"""Scenario input: any file gives a Scenario or one short ScenarioError line naming the file, the
key and what was expected — never a crash, a hang or unbounded memory (docs/reliability.md).

One test per case of the audit: alias bombs and other bounds of the YAML reader, files that are
not text or not files, strict types, duplicate keys, durations and states the program cannot
hold, event times, the gain's shape, designs that cannot be solved, seeds."""

from __future__ import annotations

import os
import resource
import sys
import time
from pathlib import Path

import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, main
from twir_mj.errors import ScenarioError
from twir_mj.scenario.schema import MAX_PERIODS, load_scenario, parse_scenario
from twir_mj.scenario.yaml_input import LOADERS, MAX_BYTES, MAX_DEPTH, MAX_NODES, parse_yaml

ROOT = Path(__file__).resolve().parent.parent
BASE = {
    "duration": 0.5,
    "reference": {"kind": "setpoint", "x": 1.5},
    "controller": {"kind": "lqr_dob", "gain": "paper_eq45"},
    "initial_state": {"theta": 0.3},
    "disturbances": [{"kind": "sinusoid", "amplitude": [0.3, 0.4], "frequency": [1.0, 2.0]}],
}
BASE_YAML = """\
duration: 0.5
reference: {kind: setpoint, x: 1.5}
controller:
  kind: lqr_dob
  gain: paper_eq45
initial_state: {theta: 0.3}
disturbances:
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
"""  # BASE as a file: 10 lines, so a line appended is line 11


def write(tmp_path: Path, data, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def refused(path: Path) -> ScenarioError:
    """load_scenario's error for `path`, checked for the contract: one short line naming the file."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    text = str(err)
    assert len(text.splitlines()) == 1 and len(text) < 300, text
    assert text.startswith(f"{path}: "), text
    return err


def with_(**changes) -> dict:
    return BASE | changes


# 1. Bounded input -------------------------------------------------------------------------------
def _alias_bomb(levels: int = 9, width: int = 9) -> str:
    lines = ["  a0: &a0 [" + ", ".join(['"lol"'] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"  a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines)


def test_an_alias_bomb_as_a_value_is_refused_quickly_and_in_little_memory(tmp_path: Path) -> None:
    """9⁹ ≈ 387 million strings once expanded, from a file of under 1 KB (the audit's 667 bytes)."""
    path = write(tmp_path, BASE_YAML + "description:\n" + _alias_bomb())
    assert path.stat().st_size < 1000
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    err = refused(path)
    assert time.perf_counter() - start < 1.0
    grown_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before  # KiB on Linux
    assert grown_kib < 50_000 or sys.platform == "darwin"
    assert err.key.startswith("description") and f"at most {MAX_NODES} values" in err.expected


def test_aliases_within_bounds_are_fine(tmp_path: Path) -> None:
    text = BASE_YAML.replace("amplitude: [0.3, 0.4]", "amplitude: &p [0.3, 0.4]").replace("[1.0, 2.0]", "*p")
    assert load_scenario(write(tmp_path, text)).disturbances[0].frequency == (0.3, 0.4)


def test_a_recursive_alias_is_refused(tmp_path: Path) -> None:
    err = refused(write(tmp_path, BASE_YAML + "description: &d [1, *d]\n"))
    assert err.key == "description.1" and "alias inside its own anchor" in err.expected


@pytest.mark.parametrize(
    "text",
    ["a: " + "[" * 100_000, "a: " + "{b: " * (MAX_DEPTH + 5) + "1" + "}" * (MAX_DEPTH + 5), "- " * 5000 + "1\n"],
    ids=["flow-lists", "flow-mappings", "block-lists"],
)
def test_pathological_nesting_is_refused_before_the_composer_recurses(tmp_path: Path, text: str) -> None:
    err = refused(write(tmp_path, text))
    assert err.key.startswith("line ") and f"at most {MAX_DEPTH} levels" in err.expected


def test_nesting_by_aliases_is_bounded_too(tmp_path: Path) -> None:
    chain = "\n".join(["a0: &a0 [1]"] + [f"a{i}: &a{i} [*a{i - 1}]" for i in range(1, MAX_DEPTH + 3)])
    err = refused(write(tmp_path, chain + "\n"))
    assert "levels of nesting, aliases expanded" in err.expected


def test_a_file_over_the_size_bound_is_refused_without_reading_it_all(tmp_path: Path) -> None:
    err = refused(write(tmp_path, BASE_YAML + "#" * (MAX_BYTES + 1)))
    assert err.key == "(file)" and "at most 256 KiB" in err.expected


def test_too_many_values_and_too_long_a_value(tmp_path: Path) -> None:
    assert "values" in refused(write(tmp_path, "a: [" + "1," * (MAX_NODES + 10) + "1]\n")).expected
    long = refused(write(tmp_path, BASE_YAML + "description: " + "x" * 20_000 + "\n"))
    assert long.key == "line 11"
    assert "characters" in long.expected


def test_error_lines_stay_short_whatever_the_value(tmp_path: Path) -> None:
    """A long or multi-line value, or key, is cut in the message (never the whole repr)."""
    cases = [
        BASE_YAML + 'description: ["' + "y" * 5000 + '"]\n',
        BASE_YAML + '"' + "k" * 900 + '": 1\n',
        BASE_YAML + '"two\\nlines\\u2028here": 1\n',
        BASE_YAML.replace("kind: setpoint", 'kind: "' + "z" * 5000 + '"'),
    ]
    for i, text in enumerate(cases):
        err = refused(write(tmp_path, text, f"c{i}.yaml"))
        assert len(err.key) <= 80 and len(err.expected) <= 160


def test_parse_scenario_keeps_python_data_errors_short_too() -> None:
    huge_int = 10**5000
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(seed=huge_int), "f.yaml")
    assert "an integer of" in str(info.value) and len(str(info.value)) < 200
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(description=["x" * 10**6] * 10**4), "f.yaml")
    assert len(str(info.value)) < 200


# 2. Files that are not text, or not files -------------------------------------------------------
@pytest.mark.parametrize(
    "data, key, expected",
    [
        (b"\xff\xfe\x00d\x00u\x00r", "line 1", "expected UTF-8 text (byte 0xff at offset 0"),
        (b"duration: 1.0\n\x00\x01\x02", "(file)", "character 0x00"),
        (bytes(range(256)), "line 2", "expected UTF-8 text (byte 0x80 at offset 128 is not)"),
        ("duration: [1, 2", "line 2", "expected valid YAML"),
        (BASE_YAML + "\n---\nduration: 1.0\n", "line", "another document"),
        ("", "(top level)", "expected a mapping"),
    ],
    ids=["utf16", "nul", "binary", "unclosed", "two-documents", "empty"],
)
def test_bytes_that_are_not_a_yaml_scenario(tmp_path: Path, data, key: str, expected: str) -> None:
    err = refused(write(tmp_path, data))
    assert err.key.startswith(key) and expected in err.expected


def test_a_utf8_bom_is_fine(tmp_path: Path) -> None:
    assert load_scenario(write(tmp_path, "\ufeff".encode() + BASE_YAML.encode())).duration == 0.5


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path: Path) -> None:
    fifo = tmp_path / "s.yaml"
    os.mkfifo(fifo)
    start = time.perf_counter()
    err = refused(fifo)
    assert time.perf_counter() - start < 1.0
    assert err.expected == "expected a regular file (got a FIFO)"


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null"])
def test_a_device_is_refused(special: str) -> None:
    if not Path(special).exists():
        pytest.skip(f"no {special}")
    assert refused(Path(special)).expected == "expected a regular file (got a character device)"


def test_a_directory_and_a_missing_file(tmp_path: Path) -> None:
    assert refused(tmp_path).expected == "expected a regular file (got a directory)"
    assert refused(tmp_path / "nope.yaml").expected == "expected a readable file (No such file or directory)"


def test_the_cli_says_one_line_and_exits_2_for_a_fifo(tmp_path: Path, capsys) -> None:
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    fifo = tmp_path / "s.yaml"
    os.mkfifo(fifo)
    assert main(["run", str(fifo), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err == f"twir: error: {fifo}: (file): expected a regular file (got a FIFO)"
    assert not (tmp_path / "o").exists()


# 2. Strict types, duplicate keys ----------------------------------------------------------------
@pytest.mark.parametrize(
    "changes, key, expected",
    [
        ({"duration": True}, "duration", "valid number (got True)"),
        ({"duration": "1.0"}, "duration", "valid number (got '1.0')"),
        ({"seed": "7"}, "seed", "valid integer (got '7')"),
        ({"seed": 7.0}, "seed", "valid integer (got 7.0)"),
        ({"seed": True}, "seed", "valid integer (got True)"),
        ({"description": 5}, "description", "valid string (got 5)"),
        ({"plant": {"perturbation": False}}, "plant.perturbation", "valid string"),
        ({"actuator": {"latency_periods": True}}, "actuator.latency_periods", "valid integer"),
        ({"initial_state": {"theta": "0.3"}}, "initial_state.theta", "valid number"),
        ({"disturbances": [{"kind": "constant", "value": ["1", 2]}]}, "disturbances.0.constant.value.0", "valid number"),
    ],
    ids=lambda v: str(v)[:30] if not isinstance(v, dict) else None,
)
def test_types_are_strict(changes: dict, key: str, expected: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(**changes), "f.yaml")
    assert info.value.key == key and expected in info.value.expected, str(info.value)


def test_an_int_is_still_a_number_and_a_list_still_a_pair() -> None:
    sc = parse_scenario(with_(duration=1, disturbances=[{"kind": "constant", "value": [1, 0]}]))
    assert sc.duration == 1.0 and isinstance(sc.duration, float) and sc.disturbances[0].value == (1.0, 0.0)


def test_a_set_is_not_a_pair(tmp_path: Path) -> None:
    text = BASE_YAML.replace("amplitude: [0.3, 0.4]", "amplitude: !!set {0.3, 0.4}")
    err = refused(write(tmp_path, text))
    assert err.key == "disturbances.0.sinusoid.amplitude" and err.expected.startswith("Input should be a list")


@pytest.mark.parametrize(
    "text, key, lines",
    [
        (BASE_YAML + "duration: 2.0\n", "duration", "on lines 1 and 11"),
        (BASE_YAML.replace("kind: lqr_dob", "kind: lqr_dob\n  kind: lqr"), "controller.kind", "on lines 4 and 5"),
        (BASE_YAML + "controller: {kind: lqr, kind: lqr}\n", "controller", "on lines 3 and 11"),
        ("a: {x: 1, x: 2}\n", "a.x", "twice on line 1"),
        ("1: a\n0x1: b\n", "0x1", "on lines 1 and 2"),  # the same key, written twice
    ],
    ids=["top", "nested", "first-wins-the-report", "flow", "same-value"],
)
def test_duplicate_keys_are_errors_naming_the_key_and_its_lines(tmp_path: Path, text: str, key: str, lines: str) -> None:
    err = refused(write(tmp_path, text))
    assert err.key == key and err.expected == f"expected each key once (given {lines})"


def test_a_merge_key_is_not_a_duplicate(tmp_path: Path) -> None:
    text = BASE_YAML.replace("reference: {kind: setpoint, x: 1.5}", "reference: {<<: {kind: setpoint, x: 1.5}, x: 2.0}")
    assert load_scenario(write(tmp_path, text)).reference.x == 2.0


@pytest.mark.parametrize(
    "value, message",
    [("2001-02-30", "day is out of range"), ("9" * 5000, "4300 digits"), ("!!float abc", "cannot build"), ("!!python/name:os.system", "constructor")],
    ids=["date", "int-digits", "float-tag", "python-tag"],
)
def test_values_the_yaml_constructor_cannot_build_name_their_line(tmp_path: Path, value: str, message: str) -> None:
    err = refused(write(tmp_path, BASE_YAML + f"seed: {value}\n"))
    assert err.key == "line 11" and message in err.expected


# 2. Numbers the program cannot hold, events, gains, designs, seeds ------------------------------
BAD_VALUES = [
    ({"duration": 1.0e400}, "duration", "finite number"),
    ({"duration": 3601.0}, "duration", "less than or equal to 3600"),
    ({"duration": 1001.0}, "duration", f"at most {MAX_PERIODS} control periods (got 1.001e+06"),
    ({"duration": 1.0, "control_period": 1e-300}, "control_period", "greater than or equal to 0.000001"),
    ({"duration": 1.0, "control_period": 0.0}, "control_period", "greater than or equal to 0.000001 (got 0.0)"),
    ({"initial_state": {"theta": 1.6}}, "initial_state.theta", "less than 1.57"),
    ({"initial_state": {"theta": -2.0}}, "initial_state.theta", "greater than -1.57"),
    ({"initial_state": {"x": 1e300}}, "initial_state.x", "less than or equal to 1000000"),
    ({"initial_state": {"dpsi": -1e4}}, "initial_state.dpsi", "greater than or equal to -1000"),
    ({"initial_state": {"dx": float("nan")}}, "initial_state.dx", "finite"),
    ({"seed": -1}, "seed", "greater than or equal to 0"),
    ({"seed": 2**64}, "seed", "less than 18446744073709551616"),
    ({"actuator": {"latency_periods": 10**9}}, "actuator.latency_periods", "less than or equal to 100000"),
    ({"disturbances": [{"kind": "sinusoid", "amplitude": [1, 1], "frequency": [1e300, 1]}]}, "disturbances.0.sinusoid.frequency.0", "1000000"),
    ({"disturbances": [{"kind": "step", "value": [1, 1], "t_on": 5.0, "t_off": 2.0}]}, "disturbances.0.step.t_off", "after t_on = 5 s"),
    ({"disturbances": [{"kind": "ramp", "value": [1, 1], "t_on": 1.0, "t_off": 1.0}]}, "disturbances.0.ramp.t_off", "after t_on"),
    ({"disturbances": [{"kind": "step", "value": [1, 1], "t_on": float("inf")}]}, "disturbances.0.step.t_on", "finite"),
    ({"disturbances": [{"kind": "push", "force": [1, 1], "t_on": float("nan")}]}, "disturbances.0.push.t_on", "finite"),
    ({"disturbances": [{"kind": "constant", "value": [0, 0]}] * 101}, "disturbances", "at most 100 items"),
    ({"reference": {"kind": "figure_eight", "period": 1e-300}}, "reference.figure_eight.period", "greater than or equal to 0.000001"),
    ({"reference": {"kind": "speed_profile", "max_accel": 5e-324}}, "reference.speed_profile.max_accel", "greater than or equal"),
    ({"controller": {"kind": "hinf_relin", "gamma": 1e200}}, "controller.gamma", "less than or equal to 1000000"),
]


@pytest.mark.parametrize("changes, key, expected", BAD_VALUES, ids=[b[1] for b in BAD_VALUES])
def test_values_beyond_what_the_program_can_hold(changes: dict, key: str, expected: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(**changes), "f.yaml")
    assert info.value.key == key and expected in info.value.expected, str(info.value)


def test_the_largest_values_allowed_validate() -> None:
    sc = parse_scenario(
        with_(
            duration=1000.0,
            seed=2**64 - 1,
            initial_state={"x": 1e6, "theta": 1.57, "psi": -1e6, "dx": 1e3, "dtheta": -1e3, "dpsi": 1e3},
        )
    )
    assert sc.steps == MAX_PERIODS


GAINS = [
    ({"K": [[1, 2, 3]]}, "controller.gain.K.0", "too few values: expected an item at index 3"),
    ({"K": [[0] * 6]}, "controller.gain.K", "too few values: expected an item at index 1"),
    ({"K": "paper_eq45"}, "controller.gain.K", "Input should be a list"),
    ({"lqr": {"Q": [1] * 6}}, "controller.gain.lqr.R", "Field required"),
    ({"lqr": [1, 2]}, "controller.gain.lqr", "valid dictionary"),
    ({"lqr": {"Q": [1] * 6, "R": [1, 1]}, "K": 1}, "controller.gain.K", "unknown key"),
    ("paper_eq46", "controller.gain", "Input should be 'paper_eq45' (got 'paper_eq46')"),
    ([1, 2], "controller.gain", "expected paper_eq45, {lqr: {Q: [6 numbers], R: [2 numbers]}} or {K: [[6 numbers], [6 numbers]]} (got [1, 2])"),
    ({"Q": [1] * 6}, "controller.gain", "expected paper_eq45, {lqr:"),
]


@pytest.mark.parametrize("gain, key, expected", GAINS, ids=[str(g[0])[:20] for g in GAINS])
def test_a_wrong_shaped_gain_names_what_its_form_expects(gain, key: str, expected: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(controller={"kind": "tracking_dob", "gain": gain}), "f.yaml")
    assert info.value.key == key and expected in info.value.expected, str(info.value)


@pytest.mark.parametrize(
    "weights, key, expected",
    [
        ({"Q": [0] * 6, "R": [1, 1]}, "controller.gain.lqr", "LQR design stabilises the upright robot ((A, Q^½) not detectable"),
        ({"Q": [1, 0, 0, 0, 0, 0], "R": [1, 1]}, "controller.gain.lqr", "not detectable: Q puts no weight on the mode at λ = 0 (ψ)"),
        ({"Q": [1, 1, 1, 1, 1, -1], "R": [1, 1]}, "controller.gain.lqr.Q.5", "greater than or equal to 0"),
        ({"Q": [1] * 6, "R": [0, 1]}, "controller.gain.lqr.R.0", "greater than 0"),
        ({"Q": [1] * 6, "R": [-1, 1]}, "controller.gain.lqr.R.0", "greater than 0"),
    ],
    ids=["Q=0", "Q-only-x", "Q-indefinite", "R-singular", "R-indefinite"],
)
def test_lqr_weights_must_make_the_design_solvable(weights: dict, key: str, expected: str) -> None:
    """The refusal is by the design's properties (control.check_design), not by whether this
    machine's LAPACK raises (tests/test_design_check.py)."""
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(controller={"kind": "lqr", "gain": {"lqr": weights}}), "f.yaml")
    assert info.value.key == key and expected in info.value.expected, str(info.value)


def test_solvable_lqr_weights_validate_and_build() -> None:
    from twir_mj.scenario.schema import build_controller

    sc = parse_scenario(with_(controller={"kind": "lqr", "gain": {"lqr": {"Q": [4, 3, 20, 3.5, 0.001, 0.9], "R": [1, 1]}}}))
    assert build_controller(sc.controller, sc.control_period) is not None


@pytest.mark.parametrize(
    "options, key, expected",
    [
        ({"Q": [0] * 6, "R": [1, 1], "gamma": 1.001}, "controller", "H∞ design stabilises the upright robot ((A, Q^½) not detectable"),
        ({"R": [4, 1], "gamma": 1.5}, "controller.gamma", "expected gamma² > max(R) = 4"),
        ({"R": [0, 1]}, "controller.R.0", "greater than 0"),
        ({"Q": [-1, 1, 1, 1, 1, 1]}, "controller.Q.0", "greater than or equal to 0"),
    ],
    ids=["unsolvable", "gamma", "R-singular", "Q-indefinite"],
)
def test_hinf_relin_weights_must_make_its_first_gain_solvable(options: dict, key: str, expected: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(with_(controller={"kind": "hinf_relin", **options}), "f.yaml")
    assert info.value.key == key and expected in info.value.expected, str(info.value)


def test_the_cli_turns_an_unsolvable_design_into_exit_2(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, with_(controller={"kind": "lqr_dob", "gain": {"lqr": {"Q": [0] * 6, "R": [1, 1]}}}))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--plant", "analytic"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"twir: error: {path}: controller.gain.lqr: expected Q, R for which the LQR design stabilises")
    assert "(A, Q^½) not detectable" in err
    assert len(err.splitlines()) == 1 and not (tmp_path / "o").exists()


def test_every_shipped_scenario_still_loads() -> None:
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        assert load_scenario(path).name == path.stem


# The pure-Python parser (PyYAML without libyaml) keeps the same bounds ------------------------
PARSER_CASES = {
    "valid": BASE_YAML,
    "bomb": BASE_YAML + "description:\n" + _alias_bomb(),
    "recursive": BASE_YAML + "description: &d [1, *d]\n",
    "flow-nesting": "a: " + "[" * 5000,
    "block-nesting": "- " * 5000 + "1\n",
    "alias-nesting": "\n".join(["a0: &a0 [1]"] + [f"a{i}: &a{i} [*a{i - 1}]" for i in range(1, MAX_DEPTH + 3)]),
    "duplicate": BASE_YAML + "duration: 2.0\n",
    "date": BASE_YAML + "seed: 2001-02-30\n",
    "digits": BASE_YAML + "seed: " + "9" * 5000 + "\n",
    "values": "a: [" + "1," * (MAX_NODES + 10) + "1]\n",
    "merge": BASE_YAML.replace("reference: {kind: setpoint, x: 1.5}", "reference: {<<: {kind: setpoint, x: 1.5}, x: 2.0}"),
}


def _outcome(text: str, parser: str) -> str:
    try:
        data = parse_yaml(text, "f.yaml", parser=parser)
        return repr(parse_scenario(data, "f.yaml"))
    except ScenarioError as exc:
        assert len(str(exc).splitlines()) == 1 and len(str(exc)) < 300
        return str(exc)


@pytest.mark.parametrize("parser", sorted(LOADERS))
@pytest.mark.parametrize("case", sorted(PARSER_CASES))
def test_each_parser_gives_the_same_outcome(case: str, parser: str) -> None:
    start = time.perf_counter()
    got = _outcome(PARSER_CASES[case], parser)
    assert time.perf_counter() - start < 5.0
    assert got == _outcome(PARSER_CASES[case], "python")  # the reference: always available
    assert got.startswith("Scenario(") == (case in ("valid", "merge"))


def test_exponent_floats_without_a_dot_are_numbers(tmp_path: Path) -> None:
    """YAML 1.2 floats: `1e-3` is a number, as a user means it (PyYAML's YAML 1.1 rule: a string)."""
    path = tmp_path / "e.yaml"
    path.write_text("duration: 2e-2\ncontrol_period: 1e-3\nreference: {kind: setpoint}\ncontroller: {kind: lqr}\n"
                    "sensor: {noise_std: {theta: 1E-4}}\n")
    sc = load_scenario(path)
    assert (sc.duration, sc.control_period, sc.sensor.noise_std.theta) == (0.02, 0.001, 1e-4)
    path.write_text("duration: '2e-2'\nreference: {kind: setpoint}\ncontroller: {kind: lqr}\n")
    with pytest.raises(ScenarioError, match="duration"):  # quoted, it stays a string: strict types refuse it
        load_scenario(path)
