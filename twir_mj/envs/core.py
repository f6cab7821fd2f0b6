"""The engines of the Gymnasium environments: `RobotBatch` (n robots stepped together,
`BalanceVectorEnv` and `twir view`) and `Robot` (a RobotBatch of one, `BalanceEnv`).

The robots are `twir_mj.sim.environment.Environment`s (each robot's plant, reference, disturbances,
sensor, actuator and timed events) in a `sim.fleets.EnvironmentFleet`, and the control period is
`sim.period.Loop`'s, the one `simulate` and `simulate_batch` run: `decide` (the termination
rule's state checks, the controller on the robots whose state is finite, the ended robots and
why) and `act` (actuator, `note_applied`). The period is cut where the action enters: `reset`
and every `step` end with `decide` at the instant observed (so d̂_k and the base torque u_k come
with the observation); the next `step` makes the command from the action, then `act`, the
plants' advance and `decide` again. With the residual at zero an episode is therefore
`simulate`'s run bit for bit (tests/test_envs.py, tests/test_log_digests.py). What is the gym's
own stays here: the torques from the actions, the reward, slip and traction, truncation.

`RobotBatch` runs the scenario's controller on (n, …) arrays (`controllers.batched`); `Robot`
gives it the scenario's own controller object, as `simulate` steps it.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from twir_mj.sim.environment import Environment, Observation
from twir_mj.sim.fleets import EnvironmentFleet
from twir_mj.sim.period import BatchController, Index, Log, Loop, index_of
from twir_mj.sim.termination import DIVERGED, FELL
from twir_mj.sim.robot import nominal_params, scenario_controller
from twir_mj.controllers.batched import PerRobotControllers, batch_controller
from twir_mj.envs.contact import SlipTracker, traction_ratio
from twir_mj.envs.initial import InitNoise, episode_scenario
from twir_mj.envs.spaces import REWARD_FALL, REWARD_TERMS, RewardWeights, observations, period_cost_and_terms, torques
from twir_mj.errors import UsageError
from twir_mj.scenario.schema import Scenario
from twir_mj.model.state import NU, NX

__all__ = ["Robot", "RobotBatch", "INFO_KEYS"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]
NORMAL = 0
"""Column of the normal force in a plant's contact_forces() (2 wheels × (normal, |tangential|))."""

INFO_KEYS = (
    "t",
    "x_true",
    "x_ref",
    "d_true",
    "d_hat",
    "u_base",
    "u_applied",
    "f_push",
    "pos_xy",
    "traction",
    "wheel_load",
    "slip",
    "fell",
    "diverged",
    *REWARD_TERMS,
)
"""Keys of every `info` (reset and step), each at the instant of the observation it comes with
(the reward's terms: of the step that led to it; zeros at reset)."""


