"""The robot a scenario names, turned into what runs: its nominal and true parameters, its plant,
its MuJoCo model and its controller.

Every path that turns a scenario into a plant or a controller (`simulate`, `simulate_batch`, the
Gymnasium envs, the viewer, sweeps, validation, rendering) asks this module, so that the robot a
scenario names (`Scenario.robot`: `twir_mj.scenario.robot_spec`) reaches all of them the same way:
- the *nominal* parameters are the robot's description (the paper's Table 1 by default; a robot
  file's or an inline mapping's numbers; for an MJCF robot those extracted from its model by
  `twir_mj.plants.mjcf_import`): every controller is designed on them, never on the plant's truth;
- the *true* parameters are the nominal ones with `plant.perturbation` (scaled) applied: the
  plant, MuJoCo or analytic, is built with them;
- the MuJoCo model is `build_model(true)` for a described robot, and the user's own MJCF
  (`ImportedRobot.model(true)`) for an MJCF robot.

MuJoCo is loaded only for an MJCF robot or a MuJoCo model, inside the functions that need it.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twir_mj.controllers.registry import build_controller
from twir_mj.errors import ScenarioError
from twir_mj.model.params import PAPER, Params
from twir_mj.plants import make_plant
from twir_mj.plants.api import Plant
from twir_mj.scenario.robot_spec import RobotSpec, rigid_body_problem
from twir_mj.scenario.schema import Scenario

if TYPE_CHECKING:
    import mujoco

    from twir_mj.controllers.paper import Controller
    from twir_mj.plants.mjcf_import import ImportedRobot

__all__ = [
    "nominal_params",
    "true_params",
    "model_key",
    "scenario_model",
    "scenario_plant",
    "scenario_controller",
    "imported_robot",
    "robot_record",
    "robot_warnings",
]


def _file_stamp(path: str) -> tuple[int, int]:
    """(mtime [ns], size) of a file, so that an edited MJCF is read again; (-1, -1) if unreadable."""
    try:
        st = Path(path).stat()
    except OSError:
        return (-1, -1)
    return (st.st_mtime_ns, st.st_size)


def _mjcf_key(robot: RobotSpec) -> tuple[Any, ...]:
    """What an MJCF robot's import depends on: its file (and its stamp) and the parts named."""
    assert robot.mjcf is not None  # noqa: S101 - callers check robot.kind
    return (robot.mjcf, robot.chassis, robot.left_wheel, robot.right_wheel, robot.source, _file_stamp(robot.mjcf))


@lru_cache(maxsize=16)
def _import(key: tuple[Any, ...]) -> "ImportedRobot":
    from twir_mj.plants.mjcf_import import import_robot

    path, chassis, left, right, source, _ = key
    del source  # errors name the MJCF itself (import_robot's default), the file that is to change
    return import_robot(path, chassis=chassis, left_wheel=left, right_wheel=right)


def imported_robot(scenario: Scenario) -> "ImportedRobot":
    """The scenario's MJCF robot, imported (`plants.mjcf_import.import_robot`; cached per file
    and stamp). Raises ScenarioError naming the file for a model it cannot use."""
    robot = scenario.robot
    if robot.kind != "mjcf":
        raise TypeError(f"robot {robot.label!r} is described by parameters, not an MJCF")
    return _import(_mjcf_key(robot))


def nominal_params(scenario: Scenario) -> Params:
    """The robot's nominal parameters (its description): what the controllers are designed on."""
    robot = scenario.robot
    if robot.kind == "mjcf":
        return imported_robot(scenario).params
    p = robot.params()
    return PAPER if p == PAPER else p  # the paper's robot is exactly PAPER (the same object as before)


def true_params(scenario: Scenario) -> Params:
    """The plant's parameters: the nominal ones with the scenario's (scaled) perturbation.

    Raises ScenarioError when the perturbation makes an MJCF robot non-physical (a described
    robot's is checked as the scenario is read, `schema.parse_scenario`)."""
    nominal = nominal_params(scenario)
    try:
        true = scenario.plant.params(nominal)
    except ValueError as exc:
        raise ScenarioError(scenario.name, "plant.perturbation",
                            f"expected parameters that stay physical on robot {scenario.robot.label} ({exc})") from None
    problem = rigid_body_problem(true) if true is not nominal else None
    if problem:
        raise ScenarioError(scenario.name, "plant.perturbation", f"expected a perturbed robot that is still rigid bodies ({problem})")
    return true


