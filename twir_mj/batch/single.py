"""The robots of a batch that the array path does not model, each stepped as its own
`Environment` with its own controller inside the batch's loop."""

from __future__ import annotations

from twir_mj.controllers.paper import Controller
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.environment import Environment
from twir_mj.sim.robot import scenario_controller
from twir_mj.sim.loop import LoopStepper, SimResult, log_arrays, run_result

__all__ = ["SingleRobot", "fast_path_reason"]


def fast_path_reason(scenario: Scenario) -> str:
    """Why `scenario` is stepped as its own Environment instead of on arrays ("" if it is not)."""
    env = scenario.environment
    for present, why in (
        (env.slope is not None, "environment.slope"),
        (env.payload is not None, "environment.payload"),
        (env.friction_change is not None, "environment.friction_change"),
        (scenario.sensor.model != "ideal", f"sensor.model {scenario.sensor.model}"),
        (scenario.actuator.motor is not None, "actuator.motor"),
    ):
        if present:
            return why
    return ""


class SingleRobot:
    """One robot as its own Environment and controller, stepped by `sim.loop.LoopStepper`
    (run_loop's body, one period per call) inside the batch's loop."""

    def __init__(self, scenario: Scenario, plant: str, controller: Controller | None = None) -> None:
        self.scenario = scenario
        self.env = Environment(scenario, plant)  # raises ScenarioError here, as simulate
        self.controller = scenario_controller(scenario) if controller is None else controller
        self.n = self.env.n_periods + 1  # rows at t_0 … t_N
        self.stepper: LoopStepper | None = None

    @property
    def done(self) -> bool:
        return self.stepper is not None and self.stepper.done

    def start(self) -> None:
        self.stepper = LoopStepper(self.env, self.controller)

    def period(self) -> None:
        assert self.stepper is not None, "start() first"
        self.stepper.period()

    def result(self, wall: float) -> SimResult:
        st, env = self.stepper, self.env
        assert st is not None, "start() first"
        return run_result(self.scenario, env.plant_name, env.times, log_arrays(st.log), st.log.compute, st.k, st.status, st.reason, wall, env.traction)
