"""The batched engine (`twir_mj.batch.simulate_batch`) against `simulate`, robot by robot.

Eight mixed scenarios per plant, shortened: a perturbed plant with eq. (46) (case 3), the
tracking law on the circle (case 4), a torque step, a push, a robot that falls early (latency),
sensor noise and bias at another control period, a non-vectorised controller kind (pd_cascade)
with a torque limit, and a slope (stepped as its own Environment inside the lockstep loop). Every
log array of every robot equals its single run's bit for bit (`np.array_equal`, NaN = NaN), on
both plants: the batch does the same floating-point operations in the same order, on arrays.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from twir_mj.batch.engine import MUJOCO_ENGINES, fast_path_reason, simulate_batch
from twir_mj.errors import ScenarioError
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import Scenario, load_scenario, shortened, with_changes
from twir_mj.sim.loop import SimResult, simulate


def _shipped(name: str, duration: float, **changes: object) -> Scenario:
    s = shortened(load_scenario(resolve_scenario(name)), duration)
    return with_changes(s, **changes) if changes else s


def _mixed() -> list[Scenario]:
    return [
        _shipped("paper_case3", 0.4),  # perturbed plant, sinusoid d(t), lqr_dob
        _shipped("paper_case4_tracking", 0.3),  # tracking_dob on the circle
        _shipped("step_torque", 1.15),  # step of d at 1 s
        _shipped("push", 1.1),  # 20 N push at 1 s
        _shipped("latency", 0.4),  # falls early (3 periods of latency)
        _shipped("sensor_noise", 0.2, control_period=0.0005),  # noise + bias, another T_s
        _shipped("baselines_case2", 0.3, controller={"kind": "pd_cascade"}, actuator={"torque_limit": 0.5}),
        _shipped("slope", 0.2),  # not on the fast path: its own Environment
    ]


def _assert_equal(batch: SimResult, single: SimResult) -> None:
    name = single.scenario.name
    assert (batch.status, batch.reason, batch.plant, batch.t_end) == (single.status, single.reason, single.plant, single.t_end), name
    a, b = batch.arrays(), single.arrays()
    assert a.keys() == b.keys(), name
    for key in b:
        assert a[key].shape == b[key].shape, (name, key)
        assert np.array_equal(a[key], b[key], equal_nan=True), (name, key, float(np.nanmax(np.abs(a[key] - b[key]))))
    timing = ("compute_per_step_mean_s", "compute_per_step_max_s")
    assert {k: v for k, v in batch.extras.items() if k not in timing} == {
        k: v for k, v in single.extras.items() if k not in timing
    }, name


@pytest.fixture(scope="module", params=["analytic", "mujoco"])
def runs(request: pytest.FixtureRequest) -> tuple[str, list[Scenario], list[SimResult], list[SimResult]]:
    plant = request.param
    scenarios = _mixed()
    return plant, scenarios, simulate_batch(scenarios, plant, threads=2), [simulate(s, plant) for s in scenarios]


def test_each_robot_equals_its_single_run(runs: tuple[str, list[Scenario], list[SimResult], list[SimResult]]) -> None:
    plant, scenarios, batch, singles = runs
    assert len(batch) == len(scenarios)
    for b, s in zip(batch, singles):
        _assert_equal(b, s)
    statuses = [s.status for s in singles]
    assert "fell" in statuses and "completed" in statuses  # the mix has both
    assert singles[4].status == "fell" and len(singles[4].t) < len(singles[0].t)
    if plant == "mujoco":
        assert all("wheel_contact" in b.logs for b in batch)


def test_a_batch_is_deterministic_and_independent_of_its_threads() -> None:
    scenarios = [_shipped("paper_case3", 0.15), _shipped("push", 0.1), _shipped("latency", 0.1)]
    first = simulate_batch(scenarios, "mujoco", threads=2)
    again = simulate_batch(scenarios[::-1], "mujoco", threads=1)[::-1]
    for a, b in zip(first, again):
        _assert_equal(a, b)


def test_a_robot_mujoco_resets_is_rerun_alone_and_both_engines_agree() -> None:
    """A 10⁶ N·m torque step makes MuJoCo reset one robot (a bad-qacc warning): its batch result is
    its single run's (diverged, MuJoCo's words), its neighbours' are theirs, on both MuJoCo engines
    (mujoco.batch.Batch and the previous per-robot pool), with robots of another control period."""
    base = _shipped("paper_case3", 0.12)
    blown = with_changes(base, disturbances=[{"kind": "step", "value": [1e6, -1e6], "t_on": 0.05}])
    scenarios = [base, blown, _shipped("sensor_noise", 0.08, control_period=0.0005)]
    singles = [simulate(s, "mujoco") for s in scenarios]
    assert singles[1].status == "diverged" and singles[1].reason.startswith("MuJoCo: ")
    from twir_mj.plants.api import MUJOCO_ENGINES as DEFINED

    assert MUJOCO_ENGINES is DEFINED  # the batch's name is the plants' one tuple
    for engine in MUJOCO_ENGINES:
        for b, s in zip(simulate_batch(scenarios, "mujoco", threads=2, mujoco_engine=engine), singles):
            _assert_equal(b, s)


def test_same_scenario_many_times_and_seeds() -> None:
    base = _shipped("sensor_noise", 0.1)
    scenarios = [with_changes(base, seed=s) for s in (0, 1, 0)]
    batch = simulate_batch(scenarios, "analytic")
    _assert_equal(batch[0], batch[2])
    assert not np.array_equal(batch[0].x, batch[1].x)
    _assert_equal(batch[1], simulate(scenarios[1], "analytic"))


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_a_non_finite_torque_on_the_fast_path_ends_as_its_single_run(plant: str) -> None:
    """A gain of 1e308 overflows the torque at t_0: diverged in the controller's words (the
    termination rule's third branch), beside a robot that runs on."""
    base = _shipped("paper_case3", 0.05)
    scenarios = [with_changes(base, controller={"kind": k, "gain": {"K": [[1e308] * 6] * 2}}) for k in ("lqr", "lqr_dob")]
    with warnings.catch_warnings():  # the engine silences numpy's overflow warnings itself, as run_loop
        warnings.simplefilter("error", RuntimeWarning)
        batch = simulate_batch([*scenarios, base], plant)
    for b, s in zip(batch, [simulate(sc, plant) for sc in [*scenarios, base]]):
        _assert_equal(b, s)
    assert [b.reason for b in batch] == ["lqr returned a non-finite torque at t = 0 s", "lqr_dob returned a non-finite torque at t = 0 s", ""]


