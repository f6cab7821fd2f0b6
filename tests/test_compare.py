"""`twir compare`: one situation, several controllers, compare.json contract and plots."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.commands.list import entries
from twir_mj.studies.compare import controller_for
from twir_mj.controllers.registry import controller_spec
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import load_scenario

SHORT = {
    "description": "The scenario's own words, which no controller's entry repeats.",
    "duration": 0.5,
    "initial_state": {"theta": 0.1},
    "reference": {"kind": "setpoint", "x": 0.2},
    "controller": {"kind": "lqr_dob"},
}


def test_compare_writes_the_contract_keys_and_a_plot(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(SHORT))
    kinds = ["lqr", "lqr_dob", "pd_cascade", "hinf_relin"]
    assert main(["compare", str(scenario), "--controllers", ",".join(kinds), "--out", str(tmp_path / "o")]) == EXIT_OK
    data = json.loads((tmp_path / "o" / "compare.json").read_text())
    assert list(data) == kinds
    described = dict(entries("controllers"))  # as `twir list controllers` prints them
    for name, m in data.items():
        assert m["controller"] == m["kind"] == m["options"]["kind"] == name
        assert m["description"] == described[name] and SHORT["description"] not in json.dumps(m)
        assert set(m["rms_error"]) == set(m["final_error"]) == {"x", "theta", "psi"}
        assert m["fell"] is False and m["time_to_fall"] is None
        assert m["compute_per_step_mean_s"] > 0
    # re-linearising and solving a Riccati equation every period costs more than a fixed gain
    assert data["hinf_relin"]["compute_per_step_mean_s"] > 5 * data["lqr"]["compute_per_step_mean_s"]
    assert (tmp_path / "o" / "compare.png").stat().st_size > 10_000
    assert "hinf_relin" in capsys.readouterr().out


def test_compare_rejects_unknown_controllers(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(SHORT))
    assert main(["compare", str(scenario), "--controllers", "lqr,pid"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--controllers" in err and "pid" in err and len(err.strip().splitlines()) == 1

GAIN = {"lqr": {"Q": [1.5, 0.535, 1.0, 3.0, 0.249, 0.5], "R": [1.0, 1.0]}}
"""A gain of the scenario's own (not the default paper_eq45) that the lqr family inherits."""


def test_each_controller_is_described_by_its_own_kind_and_options(tmp_path: Path, capsys) -> None:
    """Issue 21: `lqr` was described as the scenario's "LQR (45) + compound observer (31)". Each
    entry now carries its kind, its one-line description and its options as applied: the
    scenario's own controller keeps its options, the lqr family inherits `gain`, others default."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump({**SHORT, "duration": 0.1, "controller": {"kind": "lqr_dob", "gain": GAIN}}))
    kinds = ["lqr", "lqr_dob", "pd_cascade"]
    out = tmp_path / "o"
    assert main(["compare", str(scenario), "--controllers", ",".join(kinds), "--plant", "analytic", "-o", str(out)]) == EXIT_OK
    data = json.loads((out / "compare.json").read_text())
    sc = load_scenario(scenario)
    assert {k: m["options"] for k, m in data.items()} == {k: controller_for(sc, k).model_dump(mode="json") for k in kinds}
    assert data["lqr"]["options"] == {"kind": "lqr", "gain": GAIN}  # inherited, not the default eq. (45)
    assert data["pd_cascade"]["options"] == controller_spec(kind="pd_cascade").model_dump(mode="json")
    assert len({m["description"] for m in data.values()}) == len(kinds)  # one description each, from its kind
    assert data["lqr"]["description"].startswith("u = −K(x − x_d)") and "observer" in data["lqr"]["description"]


def test_the_shipped_case_3_no_longer_describes_lqr_as_the_observer(tmp_path: Path, capsys) -> None:
    """The reported case: `twir compare paper_case3 --controllers lqr,lqr_dob`."""
    out = tmp_path / "o"
    argv = ["compare", "paper_case3", "--controllers", "lqr,lqr_dob", "--plant", "analytic", "--duration", "0.05", "-o", str(out)]
    assert main(argv) == EXIT_OK
    data = json.loads((out / "compare.json").read_text())
    own = load_scenario(resolve_scenario("paper_case3")).description
    assert own and all(own != m["description"] for m in data.values())
    assert "without the observer" in data["lqr"]["description"]