def model_key(scenario: Scenario) -> tuple[Any, ...]:
    """What the compiled MuJoCo model of the scenario's plant depends on (a cache key): the robot,
    its true parameters and the wheel–floor friction."""
    robot = scenario.robot
    which: tuple[Any, ...] = ("parameters",) if robot.kind == "parameters" else ("mjcf", *_mjcf_key(robot))
    return (*which, true_params(scenario), scenario.plant.friction)


def scenario_model(scenario: Scenario, params: Params | None = None) -> "mujoco.MjModel":
    """The compiled MuJoCo model of the scenario's robot with parameters `params` (default: the
    true ones) and the scenario's wheel–floor friction: build_model's for a described robot, the
    user's own file for an MJCF robot."""
    p = true_params(scenario) if params is None else params
    if scenario.robot.kind == "mjcf":
        return imported_robot(scenario).model(p, friction=scenario.plant.friction)
    from twir_mj.plants.mjcf import build_model

    return build_model(p, friction=scenario.plant.friction)


def scenario_plant(scenario: Scenario, kind: str, model: Any = None) -> Plant:
    """The plant of `kind` ("mujoco" | "analytic") for the scenario's robot, built with its true
    parameters; `model`: a compiled MuJoCo model of it to use (a cached copy) instead of compiling."""
    params = true_params(scenario)
    if kind == "mujoco" and (model is not None or scenario.robot.kind == "mjcf"):
        from twir_mj.plants.mujoco_plant import MujocoPlant

        if model is None:
            model = scenario_model(scenario, params)
        return MujocoPlant(params, model, friction=scenario.plant.friction)
    return make_plant(kind, params, friction=scenario.plant.friction)


def scenario_controller(scenario: Scenario) -> "Controller":
    """The scenario's controller, designed on the robot's nominal parameters at its control period."""
    return build_controller(scenario.controller, scenario.control_period, nominal_params(scenario))


def robot_warnings(scenario: Scenario) -> tuple[str, ...]:
    """What the import of the scenario's MJCF robot approximated or found risky (a cylinder collider
    replaced by a sphere, a pyramidal friction cone, a CoM off the axle, …), each one line; none
    for a robot described by its parameters."""
    return imported_robot(scenario).warnings if scenario.robot.kind == "mjcf" else ()


def robot_record(scenario: Scenario) -> dict[str, Any]:
    """summary.json's `robot`: its name, kind (parameters | mjcf), the file it was read from (None
    inline), its MJCF, its nominal parameters [SI], the inertias the paper's formulas gave, and
    where each parameter came from (given, a formula, the default g; an MJCF's element)."""
    robot = scenario.robot
    p = nominal_params(scenario)
    out: dict[str, Any] = {
        "name": robot.label,
        "kind": robot.kind,
        "source": robot.source,
        "nominal": p.as_dict(),
        "derived_inertias": list(p.derived),
    }
    if robot.kind == "mjcf":
        imported = imported_robot(scenario)
        out["mjcf"] = str(imported.path)
        out["parameter_sources"] = dict(imported.sources)
        out["warnings"] = list(imported.warnings)
    else:
        where = "given" if robot.source is None else f"given in {Path(robot.source).name}"
        out["parameter_sources"] = {
            key: _FORMULAS[key] if key in p.derived else "the default 9.81 m/s²" if key == "g" and robot.g is None else where
            for key in p.as_dict()
        }
    return out


_FORMULAS = {"J": "the paper's m r²/2", "K": "the paper's m r²/4", "I1": "the paper's M d²/2", "I2": "the paper's M l²/2",
             "I3": "the paper's M d²/2"}
"""The paper's formulas (§2) of the inertias a described robot leaves out."""
