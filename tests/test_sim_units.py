"""The closed loop `twir_mj.sim.loop` at unit level: `run_loop` on a stub environment and a stub
controller whose every value is a known function of the row index k, so each logged row, each
call and each termination branch is checked against values written out here by hand; then
`simulate` on a few periods of each plant (what it copies out of the loop into a SimResult).
"""

from __future__ import annotations

import numpy as np
import pytest

from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.controllers.paper import RefSample
from twir_mj.sim.environment import Observation, Termination
from twir_mj.model.params import PAPER
from twir_mj.scenario.schema import parse_scenario
from twir_mj.sim.loop import SimResult, run_loop, simulate
from twir_mj.model.state import S

TS = 0.01  # [s] the stub's control period


def obs_at(k: int) -> Observation:
    """What the stub environment observes at t_k: every entry a distinct function of k."""
    return Observation(
        k=k,
        t=k * TS,
        x=np.arange(6.0) + 10 * k,
        x_true=np.arange(6.0) + 100 * k,
        ref=RefSample(np.full(6, -1.0 * k), np.full(6, 2.0 * k)),
        d_true=np.array([k, -k], float),
        f_push=np.array([3.0 * k, 4.0 * k]),
        pos_xy=np.array([5.0 * k, 6.0 * k]),
    )


class StubEnv:
    """An Environment with n_periods periods; ends the run at row `end_at` with `ending`."""

    control_period = TS

    def __init__(self, n_periods: int, end_at: int | None = None, ending: str = "fell") -> None:
        self.n_periods = n_periods
        self.end_at, self.ending = end_at, ending
        self.seeds: list = []
        self.actuated: list[np.ndarray] = []
        self.advanced: list[np.ndarray] = []
        self._k = 0

    def reset(self, seed=None) -> Observation:
        self.seeds.append(seed)
        self._k = 0
        return obs_at(0)

    def termination(self, obs: Observation) -> Termination | None:
        if obs.k == self.end_at:
            return Termination(self.ending, f"{self.ending} at row {obs.k}")  # type: ignore[arg-type]
        return None

    def actuate(self, u: np.ndarray) -> np.ndarray:
        self.actuated.append(np.array(u))
        return 0.5 * np.asarray(u)  # a stand-in actuator: half of the command

    def advance(self, u_applied: np.ndarray) -> Observation:
        self.advanced.append(np.array(u_applied))
        self._k += 1
        return obs_at(self._k)


class StubController:
    """u_k = (t_k · 100, x_k[0]); d̂ = (0.5 k, 0.25 k) once stepped at row k; records its calls."""

    name = "stub"

    def __init__(self, nan_at: int | None = None) -> None:
        self.nan_at = nan_at
        self.d_hat = np.zeros(2)
        self.resets: list[np.ndarray] = []
        self.steps: list[float] = []
        self.applied: list[np.ndarray] = []

    def reset(self, x0: np.ndarray) -> None:
        self.resets.append(np.array(x0))

    def step(self, t: float, x: np.ndarray, ref: RefSample) -> np.ndarray:
        k = round(t / TS)
        self.steps.append(t)
        self.d_hat = np.array([0.5 * k, 0.25 * k])
        if k == self.nan_at:
            return np.array([np.nan, 1.0])
        return np.array([100.0 * t, x[0]])

    def note_applied(self, u_applied: np.ndarray) -> None:
        self.applied.append(np.array(u_applied))


def test_a_completed_run_logs_every_row_from_both_sides() -> None:
    env, ctrl = StubEnv(4), StubController()
    log, last, status, reason = run_loop(env, ctrl, seed=7)
    assert (last, status, reason) == (4, "completed", "")
    assert env.seeds == [7]
    assert len(ctrl.resets) == 1 and np.array_equal(ctrl.resets[0], obs_at(0).x)
    assert log.n_rows == 5
    for k in range(5):
        o = obs_at(k)
        for name, want in (
            ("x", o.x), ("x_true", o.x_true), ("x_ref", o.ref.x), ("dx_ref", o.ref.dx),
            ("d_true", o.d_true), ("f_push", o.f_push), ("pos_xy", o.pos_xy),
        ):
            np.testing.assert_array_equal(getattr(log, name)[k], want, err_msg=f"{name}[{k}]")
        np.testing.assert_array_equal(log.u[k], [k, 10 * k])  # (100 t_k, x_k[0])
        np.testing.assert_array_equal(log.d_hat[k], [0.5 * k, 0.25 * k])
        np.testing.assert_array_equal(log.u_applied[k], [0.5 * k, 5 * k])
    # Every instant is actuated and reported to the controller, the last one too; the plant is
    # advanced only between instants (N periods for N + 1 rows).
    assert ctrl.steps == [k * TS for k in range(5)]
    assert len(env.actuated) == 5 and len(env.advanced) == 4
    np.testing.assert_array_equal(env.advanced, [[0.5 * k, 5 * k] for k in range(4)])
    assert np.all(log.compute >= 0) and np.all(log.compute < 0.5)  # seconds per step, measured


