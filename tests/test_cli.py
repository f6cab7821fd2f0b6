"""`twir run` / `twir linearize`: outputs and their contract, bad input (exit 2), determinism."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, main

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


# Eq. (45) as printed, typed here: u = −K x.
K45 = np.array(
    [
        [-0.866, -3.676, -0.707, -1.696, -0.597, -0.489],
        [-0.866, -3.676, 0.707, -1.696, -0.597, 0.489],
    ]
)


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_run_writes_log_and_summary_by_the_contract(tmp_path: Path, plant: str, capsys) -> None:
    """log.npz holds, row k = t_k = k T_s (README "Outputs"): the sensed state starting at the
    initial state, the setpoint, the injected d(t_k) = (0.3 sin t_k, 0.4 sin 2t_k), the command of
    eq. (31) u_k = −K (x_k − x_d) − d̂_k with K of eq. (45), the applied torque (= u: no actuator
    limits), no push; and summary.json's figures are those of the log."""
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, SHORT)), "--out", str(out), "--plant", plant]) == 0
    with np.load(out / "log.npz") as npz:
        log = {k: npz[k] for k in npz.files}
    n = 501  # t_0 … t_N for 0.5 s at 1 ms
    contact = {"wheel_contact"} if plant == "mujoco" else set()  # (N, 2 wheels, [normal, |tangential|]) [N]
    assert set(log) == {"t", "x", "x_ref", "dx_ref", "u", "d_true", "d_hat", "pos_xy", "x_true", "u_applied", "f_push"} | contact
    assert all(len(v) == n for v in log.values())
    if contact:  # upright at rest-ish: the two wheels carry the robot's weight (M + 2m) g, within the start's transient
        weight = (0.765 + 2 * 0.03) * 9.81
        assert log["wheel_contact"].shape == (n, 2, 2)
        assert float(np.mean(log["wheel_contact"][100:, :, 0].sum(axis=1))) == pytest.approx(weight, rel=0.05)
    t = log["t"]
    np.testing.assert_array_equal(t, [k * 0.001 for k in range(n)])
    np.testing.assert_allclose(log["x"][0], [0.0, 0.3, 0.0, 0.0, 0.0, 0.0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(log["pos_xy"][0], [0.0, 0.0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log["x_ref"], np.tile([1.5, 0.0, 0.4, 0.0, 0.0, 0.0], (n, 1)))
    np.testing.assert_array_equal(log["dx_ref"], 0.0)
    d = np.stack([0.3 * np.sin(t), 0.4 * np.sin(2 * t)], axis=1)
    np.testing.assert_allclose(log["d_true"], d, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(log["d_hat"][0], [0.0, 0.0])  # d̂_0 = 0 (step 1 of the algorithm)
    np.testing.assert_allclose(log["d_hat"][300:], d[300:], rtol=0, atol=5e-3)  # converged by 0.3 s
    np.testing.assert_allclose(log["u"], -(log["x"] - log["x_ref"]) @ K45.T - log["d_hat"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log["u_applied"], log["u"])
    np.testing.assert_array_equal(log["x_true"], log["x"])  # no sensor errors
    np.testing.assert_array_equal(log["f_push"], 0.0)
    assert np.isfinite(log["x"]).all() and log["x"][-1, 0] > 0.01  # it drove towards x = 1.5 m
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["plant"] == plant
    assert summary["steps"] == n and summary["t_end"] == 0.5 and summary["duration"] == 0.5
    e = log["x"] - log["x_ref"]
    for name, i in (("x", 0), ("theta", 1), ("psi", 2)):
        assert summary["rms_error"][name] == pytest.approx(float(np.sqrt(np.mean(e[:, i] ** 2))), rel=1e-12)
        assert summary["max_abs_error"][name] == pytest.approx(float(np.abs(e[:, i]).max()), rel=1e-12)
        # mean |e| over the last second (t ≥ t_end − 1 s): all of a 0.5 s run
        assert summary["final_error"][name] == pytest.approx(float(np.abs(e[:, i]).mean()), rel=1e-12)
    assert summary["rms_error"]["theta"] > 0.05  # from θ = 0.3 rad
    assert summary["max_abs_torque"] == pytest.approx(float(np.abs(log["u"]).max()), rel=1e-12)
    assert summary["d_hat_rms_error_after_2s"] is None  # a 0.5 s run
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


# Eq. (43)–(44) as printed: rows ẍ, θ̈, ψ̈ of A and B (the paper truncates or rounds to the last digit).
PRINTED_A2 = [[0, -14.50, 0, -32.47, 1.07, 0], [0, 162.07, 0, 242.88, -8.01, 0], [0, 0, 0, 0, 0, -5.66]]
PRINTED_B2 = [[107.159, 107.159], [-801.536, -801.536], [-191.648, 191.648]]


@pytest.mark.parametrize("source", ["analytic", "mujoco"])
def test_linearize_json(source: str, capsys) -> None:
    """`twir linearize --json`: the analytic A, B are eq. (43)–(44) to the printed digit (and the
    kinematic rows of eq. 7); MuJoCo's B within 2 % of eq. (44) (contact softness, docs/validation.md)."""
    assert main(["linearize", "--plant", source, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    A, B = np.array(data["A"]), np.array(data["B"])
    assert A.shape == (6, 6) and B.shape == (6, 2)
    if source == "analytic":
        np.testing.assert_array_equal(A[:3], np.hstack([np.zeros((3, 3)), np.eye(3)]))
        np.testing.assert_allclose(A[3:], PRINTED_A2, rtol=0, atol=0.01)
        np.testing.assert_allclose(B[3:], PRINTED_B2, rtol=0, atol=0.001)
        np.testing.assert_array_equal(B[:3], 0.0)
    else:
        np.testing.assert_allclose(B[3:], PRINTED_B2, rtol=0.02)
        np.testing.assert_allclose(B[:3], 0.0, atol=0.02 * 801.536)


def test_every_shipped_scenario_validates() -> None:
    from twir_mj.scenario.schema import load_scenario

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
