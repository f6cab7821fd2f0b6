"""Names a user types: shipped scenarios by their folder (`realistic/case1`), "did you mean" for a
mistyped name, key or controller kind, `twir list` and `twir --version`."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from twir_mj.cli import main
from twir_mj.commands.list import TOPICS, entries
from twir_mj.controllers.registry import CONTROLLER_KINDS
from twir_mj.errors import EXIT_BAD_INPUT, EXIT_OK, ScenarioError
from twir_mj.resources import resolve_scenario, scenarios_dir, shipped_scenarios, shipped_sweeps
from twir_mj.scenario.schema import load_scenario


def test_every_scenario_file_that_ships_has_a_name_and_no_sweep_is_one():
    root = scenarios_dir()
    files = {p for p in root.rglob("*.yaml") if "sweeps" not in p.relative_to(root).parts}
    assert set(shipped_scenarios().values()) == files
    assert "realistic/case1" in shipped_scenarios() and "paper_case3" in shipped_scenarios()
    assert set(shipped_sweeps()) == {f"sweeps/{p.stem}" for p in (root / "sweeps").glob("*.yaml")}
    for name, path in shipped_scenarios().items():
        assert resolve_scenario(name) == path
        load_scenario(path)  # each one is a valid scenario


@pytest.mark.parametrize(
    "typed, suggested",
    [("paper_cse3", "paper_case3"), ("realistic/cas1", "realistic/case1"), ("slop", "slope"), ("realistic/case4", "realistic/case4_tracking")],
)
def test_a_mistyped_scenario_name_gets_the_closest_names(typed: str, suggested: str):
    with pytest.raises(ScenarioError) as err:
        resolve_scenario(typed)
    assert f"did you mean {suggested!r}" in str(err.value) or f"or {suggested!r}" in str(err.value)
    assert "\n" not in str(err.value)


def test_a_name_like_nothing_shipped_says_where_the_names_are():
    with pytest.raises(ScenarioError, match="`twir list` names them") as err:
        resolve_scenario("qqqqqqqq")
    assert "did you mean" not in str(err.value)


def _write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


BASE = {"duration": 1.0, "reference": {"kind": "setpoint"}}


@pytest.mark.parametrize(
    "data, key, suggestion",
    [
        ({"duraton": 1.0, "reference": {"kind": "setpoint"}}, "duraton", "duration"),  # a typo of a required key
        (BASE | {"plant": {"fricton": 1.0}}, "plant.fricton", "friction"),
        (BASE | {"sensor": {"noise_sdt": {"x": 0.1}}}, "sensor.noise_sdt", "noise_std"),
        (BASE | {"initial_state": {"thetta": 0.1}}, "initial_state.thetta", "theta"),
        (BASE | {"controller": {"kind": "lqr_dob_robust", "q_bandwdth": 3.0}}, "controller.q_bandwdth", "q_bandwidth"),
    ],
)
def test_a_mistyped_key_is_named_with_the_key_it_was_meant_to_be(tmp_path: Path, data: dict, key: str, suggestion: str):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, data))
    assert err.value.key == key
    assert err.value.expected == f"unknown key (did you mean {suggestion!r}?)"


def test_an_option_of_no_kind_lists_the_kinds_options(tmp_path: Path):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, BASE | {"controller": {"kind": "lqr", "zzzz": 1}}))
    assert (err.value.key, err.value.expected) == ("controller.zzzz", "unknown key (the options of 'lqr': gain)")


def test_a_key_close_to_nothing_is_only_unknown(tmp_path: Path):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, BASE | {"zzzz": 1}))
    assert (err.value.key, err.value.expected) == ("zzzz", "unknown key")


@pytest.mark.parametrize("kind, closest", [
    ("lqr_dbo", "lqr_dob"), ("trackng_dob", "tracking_dob"), ("hinf_relin_", "hinf_relin"), ("LQR_DOB", "lqr_dob"),
])
def test_a_mistyped_controller_kind_gets_the_closest_kind_first(tmp_path: Path, kind: str, closest: str):
    assert closest in CONTROLLER_KINDS
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, BASE | {"controller": {"kind": kind}}))
    assert err.value.key == "controller.kind"
    head = err.value.expected.split(";")[0]
    assert head == f"got {kind!r} (did you mean {closest!r}?)", err.value.expected


def test_twir_list_names_every_topic_once(capsys: pytest.CaptureFixture[str]):
    assert main(["list"]) == EXIT_OK
    out = capsys.readouterr().out.splitlines()
    for topic in TOPICS:
        assert f"{topic}:" in out
    names = [line.split()[0] for line in out if line.startswith("  ")]
    assert "realistic/case1" in names and "sweeps/monte_carlo" in names and "lqr_dob_robust" in names and "paper" in names
    for kind in CONTROLLER_KINDS:
        assert kind in names


@pytest.mark.parametrize("topic", TOPICS)
def test_every_listed_thing_has_a_description_on_one_line(topic: str, capsys: pytest.CaptureFixture[str]):
    rows = entries(topic)
    assert rows and all(text and "\n" not in text for _, text in rows)
    assert main(["list", topic]) == EXIT_OK
    assert len(capsys.readouterr().out.splitlines()) == len(rows)


def test_an_unknown_topic_is_refused_in_one_line(capsys: pytest.CaptureFixture[str]):
    with pytest.raises(SystemExit) as exit_:
        main(["list", "robts"])
    assert exit_.value.code == EXIT_BAD_INPUT
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_twir_version_prints_the_package_version(capsys: pytest.CaptureFixture[str]):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"twir_mj {version('twir_mj')}"


def test_an_argparse_error_is_a_twir_error_line_with_a_suggestion(capsys: pytest.CaptureFixture[str]):
    with pytest.raises(SystemExit) as exit_:
        main(["run", "paper_case1", "--seed", "abc", "--out", "x"])
    assert exit_.value.code == EXIT_BAD_INPUT
    assert capsys.readouterr().err == "twir: error: argument --seed: invalid int value: 'abc'\n"
    with pytest.raises(SystemExit):
        main(["list", "robts"])
    assert capsys.readouterr().err.strip().endswith("(did you mean 'robots'?)")


def test_a_duration_of_no_control_period_is_refused(tmp_path: Path):
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, BASE | {"duration": 1e-9, "controller": {"kind": "lqr"}}))
    assert (err.value.key, err.value.expected) == ("duration", "expected at least one control period (0.001 s)")
