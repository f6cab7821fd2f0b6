"""`twir run` / `twir linearize`: outputs and their contract, bad input (exit 2), determinism."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, main
from twir_mj.model import linear_ab
from twir_mj.params import PAPER

ROOT = Path(__file__).resolve().parent.parent

SHORT = {
    "duration": 0.5,
    "plant": {"perturbation": "none"},
    "initial_state": {"theta": 0.3},
    "reference": {"kind": "setpoint", "x": 1.5, "psi": 0.4},
    "controller": {"kind": "lqr_dob", "gain": "paper_eq45"},
    "disturbances": [{"kind": "sinusoid", "amplitude": [0.3, 0.4], "frequency": [1, 2]}],
}


def write(tmp_path: Path, data, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_run_writes_log_and_summary_by_the_contract(tmp_path: Path, plant: str, capsys) -> None:
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(out), "--plant", plant]) == 0
    with np.load(out / "log.npz") as log:
        n = 501  # t_0 … t_N for 0.5 s at 1 ms
        shapes = {"t": (n,), "x": (n, 6), "x_ref": (n, 6), "u": (n, 2), "d_true": (n, 2), "d_hat": (n, 2)}
        for key, shape in shapes.items():
            assert log[key].shape == shape, key
        np.testing.assert_allclose(log["t"][:3], [0, 0.001, 0.002])
        assert log["x"][0, 1] == pytest.approx(0.3)
        np.testing.assert_array_equal(log["d_true"][0], [0.0, 0.0])  # sin(0) = 0
        assert np.abs(log["d_hat"][1:]).max() > 0  # the observer ran
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["plant"] == plant
    assert set(summary["rms_error"]) == {"x", "theta", "psi"}
    assert "completed" in capsys.readouterr().out


def test_same_scenario_same_log_bit_for_bit(tmp_path: Path) -> None:
    scenario = write(tmp_path, SHORT)
    logs = []
    for i in range(2):
        out = tmp_path / f"run{i}"
        assert main(["run", str(scenario), "--out", str(out)]) == 0
        with np.load(out / "log.npz") as log:
            logs.append({k: log[k].copy() for k in log.files})
    for key in logs[0]:
        assert np.array_equal(logs[0][key], logs[1][key]), key


BAD = [
    ({**SHORT, "duraton": 1.0}, "duraton", "unknown key"),
    ({**SHORT, "duration": -1.0}, "duration", "greater than 0"),
    ({**SHORT, "duration": 0.0005}, "duration", "whole number"),
    ({**SHORT, "controller": {"kind": "pid"}}, "controller.kind", "lqr"),
    ({**SHORT, "plant": {"perturbation": "case9"}}, "plant.perturbation", "case3"),
    ({**SHORT, "reference": {"kind": "spiral"}}, "reference", "setpoint"),
    ({**SHORT, "initial_state": {"theta": "a lot"}}, "initial_state.theta", "number"),
    ({**SHORT, "disturbances": [{"kind": "constant", "value": [1.0]}]}, "disturbances.0.constant.value", "too few values"),
    ({k: v for k, v in SHORT.items() if k != "controller"}, "controller", "required"),
    ("duration: [1, 2", "line", "YAML"),
    ("- 1\n- 2\n", "(top level)", "mapping"),
]


@pytest.mark.parametrize("data, key, expected", BAD, ids=[b[1] for b in BAD])
def test_bad_scenario_exits_2_with_one_line_and_writes_nothing(tmp_path: Path, capsys, data, key, expected) -> None:
    path = write(tmp_path, data)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert str(path) in err and key in err and expected in err
    assert not out.exists()


def test_missing_file_and_bad_option_exit_2(tmp_path: Path, capsys) -> None:
    assert main(["run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert "nope.yaml" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["run", str(ROOT / "scenarios/paper_case1.yaml"), "--out", str(tmp_path / "o"), "--plant", "gazebo"])
    assert exc.value.code == EXIT_BAD_INPUT
    assert main(["linearize", "--perturbation", "case9"]) == EXIT_BAD_INPUT
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("source", ["analytic", "mujoco"])
def test_linearize_json(source: str, capsys) -> None:
    assert main(["linearize", "--source", source, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    A, B = np.array(data["A"]), np.array(data["B"])
    assert A.shape == (6, 6) and B.shape == (6, 2)
    A0, B0 = linear_ab(PAPER)
    np.testing.assert_allclose(B, B0, rtol=0.02 if source == "mujoco" else 1e-12)


def test_every_shipped_scenario_validates() -> None:
    from twir_mj.scenario import load_scenario

    names = sorted(p.stem for p in (ROOT / "scenarios").glob("paper_case*.yaml"))
    assert names == [
        "paper_case1",
        "paper_case2",
        "paper_case2_lqr_only",
        "paper_case3",
        "paper_case3_lqr_only",
        "paper_case4_state_feedback",
        "paper_case4_tracking",
    ]
    for path in (ROOT / "scenarios").glob("*.yaml"):
        load_scenario(path)
