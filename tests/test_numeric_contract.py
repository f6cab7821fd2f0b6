"""Finite absurd values (docs/reliability.md, "Magnitudes are free"): a gain, torque, force, noise,
bias, setpoint or speed of ±1e308 gives exit 0 and a truthful status (mostly `diverged`, with a
reason), never an exception, and no numpy RuntimeWarning on stderr (the run says it diverged in
summary.json; the warnings would only say it again).

Each case is run through `twir run` in-process (cli.main) on both plants, with a small tilt so
that gains act on a non-zero error, over 20 control periods.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import pytest
import yaml

from twir_mj.cli import main

BIG = 1.0e308
BASE: dict[str, Any] = {
    "duration": 0.02,
    "reference": {"kind": "setpoint"},
    "controller": {"kind": "lqr_dob"},
    "initial_state": {"theta": 0.05},
}
IMU = {"model": "imu", "imu": {"gyro_bias": [0.0, 0.0, 0.0], "gyro_calibration_time": 0.0}}


def _at(doc: dict[str, Any], path: tuple[Any, ...], value: float) -> dict[str, Any]:
    doc = json.loads(json.dumps(doc))
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return doc


# (document, path of the value set to ±1e308, plants it applies to)
FREE: dict[str, tuple[dict[str, Any], tuple[Any, ...], tuple[str, ...]]] = {
    "setpoint.x": (BASE, ("reference", "x"), ("analytic", "mujoco")),
    "setpoint.theta": (BASE, ("reference", "theta"), ("analytic", "mujoco")),
    "circle.speed": (BASE | {"reference": {"kind": "circle", "speed": 1.0}}, ("reference", "speed"), ("analytic", "mujoco")),
    "circle.yaw_rate": (BASE | {"reference": {"kind": "circle", "yaw_rate": 1.0}}, ("reference", "yaw_rate"), ("analytic", "mujoco")),
    "bias.theta": (BASE | {"sensor": {"bias": {"theta": 0.0}}}, ("sensor", "bias", "theta"), ("analytic", "mujoco")),
    "bias.dx": (BASE | {"sensor": {"bias": {"dx": 0.0}}}, ("sensor", "bias", "dx"), ("analytic", "mujoco")),
    "noise.theta": (BASE | {"sensor": {"noise_std": {"theta": 0.0}}}, ("sensor", "noise_std", "theta"), ("analytic", "mujoco")),
    "imu.gyro_bias.y": (BASE | {"sensor": IMU}, ("sensor", "imu", "gyro_bias", 1), ("mujoco",)),  # the audit's case
    "imu.gyro_bias.z": (BASE | {"sensor": IMU}, ("sensor", "imu", "gyro_bias", 2), ("mujoco",)),
    "imu.gyro_noise": (BASE | {"sensor": IMU | {"imu": {"gyro_noise_std": 0.0}}}, ("sensor", "imu", "gyro_noise_std"), ("mujoco",)),
    "imu.accel_noise": (BASE | {"sensor": IMU | {"imu": {"accel_noise_std": 0.0}}}, ("sensor", "imu", "accel_noise_std"), ("mujoco",)),
    "constant.torque": (BASE | {"disturbances": [{"kind": "constant", "value": [0.0, 0.0]}]}, ("disturbances", 0, "value", 0), ("analytic", "mujoco")),
    "sinusoid.amplitude": (
        BASE | {"disturbances": [{"kind": "sinusoid", "amplitude": [0.0, 0.0], "frequency": [1.0, 1.0]}]},
        ("disturbances", 0, "amplitude", 1),
        ("analytic", "mujoco"),
    ),
    "push.force": (BASE | {"disturbances": [{"kind": "push", "force": [0.0, 0.0]}]}, ("disturbances", 0, "force", 0), ("analytic", "mujoco")),
    "gain.K": (
        BASE | {"controller": {"kind": "tracking_dob", "gain": {"K": [[0.0] * 6, [0.0] * 6]}}},
        ("controller", "gain", "K", 0, 1),
        ("analytic", "mujoco"),
    ),
    "pd.kp_theta": (BASE | {"controller": {"kind": "pd_cascade_dob", "kp_theta": 1.0}}, ("controller", "kp_theta"), ("analytic", "mujoco")),
    "torque_limit+imu.gyro_noise": (  # limited torques keep MuJoCo alive while the estimate overflows
        BASE | {"actuator": {"torque_limit": 1.0}, "sensor": IMU | {"imu": {"gyro_noise_std": 0.0}}},
        ("sensor", "imu", "gyro_noise_std"),
        ("mujoco",),
    ),
}
EXPECTED_STATUS: dict[str, str] = {}  # a case of FREE that ends otherwise than `diverged` (none now)
NON_NEGATIVE = ("noise", "gyro_noise", "accel_noise")
CASES = [
    pytest.param(name, sign, plant, id=f"{name}{'+' if sign > 0 else '-'}-{plant}")
    for name, (_, path, plants) in FREE.items()
    for sign in ((1.0,) if any(k in name for k in NON_NEGATIVE) else (1.0, -1.0))
    for plant in plants
]


@pytest.mark.parametrize("name, sign, plant", CASES)
def test_a_free_value_at_1e308_is_a_result_not_a_crash(tmp_path: Path, capsys, name: str, sign: float, plant: str) -> None:
    doc, path, _ = FREE[name]
    scenario = tmp_path / "absurd.yaml"
    scenario.write_text(yaml.safe_dump(_at(doc, path, sign * BIG)))
    out = tmp_path / "run"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc = main(["run", str(scenario), "--out", str(out), "--plant", plant])
    err = capsys.readouterr().err
    assert rc == 0, err
    runtime = [f"{w.category.__name__}: {w.message} ({Path(w.filename).name}:{w.lineno})" for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not runtime, runtime
    summary = json.loads((out / "summary.json").read_text())
    # Every case diverges within its first control periods (seen on both plants): a state, torque or
    # estimate of ~1e308 overflows the next step, whichever of plant or controller meets it first.
    assert summary["status"] == EXPECTED_STATUS.get(name, "diverged"), summary
    assert isinstance(summary["reason"], str) and summary["reason"], summary  # what happened, in words
    source = {"analytic": "analytic model: ", "mujoco": "MuJoCo: "}[plant]  # the plant that stopped, or the controller
    assert summary["reason"].startswith(source) or " returned a non-finite torque at t = " in summary["reason"], summary
    assert 0 <= summary["t_end"] < doc["duration"], summary  # t_end says when: before the end of the run


def test_the_audits_imu_bias_ends_diverged_with_a_clean_stderr(tmp_path: Path) -> None:
    """`gyro_bias: [0, 1.0e+308, 0]` without calibration: was OverflowError (math.fsum) and exit 1."""
    scenario = tmp_path / "imu.yaml"
    scenario.write_text(yaml.safe_dump(_at(BASE | {"sensor": IMU}, ("sensor", "imu", "gyro_bias", 1), BIG)))
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "twir_mj", "run", str(scenario), "--out", str(out), "--plant", "mujoco"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Warning" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["reason"], summary


def test_the_imu_sum_is_fsum_until_it_overflows() -> None:
    """conditions._sum: exactly math.fsum where fsum can (the bits of every IMU run), ±inf where the
    exact sum leaves the float range (fsum raises OverflowError there)."""
    import math
    from collections import deque

    from twir_mj.sim.conditions import _sum

    small = deque([0.1, 0.2, 0.3, 1e-17])
    assert _sum(small) == math.fsum(small)
    assert _sum(deque([BIG, BIG])) == math.inf and _sum(deque([-BIG, -BIG])) == -math.inf


@pytest.mark.parametrize(
    "q, r", [(1e300, 1.0), (1.7e308, 1.0), (1e200, 1e-200), (1.0, 1e308), (1e-320, 1.0), (1e-300, 1.0), (1e-200, 1.0), (1e-50, 1e-300)]
)
def test_absurd_weights_are_refused_without_a_runtime_warning(q: float, r: float) -> None:
    """The design's arithmetic on weights near the ends of the float range overflows (scipy's
    "invalid value encountered in cast" in the Riccati solver, Q + Qᵀ): the design is refused in
    one line, at validation and at build (`control.lqr_gain`), and nothing is printed besides.
    Q = 1e-300 I, R = I was accepted before (the solver returned a finite gain, with the warning,
    whenever the gain was built: tests/test_fuzz.py's schema-shaped documents)."""
    import numpy as np

    from twir_mj.controllers.paper import DesignError, lqr_gain
    from twir_mj.errors import ScenarioError
    from twir_mj.model.equations import linear_ab
    from twir_mj.model.params import PAPER
    from twir_mj.scenario.schema import parse_scenario

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DesignError):
            lqr_gain(*linear_ab(PAPER), np.diag([q] * 6), np.diag([r, r]))

    doc = BASE | {"controller": {"kind": "lqr", "gain": {"lqr": {"Q": [q] * 6, "R": [r, r]}}}}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test
        with pytest.raises(ScenarioError) as info:
            parse_scenario(doc, "f.yaml")
    assert info.value.key == "controller.gain.lqr", str(info.value)


@pytest.mark.parametrize("key", ["mass", "height"])
def test_a_payload_beyond_its_bound_is_refused_in_one_line(tmp_path: Path, capsys, key: str) -> None:
    """A payload is not a free value: its inertia (m h², the body's I2) must stay finite. 1e308 m
    overflowed l² in the parameters (exit 1); past MAX_PAYLOAD it is bad input, at it a result."""
    from twir_mj.scenario.schema import MAX_PAYLOAD

    for value, code in ((BIG, 2), (MAX_PAYLOAD, 0)):
        payload = {"mass": 1.0, "height": 0.1} | {key: value}
        doc = BASE | {"environment": {"payload": payload}}
        path = tmp_path / f"{key}{value:g}.yaml"
        path.write_text(yaml.safe_dump(doc), encoding="utf-8")
        out = tmp_path / f"out{value:g}"
        assert main(["run", str(path), "--plant", "analytic", "--out", str(out), "--quiet"]) == code
        err = capsys.readouterr().err
        if code == 2:
            assert err.count("\n") == 1 and f"environment.payload.{key}" in err and not out.exists()
        else:
            assert json.loads((out / "summary.json").read_text())["status"] in ("completed", "fell", "diverged")
