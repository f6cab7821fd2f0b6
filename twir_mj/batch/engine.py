"""The batched engine: N robots in lockstep, one control period at a time, each robot's result
equal to its own `twir_mj.sim.loop.simulate` run.

`simulate_batch(scenarios, plant)` runs every scenario of the list at once (different scenarios,
perturbations, disturbances, durations, control periods and controller kinds may be mixed) and
returns one `SimResult` per scenario, in order, whose log arrays are `simulate(scenario, plant)`'s
bit for bit. At every control instant t_k each robot follows `sim.run_loop`'s order: observe
(sensed and true state, reference, d(t_k), push, floor position), stop if diverged, controller,
log, stop if fallen or the torque is not finite, actuator, `note_applied`, and advance the plant
over [t_k, t_{k+1}), unless t_k was its last instant. A robot that ends stops being stepped; its
log ends where simulate's does.

The fast path does this on (N, …) arrays:
- plants: `plants.analytic_batch.AnalyticBatch` (vectorised RK4) or `plants.mujoco_batch.MujocoBatch`
  (every robot a simulation of one persistent `mujoco.batch.Batch`, stepped on its C threads; robots with
  equal parameters, friction and control period share one compiled MjModel, which nothing of
  theirs changes; `mujoco_engine="pool"` selects the previous engine, one MjData per robot on a
  Python thread pool, for benchmarks);
- controllers: `controllers.batched.batch_controller` per group of robots with the same controller
  spec and control period (laws 31/33/39 with or without the observer as array operations, other
  kinds one object per robot);
- d(t), pushes and x_d(t), and the sensor noise (each robot's default_rng(seed), drawn in the
  order of the single run), as tables computed per block of periods (`sim.tables`);
- logs preallocated as (N, rows, …) arrays.
Scenarios with what the fast path does not model — a slope, a payload, a friction change, the imu
sensor model, a motor — are stepped as their own `sim.environment.Environment` with their own
controller inside the same loop (`sim.fleets.EnvironmentFleet`). Both kinds of robots go through
the one control period, `sim.period.Loop` (the fast ones on `batch.fleet.ArrayFleet`). A robot whose plant stops being finite in the fast path (MuJoCo's
simulation-changing warning, a non-finite analytic state) is re-run alone with `simulate`, which
says why in the scalar plant's words. When a robot ends, and why, is `twir_mj.sim.termination`'s
rule, as in the single run.

Timing fields differ by nature: `wall_time` is the batch's wall time divided by the number of
robots, and `compute_per_step_*` the controller time of the robot's group per robot.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.batch.arguments import MUJOCO_ENGINES, checked_arguments, checked_controllers
from twir_mj.batch.fleet import ArrayFleet
from twir_mj.batch.single import fast_path_reason
from twir_mj.sim.tables import BLOCK_PERIODS
from twir_mj.controllers.batched import PerRobotControllers, batch_controller
from twir_mj.controllers.paper import Controller
from twir_mj.plants.api import check_plant_conditions
from twir_mj.scenario.schema import Scenario
from twir_mj.sim.environment import Environment
from twir_mj.sim.fleets import EnvironmentFleet
from twir_mj.sim.loop import SimResult, run_result, simulate
from twir_mj.sim.period import Log, Loop
from twir_mj.sim.robot import nominal_params, scenario_controller

__all__ = ["BLOCK_PERIODS", "MUJOCO_ENGINES", "fast_path_reason", "simulate_batch", "array_groups"]

Rows = NDArray[np.intp]


def simulate_batch(
    scenarios: Sequence[Scenario],
    plant: str = "mujoco",
    *,
    threads: int = 2,
    progress: Callable[[int, int], None] | None = None,
    mujoco_engine: str = "batch",
    controllers: Sequence[Controller | None] | None = None,
) -> list[SimResult]:
    """Run every scenario on `plant` ("mujoco" or "analytic") in lockstep; the results in order,
    each equal to `simulate(scenario, plant)`'s (see the module docstring).

    Args:
        scenarios: validated scenarios (any mix).
        plant: plant name.
        threads: threads stepping the MuJoCo robots (the calling one included).
        progress: called as progress(done_periods, total_periods) every 500 periods.
        mujoco_engine: "batch" (`mujoco.batch.Batch`) or "pool" (the previous engine, one MjData
            per robot on a Python thread pool); the same results bit for bit.
        controllers: None, or per scenario a controller object to run instead of the one the
            scenario names (None: the scenario's; its built-in kinds keep the vectorised laws). A
            given object is stepped on its own (`PerRobotControllers.of`), as `simulate(...,
            controller=...)` would; the result's scenario still names the scenario's controller.

    Raises:
        TypeError: an argument of the wrong type (a scenario that is not a `Scenario`: its index
            and type are named), before anything is built.
        UsageError: an unknown plant or engine, or threads < 1.
        ScenarioError: a condition the plant cannot represent (before anything runs), as simulate.
    """
    scenarios = checked_arguments(scenarios, plant, threads, progress, mujoco_engine)
    given = checked_controllers(controllers, len(scenarios))
    if not scenarios:
        return []
    for sc in scenarios:  # every robot, fast path included, before anything is built (as Environment)
        check_plant_conditions(sc, plant)
    slow = [i for i, sc in enumerate(scenarios) if fast_path_reason(sc)]
    slow_set = set(slow)
    fast = [i for i in range(len(scenarios)) if i not in slow_set]
    envs = [Environment(scenarios[i], plant) for i in slow]  # raises ScenarioError here, as simulate
    start = time.perf_counter()
    loops: list[Loop] = []
    # As run_loop: a robot that diverges overflows on the way, which its status says; numpy's
    # RuntimeWarnings would only say it again, on stderr (once around the whole loop).
    with np.errstate(over="ignore", invalid="ignore"):
        arrays = ArrayFleet([scenarios[i] for i in fast], plant, threads, mujoco_engine) if fast else None
        try:
            if arrays is not None:
                loops.append(Loop(arrays, array_groups([scenarios[i] for i in fast], [given[i] for i in fast]), arrays.new_log()))
            if envs:
                fleet = EnvironmentFleet(envs)
                fleet.reset(range(len(envs)), [None] * len(envs))
                ctrls = [scenario_controller(scenarios[i]) if given[i] is None else given[i] for i in slow]
                groups = [(PerRobotControllers.of([c]), np.array([j], dtype=np.intp)) for j, c in enumerate(ctrls)]
                loops.append(Loop(fleet, groups, Log(int(fleet.n_rows.max()), len(envs))))
            for loop in loops:
                loop.start()
            R = max(int(loop.fleet.n_rows.max()) for loop in loops)
            running, k = list(loops), 0
            while running:
                running = [loop for loop in running if loop.step()]
                if progress is not None and (k % 500 == 0 or k == R - 1):
                    progress(k + 1, R)
                k += 1
        finally:
            if arrays is not None:
                arrays.close()
    wall = (time.perf_counter() - start) / len(scenarios)
    results: list[SimResult | None] = [None] * len(scenarios)
    if envs:
        loop = loops[-1]
        for j, i in enumerate(slow):
            env, last = envs[j], int(loop.last[j])
            results[i] = run_result(scenarios[i], env.plant_name, env.times, loop.log.arrays(j, slice(0, env.n_periods + 1)),
                                    loop.log.compute[:, j], last, loop.status[j], loop.reason[j], wall, env.traction)
    if arrays is not None:
        loop = loops[0]
        for j, i in enumerate(fast):
            if loop.rerun[j]:
                results[i] = simulate(scenarios[i], plant, controller=given[i])
            else:
                results[i] = arrays.result(j, loop.log, int(loop.last[j]), loop.status[j], loop.reason[j], wall)
    return [r for r in results if r is not None]


def array_groups(scenarios: Sequence[Scenario], given: Sequence[Controller | None]) -> list[tuple[Any, Rows]]:
    """The controller groups of the array fleet's robots: one per controller spec, control period
    and nominal robot (vectorised where `batch_controller` can); a given controller object is a
    group of its own robot (`PerRobotControllers.of`)."""
    keyed: dict[tuple[Any, ...], list[int]] = {}
    for i, sc in enumerate(scenarios):
        key = ("given", i) if given[i] is not None else (sc.controller.model_dump_json(), sc.control_period, nominal_params(sc))
        keyed.setdefault(key, []).append(i)
    groups: list[tuple[Any, Rows]] = []
    for members in keyed.values():
        first, obj = scenarios[members[0]], given[members[0]]
        ctrl = PerRobotControllers.of([obj]) if obj is not None else batch_controller(
            first.controller, first.control_period, len(members), nominal_params(first))
        groups.append((ctrl, np.array(members, dtype=np.intp)))
    return groups