class RobotBatch:
    """n robots of `scenario` on `plant` ("mujoco" or "analytic"), stepped together.

    Args:
        scenario: the validated scenario.
        plant: "mujoco" (traction from its contact forces) or "analytic".
        n: number of robots.
        residual: actions correct the scenario's controller (True) or are the torques (False).
        scale: full-scale torque of an action [N·m] (max_torque or residual_scale).
        weights: the reward's weights and fall penalty.
        action_repeat: control periods an action is held for (the controller runs every period).
        threads: advance the robots' plants on this many threads (0: in the calling thread).
        init_noise: the start's distribution around the scenario's x0 (`envs.initial`); None:
            the scenario's x0 exactly (as `simulate`).
        controller: the robots' controller on arrays (default: `batch_controller` of the
            scenario's; `Robot` gives the scenario's own object, as `simulate` steps it).
    """

    def __init__(
        self,
        scenario: Scenario,
        plant: str,
        n: int,
        *,
        residual: bool,
        scale: float,
        weights: RewardWeights,
        action_repeat: int = 1,
        threads: int = 0,
        init_noise: InitNoise | None = None,
        controller: BatchController | None = None,
    ) -> None:
        _check_arguments(plant, scale, action_repeat)
        if not (isinstance(n, int) and n >= 1):
            raise UsageError(f"num_envs: expected a positive integer (got {n!r})")
        self.scenario, self.plant_name, self.n = scenario, plant, n
        self.residual, self.scale, self.weights, self.action_repeat = residual, float(scale), weights, action_repeat
        self.envs = [Environment(scenario, plant) for _ in range(n)]
        self._contact_forces = [env.plant.contact_forces if env.plant.measures_contact else None for env in self.envs]
        self.Ts = scenario.control_period
        self.n_periods = scenario.steps
        self.controller = controller if controller is not None else batch_controller(scenario.controller, self.Ts, n, nominal_params(scenario))
        self.slip_tracker = SlipTracker(n)
        self.init_noise = init_noise
        self.threads = threads
        self._pool = ThreadPoolExecutor(threads) if threads > 0 else None
        # the one control period (sim.period) on the robots' environments; its log holds the
        # current instant of every robot (row 0), which the arrays below view
        self.fleet = EnvironmentFleet(self.envs, self._pool)
        self.log = Log(1, n)
        self.loop = Loop(self.fleet, [(self.controller, np.arange(n, dtype=np.intp))], self.log, ring=True)
        self._bind()
        self.k = np.zeros(n, dtype=np.intp)
        self.t = np.zeros(n)
        self.obs_x, self.obs_ref = np.zeros((n, NX)), np.zeros((n, NX))  # the last finite sensed state and its reference
        self.traction = np.zeros((n, NU))
        self.wheel_load = np.zeros((n, NU))  # normal force per wheel [N]
        self.has_traction = self._contact_forces[0] is not None
        """The MuJoCo plant measures its contact forces; the analytic one (no contact model) does not."""
        self.slip = np.zeros(n)
        self.fell = np.zeros(n, dtype=bool)
        self.diverged = np.zeros(n, dtype=bool)
        self.reason = [""] * n
        self.reward_terms = np.zeros((n, len(REWARD_TERMS)))
        """Each robot's reward of its last step, term by term (spaces.REWARD_TERMS)."""

    def _bind(self) -> None:
        """The (n, …) arrays of the current instant: views of the loop's one-row log."""
        now = self.log
        self.x, self.x_true, self.x_ref, self.dx_ref = now.x[0], now.x_true[0], now.x_ref[0], now.dx_ref[0]
        self.d_true, self.d_hat, self.u_base, self.u_applied = now.d_true[0], now.d_hat[0], now.u[0], now.u_applied[0]
        self.f_push, self.pos_xy = now.f_push[0], now.pos_xy[0]

    _VIEWS = ("x", "x_true", "x_ref", "dx_ref", "d_true", "d_hat", "u_base", "u_applied", "f_push", "pos_xy")

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: all but the thread pool (made anew for the copy) and the
        views of the log (bound anew: a copied view would no longer see the log)."""
        state = {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}
        state["_pool"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind()
        if self.threads > 0:
            self._pool = ThreadPoolExecutor(self.threads)
        self.fleet.pool = self._pool

    # ----------------------------------------------------------------------------------------
    def reset(self, rows: Rows, seeds: Sequence[int | None], init_noise: InitNoise | None = None) -> None:
        """Start robots `rows` (sorted, distinct) anew, their sensor noise drawn from
        default_rng(seed) (None: the scenario's seed, as `twir run`) and their start from
        init_rng(seed) (`envs.initial`, with `init_noise`, else the batch's own). A robot whose
        state or first torque is not finite starts `diverged`, as `simulate` ends such a run."""
        rows = np.asarray(rows, dtype=np.intp)
        ix = index_of(rows, self.n)
        noise = self.init_noise if init_noise is None else init_noise
        for i, seed in zip(rows.tolist(), seeds):
            self.envs[i].scenario = episode_scenario(self.scenario, noise, seed)
        self.fleet.reset(rows.tolist(), seeds)
        self._observe(rows, ix)
        self.u_applied[ix] = 0.0
        self.reward_terms[ix] = 0.0
        self.slip[ix] = 0.0
        self.fell[ix] = False
        self.diverged[ix] = False
        for i in rows.tolist():
            self.reason[i] = ""
        self.loop.restart(rows)
        self.slip_tracker.reset(ix, self.x_true[ix], self.pos_xy[ix])
        self.controller.reset(rows, self.x[ix])
        _, stop, _ = self.loop.decide(0, rows, ix, self.t[ix])
        for i in rows[stop].tolist():  # a fall at t_0 is the first step's to find
            if self.loop.status[i] == DIVERGED:
                self.diverged[i], self.reason[i] = True, self.loop.reason[i]
        self._measure_traction(rows, ix)

    def step(self, rows: Rows, actions: Array) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
        """Hold actions (len(rows), 2) for `action_repeat` periods on robots `rows` (sorted,
        distinct, none of them ended): per period the action makes the command, then the loop's
        act, the plants' advance, and the loop's decide at the next instant (`sim.period`).
        Returns their rewards, terminations and truncations."""
        rows = np.asarray(rows, dtype=np.intp)
        m = len(rows)
        actions = np.asarray(actions, dtype=np.float64).reshape(m, NU)
        if not np.isfinite(actions).all():
            raise ValueError(f"actions must be finite (got {actions.tolist()})")
        reward = np.zeros(m)
        terms = np.zeros((m, len(REWARD_TERMS)))
        terminated = np.zeros(m, dtype=bool)
        truncated = np.zeros(m, dtype=bool)
        live = np.arange(m)  # positions in `rows` still running
        loop, status = self.loop, self.loop.status
        robots, ix, at = rows, index_of(rows, self.n), slice(0, m)
        for _ in range(self.action_repeat):
            u = torques(actions[at], self.residual, self.scale, self.u_base[ix])
            u_applied = loop.act(0, robots, ix, u)
            self.fleet.advance(0, robots, ix, u_applied)
            self._observe(robots, ix)
            x_true = self.x_true[ix]
            self.slip[ix] = self.slip_tracker.update(ix, x_true, self.pos_xy[ix])
            _, ended, ok = loop.decide(0, robots, ix, self.t[ix])
            for j in np.flatnonzero(ended).tolist():
                i = int(robots[j])
                self.reason[i] = loop.reason[i]
                self.diverged[i] = status[i] == DIVERGED
                self.fell[i] = status[i] == FELL
            e = x_true - self.x_ref[ix]
            cost, parts = period_cost_and_terms(e, u_applied, self.weights, self.Ts)
            reward[at] = reward[at] - np.where(ok, cost, 0.0) - np.where(ended, self.weights.fall_penalty, 0.0)
            terms[at, :REWARD_FALL] = terms[at, :REWARD_FALL] - np.where(ok[:, None], parts, 0.0)
            terms[at, REWARD_FALL] = terms[at, REWARD_FALL] - np.where(ended, self.weights.fall_penalty, 0.0)
            terminated[at] = ended
            truncated[at] = ~ended & (self.k[ix] >= self.n_periods)
            still = ~(ended | truncated[at])
            if still.all():
                continue
            self._measure_traction(robots[~still], index_of(robots[~still], self.n))  # their last instant
            live = live[still]
            if not len(live):
                break
            robots, at = rows[live], index_of(live, m)
            ix = index_of(robots, self.n)
        else:
            self._measure_traction(robots, ix)
        self.reward_terms[index_of(rows, self.n)] = terms
        return reward, terminated, truncated

    # ----------------------------------------------------------------------------------------
    def observation(self, rows: Rows) -> Array:
        """(len(rows), 14) observations (spaces.OBS_NAMES); a diverged robot shows its last finite one."""
        return observations(self.obs_x[rows], self.obs_ref[rows], self.d_hat[rows])

    def info(self, i: int) -> dict[str, Any]:
        """Robot i's info (INFO_KEYS), fresh copies."""
        return {
            "t": float(self.t[i]),
            "x_true": self.x_true[i].copy(),
            "x_ref": self.x_ref[i].copy(),
            "d_true": self.d_true[i].copy(),
            "d_hat": self.d_hat[i].copy(),
            "u_base": self.u_base[i].copy(),
            "u_applied": self.u_applied[i].copy(),
            "f_push": self.f_push[i].copy(),
            "pos_xy": self.pos_xy[i].copy(),
            "traction": self.traction[i].copy() if self.has_traction else None,
            "wheel_load": self.wheel_load[i].copy() if self.has_traction else None,
            "slip": float(self.slip[i]),
            "fell": bool(self.fell[i]),
            "diverged": bool(self.diverged[i]),
            **{name: float(v) for name, v in zip(REWARD_TERMS, self.reward_terms[i].tolist())},
        }

    def infos(self, rows: Rows) -> dict[str, Array]:
        """The infos of robots `rows` as (len(rows), …) arrays (copies), keyed as INFO_KEYS."""
        return {
            "t": self.t[rows],
            "x_true": self.x_true[rows],
            "x_ref": self.x_ref[rows],
            "d_true": self.d_true[rows],
            "d_hat": self.d_hat[rows],
            "u_base": self.u_base[rows],
            "u_applied": self.u_applied[rows],
            "f_push": self.f_push[rows],
            "pos_xy": self.pos_xy[rows],
            "traction": self.traction[rows] if self.has_traction else np.full(len(rows), None, dtype=object),
            "wheel_load": self.wheel_load[rows] if self.has_traction else np.full(len(rows), None, dtype=object),
            "slip": self.slip[rows],
            "fell": self.fell[rows],
            "diverged": self.diverged[rows],
            **{name: self.reward_terms[rows, j] for j, name in enumerate(REWARD_TERMS)},
        }

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = self.fleet.pool = None

    # ----------------------------------------------------------------------------------------
    def _observe(self, robots: Rows, ix: Index) -> None:
        """The robots' current observations into the log's row (the arrays above), their instant,
        and the last finite sensed state and reference (what a diverged robot keeps showing)."""
        self.fleet.observe(0, robots, ix, self.log)
        obs = self.fleet.obs
        self.k[ix] = [obs[i].k for i in robots.tolist()]  # type: ignore[union-attr]
        self.t[ix] = [obs[i].t for i in robots.tolist()]  # type: ignore[union-attr]
        x, x_ref = self.x[ix], self.x_ref[ix]
        finite = np.isfinite(x).all(axis=1)
        if finite.all():
            self.obs_x[ix], self.obs_ref[ix] = x, x_ref
        else:
            self.obs_x[robots[finite]], self.obs_ref[robots[finite]] = x[finite], x_ref[finite]

    def _measure_traction(self, robots: Rows, ix: Index) -> None:
        """Traction of robots `robots` at their current instant (the plant's last contact forces)."""
        if self.has_traction:
            forces = np.array([self._contact_forces[i]() for i in robots])  # (m, 2 wheels, normal/tangential)
            self.traction[ix] = traction_ratio(forces)
            self.wheel_load[ix] = forces[..., NORMAL]


def _check_arguments(plant: str, scale: float, action_repeat: int) -> None:
    if plant not in ("mujoco", "analytic"):
        raise UsageError(f"plant: expected mujoco or analytic (got {plant!r})")
    if not (isinstance(action_repeat, int) and action_repeat >= 1):
        raise UsageError(f"action_repeat: expected a positive integer (got {action_repeat!r})")
    if not (math.isfinite(scale) and scale > 0):
        raise UsageError(f"action scale: expected a positive number of N·m (got {scale!r})")


_ONE = slice(0, 1)


class Robot:
    """One robot (`BalanceEnv`'s engine) on the scenario's own controller object (the one
    `simulate` builds): the same control period as RobotBatch's, through the Loop's scalar path
    (`Loop.decide_one`/`act_one`, as `simulate`'s `step_one`) on the environment's observations
    as they come, with the gym's bookkeeping on (1, …) arrays through the same functions, so
    that robot i of a RobotBatch equals a Robot bit for bit (tests/test_envs.py) at about half
    the cost of a batch of one. Arguments as RobotBatch's (without n and threads)."""

    def __init__(
        self,
        scenario: Scenario,
        plant: str,
        *,
        residual: bool,
        scale: float,
        weights: RewardWeights,
        action_repeat: int = 1,
        init_noise: InitNoise | None = None,
    ) -> None:
        _check_arguments(plant, scale, action_repeat)
        self.scenario, self.plant_name = scenario, plant
        self.residual, self.scale, self.weights, self.action_repeat = residual, float(scale), weights, action_repeat
        self.env = Environment(scenario, plant)
        self.init_noise, self.Ts, self.n_periods = init_noise, scenario.control_period, scenario.steps
        self.controller = scenario_controller(scenario)
        self.fleet = EnvironmentFleet([self.env])
        self.loop = Loop(self.fleet, [(PerRobotControllers.of([self.controller]), np.zeros(1, dtype=np.intp))], Log(1, 1), ring=True)
        self._contact_forces = self.env.plant.contact_forces if self.env.plant.measures_contact else None
        self.has_traction = self._contact_forces is not None
        self.slip_tracker = SlipTracker(1)
        self.traction = np.zeros(NU)
        self.wheel_load = np.zeros(NU)  # normal force per wheel [N]
        self.u_base, self.u_applied, self.d_hat = np.zeros(NU), np.zeros(NU), np.zeros(NU)
        self.slip, self.fell, self.diverged, self.reason = 0.0, False, False, ""
        self.reward_terms = np.zeros(len(REWARD_TERMS))
        """The reward of the last step, term by term (spaces.REWARD_TERMS)."""
        self._shown: tuple[Array, Array] = (np.zeros(NX), np.zeros(NX))  # last finite x and x_d

    @property
    def obs(self) -> Observation | None:
        """The environment's last observation."""
        return self.fleet.obs[0]

    def reset(self, seed: int | None, init_noise: InitNoise | None = None) -> None:
        """Start anew: sensor noise from default_rng(seed) (None: the scenario's seed), the start
        from init_rng(seed) (`envs.initial`, with `init_noise`, else the robot's own). A state or
        first torque that is not finite starts `diverged`, as `simulate` ends such a run."""
        noise = self.init_noise if init_noise is None else init_noise
        self.env.scenario = episode_scenario(self.scenario, noise, seed)
        self.fleet.reset([0], [seed])
        obs = self.fleet.obs[0]
        assert obs is not None
        self._shown = (obs.x, obs.ref.x)
        self.u_applied = np.zeros(NU)
        self.reward_terms = np.zeros(len(REWARD_TERMS))
        self.slip, self.fell, self.diverged, self.reason = 0.0, False, False, ""
        self.loop.restart(_ROW0)
        self.slip_tracker.reset(_ONE, obs.x_true[None], obs.pos_xy[None])
        self.controller.reset(obs.x)
        self._decide(obs)
        if self.loop.status[0] == DIVERGED:  # a fall at t_0 is the first step's to find
            self.diverged, self.reason = True, self.loop.reason[0]
        self._measure_traction()

    def step(self, action: Array) -> tuple[float, bool, bool]:
        """Hold `action` (2,) for `action_repeat` periods: reward, terminated, truncated (per
        period: the command from the action, the loop's act_one, the advance, decide_one)."""
        a = np.asarray(action, dtype=np.float64).reshape(1, NU)
        if not np.isfinite(a).all():
            raise ValueError(f"actions must be finite (got {a.tolist()})")
        env, controller, loop, fleet = self.env, self.controller, self.loop, self.fleet
        reward, terminated, truncated = 0.0, False, False
        terms = np.zeros(len(REWARD_TERMS))
        for _ in range(self.action_repeat):
            u = torques(a, self.residual, self.scale, self.u_base[None])[0]
            u_applied = self.u_applied = loop.act_one(env, controller, u)
            obs = fleet.obs[0] = env.advance(u_applied)
            if np.isfinite(obs.x).all():
                self._shown = (obs.x, obs.ref.x)
            self.slip = float(self.slip_tracker.update(_ONE, obs.x_true[None], obs.pos_xy[None])[0])
            ok, ended = self._decide(obs)
            if ended:
                status = loop.status[0]
                self.reason, self.diverged, self.fell = loop.reason[0], status == DIVERGED, status == FELL
            e, u_held = (obs.x_true - obs.ref.x)[None], np.asarray(u_applied, dtype=np.float64)[None]
            costs, parts = period_cost_and_terms(e, u_held, self.weights, self.Ts)
            reward = reward - (costs[0] if ok else 0.0) - (self.weights.fall_penalty if ended else 0.0)
            if ok:
                terms[:REWARD_FALL] = terms[:REWARD_FALL] - parts[0]
            if ended:
                terms[REWARD_FALL] = terms[REWARD_FALL] - self.weights.fall_penalty
            terminated = ended
            truncated = not ended and obs.k >= self.n_periods
            if terminated or truncated:
                break
        self._measure_traction()
        self.reward_terms = terms
        return float(reward), terminated, truncated

    def observation(self) -> Array:
        x, x_ref = self._shown
        return observations(x[None], x_ref[None], self.d_hat[None])[0]

    def info(self) -> dict[str, Any]:
        obs = self.obs
        assert obs is not None
        return {
            "t": float(obs.t),
            "x_true": obs.x_true.copy(),
            "x_ref": obs.ref.x.copy(),
            "d_true": obs.d_true.copy(),
            "d_hat": np.array(self.d_hat, dtype=np.float64),
            "u_base": np.array(self.u_base, dtype=np.float64),
            "u_applied": np.array(self.u_applied, dtype=np.float64),
            "f_push": obs.f_push.copy(),
            "pos_xy": obs.pos_xy.copy(),
            "traction": self.traction.copy() if self.has_traction else None,
            "wheel_load": self.wheel_load.copy() if self.has_traction else None,
            "slip": self.slip,
            "fell": self.fell,
            "diverged": self.diverged,
            **{name: float(v) for name, v in zip(REWARD_TERMS, self.reward_terms.tolist())},
        }

    def close(self) -> None:
        """Nothing to release."""

    def _decide(self, obs: Observation) -> tuple[bool, bool]:
        """The loop's decide_one at `obs`: (whether the controller ran, whether the robot stops);
        u_base and d̂ are the controller's where it ran."""
        u, stop = self.loop.decide_one(self.env, self.controller, obs)
        if u is None:
            return False, stop
        self.u_base, self.d_hat = u, self.controller.d_hat
        return True, stop

    def _measure_traction(self) -> None:
        if self._contact_forces is not None:
            forces = self._contact_forces()
            self.traction = traction_ratio(forces)
            self.wheel_load = forces[..., NORMAL].copy()


_ROW0 = np.zeros(1, dtype=np.intp)