def test_the_controller_is_told_the_applied_torque() -> None:
    env, ctrl = StubEnv(3), StubController()
    run_loop(env, ctrl)
    np.testing.assert_array_equal(ctrl.applied, [[0.5 * k, 5 * k] for k in range(4)])  # u_applied, not u
    assert env.seeds == [None]


def test_a_fall_logs_the_controllers_row_then_ends_without_advancing() -> None:
    env, ctrl = StubEnv(6, end_at=3, ending="fell"), StubController()
    log, last, status, reason = run_loop(env, ctrl)
    assert (last, status, reason) == (3, "fell", "fell at row 3")
    assert ctrl.steps == [0.0, TS, 2 * TS, 3 * TS]  # stepped at the row of the fall: its u is logged
    np.testing.assert_array_equal(log.u[3], [3, 30])
    np.testing.assert_array_equal(log.d_hat[3], [1.5, 0.75])
    assert len(env.actuated) == 3 and len(env.advanced) == 3  # not actuated at the fall
    np.testing.assert_array_equal(log.u_applied[3], [0, 0])
    # Rows after the end keep their initial values: NaN states, zero everything else.
    assert np.all(np.isnan(log.x[4:])) and np.all(np.isnan(log.x_true[4:]))
    for name in ("x_ref", "dx_ref", "u", "u_applied", "d_true", "d_hat", "f_push", "pos_xy", "compute"):
        assert np.all(getattr(log, name)[4:] == 0), name
    assert log.x.shape == log.x_true.shape == log.x_ref.shape == log.dx_ref.shape == (7, 6)
    assert log.u.shape == log.u_applied.shape == log.d_true.shape == log.d_hat.shape == (7, 2)
    assert log.f_push.shape == log.pos_xy.shape == (7, 2) and log.compute.shape == (7,)


def test_a_divergence_ends_before_the_controller_runs() -> None:
    env, ctrl = StubEnv(6, end_at=2, ending="diverged"), StubController()
    log, last, status, reason = run_loop(env, ctrl)
    assert (last, status, reason) == (2, "diverged", "diverged at row 2")
    assert ctrl.steps == [0.0, TS]  # not stepped on a non-finite state
    np.testing.assert_array_equal(log.x[2], obs_at(2).x)  # the environment's side is logged
    np.testing.assert_array_equal(log.u[2], [0, 0])
    assert len(env.advanced) == 2


def test_a_non_finite_torque_ends_the_run_as_diverged_and_is_not_applied() -> None:
    env, ctrl = StubEnv(6, end_at=None), StubController(nan_at=2)
    log, last, status, reason = run_loop(env, ctrl)
    assert (last, status, reason) == (2, "diverged", f"stub returned a non-finite torque at t = {2 * TS:.6g} s")
    assert np.isnan(log.u[2, 0]) and log.u[2, 1] == 1.0  # logged as returned
    assert len(env.actuated) == 2 and len(env.advanced) == 2


def test_progress_is_reported_every_500_rows_and_at_the_last() -> None:
    calls: list[tuple[int, int]] = []
    _, last, status, _ = run_loop(StubEnv(1000), StubController(), progress=lambda d, n: calls.append((d, n)))
    assert (last, status) == (1000, "completed")
    assert calls == [(1, 1001), (501, 1001), (1001, 1001)]
    calls.clear()
    run_loop(StubEnv(502), StubController(), progress=lambda d, n: calls.append((d, n)))
    assert calls == [(1, 503), (501, 503), (503, 503)]


# simulate: a few periods on each plant ------------------------------------------------------------
def short(**changes):
    base = {
        "duration": 0.005,
        "initial_state": {"theta": 0.05},
        "reference": {"kind": "setpoint"},
        "controller": {"kind": "lqr_dob", "gain": "paper_eq45"},
    }
    return parse_scenario(base | changes, "test_sim_units")


ARRAY_KEYS = {"t", "x", "x_ref", "dx_ref", "u", "d_true", "d_hat", "pos_xy", "x_true", "u_applied", "f_push"}