def test_a_condition_the_plant_cannot_represent_is_refused_as_simulate() -> None:
    """A friction written in the scenario on the analytic plant (which never slips) is refused by
    simulate_batch as by simulate, on the fast path too, before any robot runs."""
    base = _shipped("paper_case3", 0.05)
    rough = with_changes(base, plant={"friction": 0.5})
    assert fast_path_reason(rough) == ""
    with pytest.raises(ScenarioError) as single:
        simulate(rough, "analytic")
    calls: list[tuple[int, int]] = []
    with pytest.raises(ScenarioError) as batch:
        simulate_batch([base, rough], "analytic", progress=lambda done, total: calls.append((done, total)))
    assert str(batch.value) == str(single.value) and "plant.friction" in str(batch.value)
    assert calls == []  # refused before anything ran
    _assert_equal(simulate_batch([rough], "mujoco")[0], simulate(rough, "mujoco"))  # the MuJoCo plant slips


def test_what_the_fast_path_leaves_to_an_environment() -> None:
    assert fast_path_reason(_shipped("paper_case3", 0.1)) == ""
    assert fast_path_reason(_shipped("slope", 0.1)) == "environment.slope"
    assert fast_path_reason(_shipped("payload", 0.1)) == "environment.payload"
    assert simulate_batch([], "analytic") == []


def test_given_controller_objects_run_instead_of_the_scenarios() -> None:
    """simulate(controller=…) and simulate_batch(controllers=…) step the object given (here the
    PD baseline on an lqr_dob scenario, with a slow-path robot beside it): each run is the run of
    a scenario naming that controller, while the result's scenario is the one given; robots
    without an object keep their scenario's (vectorised) controller."""
    from twir_mj.errors import UsageError
    from twir_mj.sim.robot import scenario_controller

    base = _shipped("paper_case3", 0.2)
    as_pd = with_changes(base, controller={"kind": "pd_cascade_dob"})
    sloped = with_changes(base, environment={"slope": {"angle": 0.02}})
    want = simulate(as_pd, "analytic")
    got = simulate(base, "analytic", controller=scenario_controller(as_pd))
    assert got.scenario is base and np.array_equal(got.u, want.u) and np.array_equal(got.x, want.x)
    assert not np.array_equal(got.u, simulate(base, "analytic").u)
    given = [scenario_controller(as_pd), None, scenario_controller(as_pd)]
    batch = simulate_batch([base, base, sloped], "analytic", controllers=given)
    _assert_equal(batch[0], got)
    _assert_equal(batch[1], simulate(base, "analytic"))
    _assert_equal(batch[2], simulate(sloped, "analytic", controller=scenario_controller(as_pd)))
    assert [b.scenario for b in batch] == [base, base, sloped]
    with pytest.raises(UsageError, match=r"controllers: expected one per scenario \(2\), or None \(got 1\)"):
        simulate_batch([base, base], "analytic", controllers=[None])


def _hand_listed_reason(scenario: Scenario) -> str:
    """fast_path_reason as it was written by hand before sim.build's table (the reference)."""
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


SHIPPED = sorted(str(p.relative_to(resolve_scenario("paper_case3").parent)) for p in resolve_scenario("paper_case3").parent.rglob("*.yaml")
                 if "sweeps" not in p.parts)


@pytest.mark.parametrize("name", SHIPPED)
def test_fast_path_eligibility_is_derived_from_the_builders_table(name: str) -> None:
    """sim.build.PARTS answers as the hand list did, for every shipped scenario, and for each
    condition the arrays do not model added to a plain one."""
    sc = load_scenario(resolve_scenario("paper_case3").parent / name)
    assert fast_path_reason(sc) == _hand_listed_reason(sc)
    for changes in ({"environment": {"slope": {"angle": 0.01}}}, {"environment": {"payload": {"t": 0.1, "mass": 0.1, "height": 0.1}}},
                    {"actuator": {"motor": {"stall_torque": 1.0, "no_load_speed": 50.0}}}, {"sensor": {"model": "imu"}}):
        changed = with_changes(sc, **changes)
        assert fast_path_reason(changed) == _hand_listed_reason(changed) != ""


def test_every_condition_of_the_schema_is_a_part_of_the_builder() -> None:
    """A condition added to the scenario's environment/sensor/actuator sections without a part
    in sim.build.PARTS would be ignored by the fast path: every such key is listed."""
    from twir_mj.scenario.schema import Scenario as Sc
    from twir_mj.sim.build import PARTS

    keys = {p.key for p in PARTS}
    env_fields = set(Sc.model_fields["environment"].annotation.model_fields)  # type: ignore[union-attr]
    assert {f"environment.{f}" for f in env_fields} <= keys, env_fields
    assert {"sensor.model", "actuator.motor", "sensor", "actuator", "reference", "controller"} <= keys
