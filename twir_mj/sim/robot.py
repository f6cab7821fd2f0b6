"""The robot a scenario names, turned into what runs: its nominal and true parameters, its plant,
its MuJoCo model and its controller.

Every path that turns a scenario into a plant or a controller (`simulate`, `simulate_batch`, the
Gymnasium envs, the viewer, sweeps, validation, rendering) asks this module, so that the robot a
scenario names reaches all of them the same way:
- the *nominal* parameters are the robot's description (the paper's Table 1 by default): every
  controller is designed on them, never on the plant's truth;
- the *true* parameters are the nominal ones with `plant.perturbation` (scaled) applied: the
  plant, MuJoCo or analytic, is built with them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from twir_mj.controllers.registry import build_controller
from twir_mj.model.params import PAPER, Params
from twir_mj.plants import make_plant
from twir_mj.plants.api import Plant
from twir_mj.scenario.schema import Scenario

if TYPE_CHECKING:
    import mujoco

    from twir_mj.controllers.paper import Controller

__all__ = ["nominal_params", "true_params", "model_key", "scenario_model", "scenario_plant", "scenario_controller"]


def nominal_params(scenario: Scenario) -> Params:
    """The robot's nominal parameters (its description): what the controllers are designed on."""
    del scenario  # every scenario names the paper's robot today
    return PAPER


def true_params(scenario: Scenario) -> Params:
    """The plant's parameters: the nominal ones with the scenario's (scaled) perturbation."""
    return scenario.plant.params()


def model_key(scenario: Scenario) -> tuple[Any, ...]:
    """What the compiled MuJoCo model of the scenario's plant depends on (a cache key): the robot,
    its true parameters and the wheel–floor friction."""
    return ("paper", true_params(scenario), scenario.plant.friction)


def scenario_model(scenario: Scenario, params: Params | None = None) -> "mujoco.MjModel":
    """The compiled MuJoCo model of the scenario's robot with parameters `params` (default: the
    true ones) and the scenario's wheel–floor friction."""
    from twir_mj.plants.mjcf import build_model

    return build_model(true_params(scenario) if params is None else params, friction=scenario.plant.friction)


def scenario_plant(scenario: Scenario, kind: str, model: Any = None) -> Plant:
    """The plant of `kind` ("mujoco" | "analytic") for the scenario's robot, built with its true
    parameters; `model`: a compiled MuJoCo model of it to use (a cached copy) instead of compiling."""
    params = true_params(scenario)
    if kind == "mujoco" and model is not None:
        from twir_mj.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(params, model, friction=scenario.plant.friction)
    return make_plant(kind, params, friction=scenario.plant.friction)


def scenario_controller(scenario: Scenario) -> "Controller":
    """The scenario's controller, designed on the robot's nominal parameters at its control period."""
    return build_controller(scenario.controller, scenario.control_period, nominal_params(scenario))
