"""Layering rules of docs/architecture.md that code review alone would not keep."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER
from twir_mj.scenario.schema import build_controller, parse_scenario


ROOT = Path(__file__).resolve().parent.parent


def test_import_contracts_hold() -> None:
    """pyproject.toml's import-linter contracts: the layers of docs/architecture.md, no MuJoCo in
    the pure layers (function-level imports included)."""
    lint = Path(sys.executable).parent / "lint-imports"
    done = subprocess.run([str(lint)], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


@pytest.mark.parametrize(
    "module",
    ["twir_mj.controllers.paper", "twir_mj.model.equations", "twir_mj.model.params", "twir_mj.signals.references", "twir_mj.scenario.schema",
     "twir_mj.output.plots", "twir_mj.output.metrics", "twir_mj.sim.loop", "twir_mj.sim.environment", "twir_mj.cli"],
)
def test_importing_the_library_loads_no_mujoco(module: str) -> None:
    """Only simulating on the MuJoCo plant (or rendering, validating) loads MuJoCo."""
    code = f"import sys, {module}; sys.exit(1 if 'mujoco' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_the_analytic_plant_runs_without_mujoco() -> None:
    code = (
        "import sys; from twir_mj.scenario.schema import parse_scenario; from twir_mj.sim.loop import simulate; "
        "r = simulate(parse_scenario({'duration': 0.01, 'reference': {'kind': 'setpoint'}, "
        "'controller': {'kind': 'lqr_dob'}}), 'analytic'); "
        "sys.exit(1 if 'mujoco' in sys.modules or r.status != 'completed' else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_model_does_not_import_control() -> None:
    code = "import sys, twir_mj.model.equations; sys.exit(1 if 'twir_mj.controllers.paper' in sys.modules else 0)"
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


def test_the_architecture_docs_picture_is_the_layer_contract() -> None:
    """docs/architecture.md draws the wings' layers; the picture must be pyproject.toml's contract."""
    import re
    import tomllib

    root = Path(__file__).resolve().parent.parent
    doc = (root / "docs" / "architecture.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- layers: begin.*?-->\s*```\n(.*?)```", doc, re.S)
    assert block, "docs/architecture.md lost its layers picture"
    drawn = [line.strip() for line in block[1].splitlines() if line.strip()]
    config = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    layers = next(c for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers")["layers"]
    assert drawn == layers
