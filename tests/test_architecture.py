"""Layering rules of docs/architecture.md that code review alone would not keep."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from twir_mj.model import linear_ab
from twir_mj.params import PAPER
from twir_mj.scenario import build_controller, parse_scenario


@pytest.mark.parametrize("module", ["twir_mj.control", "twir_mj.model", "twir_mj.params", "twir_mj.references"])
def test_pure_layers_do_not_import_mujoco(module: str) -> None:
    code = f"import sys, {module}; sys.exit(1 if 'mujoco' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_model_does_not_import_control() -> None:
    code = "import sys, twir_mj.model; sys.exit(1 if 'twir_mj.control' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_controller_of_a_perturbed_scenario_uses_only_nominal_parameters() -> None:
    scenario = parse_scenario(
        {
            "duration": 1.0,
            "plant": {"perturbation": "case3"},
            "reference": {"kind": "setpoint"},
            "controller": {"kind": "tracking_dob"},
        }
    )
    ctrl = build_controller(scenario.controller, scenario.control_period)
    A, B = linear_ab(PAPER)
    np.testing.assert_array_equal(ctrl.law.A, A)
    np.testing.assert_array_equal(ctrl.observer.Bd, scenario.control_period * B)
