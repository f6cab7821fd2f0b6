"""`--set KEY=VALUE` and `--duration S` (twir_mj.scenario.overrides): the file's keys changed without a copy of
the file, validated like the file, with errors that name the override that caused them."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from twir_mj.errors import ScenarioError
from twir_mj.scenario.overrides import MAX_OVERRIDES, apply, load_with_overrides, parse_override, set_key
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import load_scenario, parse_scenario

CASE3 = resolve_scenario("paper_case3")


def test_no_override_is_the_file_itself():
    assert load_with_overrides(CASE3) == load_scenario(CASE3)


def test_overrides_equal_the_same_keys_written_in_a_copy_of_the_file(tmp_path: Path):
    data = yaml.safe_load(CASE3.read_text(encoding="utf-8"))
    data.setdefault("plant", {})["friction"] = 1.0
    data["controller"] = {"kind": "lqr_dob_robust"}
    data["duration"] = 2.0
    copy = tmp_path / "paper_case3.yaml"
    copy.write_text(yaml.safe_dump(data), encoding="utf-8")
    got = load_with_overrides(CASE3, ["plant.friction=1.0", "controller={kind: lqr_dob_robust}"], duration=2)
    assert got == load_scenario(copy)


def test_a_later_override_of_the_same_key_wins():
    s = load_with_overrides(CASE3, ["plant.friction=2", "plant.friction=3"])
    assert s.plant.friction == 3.0


def test_values_are_yaml():
    key, value, label = parse_override("initial_state={theta: 0.1, x: -2}")
    assert (key, value, label) == ("initial_state", {"theta": 0.1, "x": -2}, "--set initial_state={theta: 0.1, x: -2}")
    assert parse_override("a.b=[1, 2.5]")[1] == [1, 2.5]
    assert parse_override("a=null")[1] is None
    assert parse_override("a=x=y")[1] == "x=y"  # the first = splits


@pytest.mark.parametrize(
    "sets, duration, source, key, expected",
    [
        (["plant.fricton=1"], None, "--set plant.fricton=1", "plant.fricton", "unknown key (did you mean 'friction'?)"),
        (["duration=abc"], None, "--set duration=abc", "duration", "Input should be a valid number (got 'abc')"),
        ([], 0.0015, "--duration 0.0015", "duration", "expected a whole number of control periods"),
        (["=3"], None, "--set =3", "(value)", "expected KEY=VALUE, e.g. plant.friction=1.0"),
        (["friction"], None, "--set friction", "(value)", "expected KEY=VALUE, e.g. plant.friction=1.0"),
        (["a..b=1"], None, "--set a..b=1", "a..b", "expected a dotted key such as controller.gain (no empty part)"),
        (["duration=2", "duration.x=1"], None, "--set duration.x=1", "duration.x", "expected duration to be a mapping (it holds int)"),
    ],
)
def test_an_override_error_names_the_override(sets, duration, source, key, expected):
    with pytest.raises(ScenarioError) as err:
        load_with_overrides(CASE3, sets, duration=duration)
    assert (err.value.source, err.value.key, err.value.expected) == (source, key, expected)


def test_an_error_the_file_holds_still_names_the_file(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration: 1\nreference: {kind: setpoint}\nsensor: {noise_sdt: {}}\n", encoding="utf-8")
    with pytest.raises(ScenarioError) as err:
        load_with_overrides(bad, ["plant.friction=1"])
    assert err.value.source == str(bad) and err.value.key == "sensor.noise_sdt"


def test_an_override_can_mend_what_the_file_lacks(tmp_path: Path):
    partial = tmp_path / "partial.yaml"
    partial.write_text("reference: {kind: setpoint}\ncontroller: {kind: lqr}\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="duration: Field required"):
        load_with_overrides(partial)
    assert load_with_overrides(partial, duration=0.5).duration == 0.5


def test_overrides_are_bounded_in_number():
    with pytest.raises(ScenarioError, match=f"at most {MAX_OVERRIDES} overrides"):
        load_with_overrides(CASE3, [f"seed={i}" for i in range(MAX_OVERRIDES + 1)])


def test_a_value_is_bounded_like_a_file():
    bomb = "[" * 100 + "]" * 100
    with pytest.raises(ScenarioError, match="levels"):
        parse_override(f"description={bomb}")


def test_apply_leaves_the_data_it_was_given_unchanged():
    data = {"plant": {"friction": 1.0}, "duration": 1.0}
    out = apply(data, [parse_override("plant.friction=2")])
    assert data == {"plant": {"friction": 1.0}, "duration": 1.0} and out["plant"]["friction"] == 2


def test_set_key_makes_the_mappings_on_the_way():
    data: dict = {}
    set_key(data, "a.b.c", 1, "--set a.b.c=1")
    assert data == {"a": {"b": {"c": 1}}}
    assert parse_scenario(apply({"duration": 1.0, "reference": {"kind": "setpoint"}, "controller": {"kind": "lqr"}}, [parse_override("actuator.torque_limit=0.5")])).actuator.torque_limit == 0.5


def test_seed_is_an_override_with_its_own_name():
    assert load_with_overrides(CASE3, seed=7).seed == 7
    assert load_with_overrides(CASE3, ["seed=3"], seed=7).seed == 7  # the flag after the --set texts
    with pytest.raises(ScenarioError) as err:
        load_with_overrides(CASE3, seed=-1)
    assert (err.value.source, err.value.key) == ("--seed -1", "seed")


def test_a_path_given_with_set_is_from_the_working_directory_and_kept_absolute(tmp_path: Path, monkeypatch):
    """Paths on the command line are relative to the working directory; the scenario keeps them
    absolute, so its scenario.yaml in a run folder names the same files from anywhere."""
    work, elsewhere = tmp_path / "work", tmp_path / "elsewhere"
    work.mkdir(), elsewhere.mkdir()
    (work / "bot.yaml").write_text("name: bot\nM: 1.0\nm: 0.05\nl: 0.1\nd: 0.2\nr: 0.04\nC: 0.01\n")
    examples = Path(__file__).resolve().parent.parent / "examples" / "controllers"
    (work / "mine.py").write_text((examples / "pole_placement.py").read_text())
    scenario_file = elsewhere / "s.yaml"
    scenario_file.write_text("duration: 0.1\nreference: {kind: setpoint}\ncontroller: {kind: lqr}\n")
    monkeypatch.chdir(work)
    sc = load_with_overrides(scenario_file, ["robot=bot.yaml", "controller={kind: python, factory: mine.py:make}"])
    assert sc.robot.source == str(work / "bot.yaml")
    assert sc.controller.factory == f"{work / 'mine.py'}:make"
    monkeypatch.chdir(elsewhere)  # the dumped scenario means the same files from another folder
    again = parse_scenario(sc.model_dump(mode="json", exclude_unset=True) | {"name": sc.name})
    assert again.robot.source == str(work / "bot.yaml") and again.controller.factory == sc.controller.factory