def test_simulate_copies_the_loop_into_the_result_analytic() -> None:
    r = simulate(short(), "analytic")
    assert r.plant == "analytic" and r.status == "completed" and r.reason == "" and not r.fell
    assert r.t_end == 0.005
    np.testing.assert_array_equal(r.t, [0.0, 0.001, 0.002, 0.003, 0.004, 0.005])
    arrays = r.arrays()
    assert set(arrays) == ARRAY_KEYS  # no wheel_contact on the contact-free plant
    for key in ("t", "x", "x_ref", "dx_ref", "u", "d_true", "d_hat", "pos_xy"):
        assert arrays[key] is getattr(r, key), key
    for key in ("x_true", "u_applied", "f_push"):
        assert arrays[key] is r.logs[key]
    assert len(r.t) == 6 and all(len(a) == 6 for a in arrays.values())
    np.testing.assert_array_equal(r.x, r.logs["x_true"])  # no sensor errors
    np.testing.assert_array_equal(r.u, r.logs["u_applied"])  # no actuator limits
    assert r.x[0, S.THETA] == 0.05 and np.all(r.x_ref == 0) and np.all(r.d_true == 0)
    np.testing.assert_array_equal(r.d_hat[0], [0, 0])  # d̂_0 = 0
    assert not np.array_equal(r.d_hat[1], [0, 0])  # the observer's Euler error from row 1 on
    # u_0 = −K x_0 with eq. (45) as printed: −K[:, θ] · 0.05 = 3.676 · 0.05 on both wheels.
    np.testing.assert_allclose(r.u[0], [3.676 * 0.05, 3.676 * 0.05], rtol=1e-12)
    mean, peak = r.extras["compute_per_step_mean_s"], r.extras["compute_per_step_max_s"]
    assert 0 < mean <= peak < 0.5 and mean < peak  # six measured steps are never all equal
    assert set(r.extras) == {"compute_per_step_mean_s", "compute_per_step_max_s"}
    assert 6 * mean <= r.wall_time < 5  # the loop's wall time holds the six controller steps


def test_simulate_passes_progress_through() -> None:
    calls: list[tuple[int, int]] = []
    simulate(short(), "analytic", progress=lambda d, n: calls.append((d, n)))
    assert calls == [(1, 6), (6, 6)]


def test_simulate_on_a_plant_object_names_it_by_its_class() -> None:
    r = simulate(short(), AnalyticPlant(PAPER))
    assert r.plant == "AnalyticPlant" and r.status == "completed"


def test_simulate_mujoco_logs_the_wheel_contacts_carrying_the_weight() -> None:
    """At rest on a level floor the two wheels' normal forces carry the weight
    (M + 2m) g = 0.825 · 9.81 = 8.093 N: at t_0 (placed at the rest height) and again at 5 ms,
    once the first torque's vertical transient (12 % at 1 ms) has died out, within 1 %."""
    r = simulate(short())  # the default plant is MuJoCo
    assert r.plant == "mujoco"
    wc = r.arrays()["wheel_contact"]
    assert set(r.arrays()) == ARRAY_KEYS | {"wheel_contact"}
    assert wc.shape == (6, 2, 2)
    np.testing.assert_allclose(wc[[0, -1], :, 0].sum(axis=1), 0.825 * 9.81, rtol=0.01)
    assert "compute_per_step_mean_s" in r.extras and len(r.extras) > 2  # the traction figures too


def test_a_run_that_falls_is_cut_at_its_last_row() -> None:
    """A 0.1 m pendulum released at 1.5 rad, no torque, passes π/2 within a few tens of ms."""
    sc = short(
        duration=0.5,
        initial_state={"theta": 1.5},
        controller={"kind": "lqr", "gain": {"K": [[0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]}},
    )
    r = simulate(sc, "analytic")
    assert r.status == "fell" and r.fell and r.reason.startswith("|θ| = ")
    n = round(r.t_end / 1e-3) + 1
    assert 0.005 < r.t_end < 0.2 and len(r.t) == n
    assert all(len(a) == n for a in r.arrays().values())
    assert r.t[-1] == r.t_end and abs(r.x[-1, S.THETA]) > np.pi / 2 and abs(r.x[-2, S.THETA]) <= np.pi / 2
    assert not np.any(np.isnan(r.x))


@pytest.mark.parametrize("status, fell", [("completed", False), ("fell", True), ("diverged", False)])
def test_fell_is_the_status(status: str, fell: bool) -> None:
    z = np.zeros((1, 6))
    r = SimResult(short(), "analytic", np.zeros(1), z, z, z, z[:, :2], z[:, :2], z[:, :2], z[:, :2], status=status)  # type: ignore[arg-type]
    assert r.fell is fell
