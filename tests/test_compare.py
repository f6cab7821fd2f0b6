"""`twir compare`: one situation, several controllers, compare.json contract and plots."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main

SHORT = {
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
    for name, m in data.items():
        assert m["controller"] == name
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
