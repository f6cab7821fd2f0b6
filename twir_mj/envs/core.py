"""The engines of the Gymnasium environments: `Robot` (one robot, `BalanceEnv`) and `RobotBatch`
(n robots stepped together, `BalanceVectorEnv` and `twir view`).

Both drive `twir_mj.sim.environment.Environment`s (the step-level seam: each robot's plant, reference,
disturbances, sensor, actuator and timed events). `Robot` uses the scenario's own controller
object, as `simulate` does; `RobotBatch` does the rest on (n, …) arrays: the controller
(`batch_control`), the torques from the actions, the reward, the terminations, slip and traction.
Their numbers go through the same functions (`spaces`, `contact`), on (1, …) and (n, …) arrays, so
robot i of a batch is a `Robot` bit for bit — checked in tests/test_envs.py against Gymnasium's
SyncVectorEnv of single environments, so the two implementations check each other.

Each robot follows `twir_mj.sim.loop.run_loop`'s order exactly, so that with the residual at zero an
episode is `simulate`'s run, bit for bit: at every control instant t_k the environment observes;
a diverged robot stops there; otherwise the controller steps on the sensed state (at the instant
it is observed, so that d̂_k and the base torque are known with the observation), and a fallen
robot stops there too; at the next `step` the action makes the command, the actuator turns it
into the applied torque, the controller is told (`note_applied`) and the plant holds it over
[t_k, t_{k+1}).
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from twir_mj.sim.environment import Environment, Observation
from twir_mj.sim.termination import DIVERGED, FELL, non_finite_torque, state_checks
from twir_mj.sim.robot import nominal_params, scenario_controller
from twir_mj.controllers.batched import batch_controller
from twir_mj.envs.contact import SlipTracker, traction_ratio
from twir_mj.envs.initial import InitNoise, episode_scenario
from twir_mj.envs.spaces import REWARD_FALL, REWARD_TERMS, RewardWeights, observations, period_cost_and_terms, torques
from twir_mj.errors import UsageError
from twir_mj.scenario.schema import Scenario
from twir_mj.model.state import NU, NX

__all__ = ["Robot", "RobotBatch", "INFO_KEYS"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]
Index = Union[slice, NDArray[np.intp]]
"""Rows of the batch's arrays: a slice where they are one run, else an index array."""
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
        self.controller = batch_controller(scenario.controller, self.Ts, n, nominal_params(scenario))
        self.slip_tracker = SlipTracker(n)
        self.init_noise = init_noise
        self.threads = threads
        self._pool = ThreadPoolExecutor(threads) if threads > 0 else None
        z2, z6 = (lambda: np.zeros((n, NU))), (lambda: np.zeros((n, NX)))
        self.k = np.zeros(n, dtype=np.intp)
        self.t = np.zeros(n)
        self.x, self.x_true, self.x_ref, self.dx_ref = z6(), z6(), z6(), z6()
        self.obs_x, self.obs_ref = z6(), z6()  # the last finite sensed state and its reference
        self.d_true, self.d_hat, self.u_base, self.u_applied = z2(), z2(), z2(), z2()
        self.f_push, self.pos_xy = z2(), z2()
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
        self._obs: dict[int, Observation] = {}

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: all but the thread pool (made anew for the copy)."""
        state = self.__dict__.copy()
        state["_pool"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self.threads > 0:
            self._pool = ThreadPoolExecutor(self.threads)

    # ----------------------------------------------------------------------------------------
    def reset(self, rows: Rows, seeds: Sequence[int | None], init_noise: InitNoise | None = None) -> None:
        """Start robots `rows` (sorted, distinct) anew, their sensor noise drawn from
        default_rng(seed) (None: the scenario's seed, as `twir run`) and their start from
        init_rng(seed) (`envs.initial`, with `init_noise`, else the batch's own)."""
        rows = np.asarray(rows, dtype=np.intp)
        ix = _index(rows)
        noise = self.init_noise if init_noise is None else init_noise
        observed = []
        for i, seed in zip(rows, seeds):
            env = self.envs[i]
            env.scenario = episode_scenario(self.scenario, noise, seed)
            observed.append(env.reset(seed))
        self._store(rows, ix, observed)
        self.u_applied[ix] = 0.0
        self.reward_terms[ix] = 0.0
        self.slip[ix] = 0.0
        self.fell[ix] = False
        self.diverged[ix] = ~np.isfinite(self.x_true[ix]).all(axis=1)
        for i in rows:
            self.reason[i] = ""
        self.slip_tracker.reset(ix, self.x_true[ix], self.pos_xy[ix])
        self.controller.reset(rows, self.x[ix])
        self._command(rows, ix)
        self._measure_traction(rows, ix)

    def step(self, rows: Rows, actions: Array) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
        """Hold actions (len(rows), 2) for `action_repeat` periods on robots `rows` (sorted,
        distinct, none of them ended). Returns their rewards, terminations and truncations."""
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
        robots, ix, at = rows, _index(rows), slice(0, m)
        for _ in range(self.action_repeat):
            u = torques(actions[at], self.residual, self.scale, self.u_base[ix])
            u_applied = np.array([self.envs[i].actuate(u[j]) for j, i in enumerate(robots)], dtype=np.float64)
            self.u_applied[ix] = u_applied
            self.controller.note_applied(ix, u_applied)
            self._advance(robots, ix, u_applied)
            x_true = self.x_true[ix]
            self.slip[ix] = self.slip_tracker.update(ix, x_true, self.pos_xy[ix])
            # the termination rule on the batch; each robot's environment says why
            finite, fell = state_checks(x_true)
            ended = ~finite | fell
            for j in np.flatnonzero(ended):
                i = robots[j]
                why = self.envs[i].termination(self._obs[i])
                if why is None:  # pragma: no cover - the predicate above is termination's
                    ended[j] = False
                    continue
                self.reason[i] = why.reason
                self.diverged[i] = why.status == DIVERGED
                self.fell[i] = why.status == FELL
            ok = ~self.diverged[ix]
            e = x_true - self.x_ref[ix]
            cost, parts = period_cost_and_terms(e, u_applied, self.weights, self.Ts)
            every = ok.all()
            bad = self._command(robots if every else robots[ok], ix if every else _index(robots[ok]))
            if len(bad):  # the controller returned a non-finite torque: diverged, as in `simulate`
                ended |= np.isin(robots, bad)
                self.diverged[bad] = True
                for i in bad:
                    self.reason[i] = non_finite_torque(self.controller.name, float(self.t[i])).reason
            reward[at] = reward[at] - np.where(ok, cost, 0.0) - np.where(ended, self.weights.fall_penalty, 0.0)
            terms[at, :REWARD_FALL] = terms[at, :REWARD_FALL] - np.where(ok[:, None], parts, 0.0)
            terms[at, REWARD_FALL] = terms[at, REWARD_FALL] - np.where(ended, self.weights.fall_penalty, 0.0)
            terminated[at] = ended
            truncated[at] = ~ended & (self.k[ix] >= self.n_periods)
            still = ~(ended | truncated[at])
            if still.all():
                continue
            self._measure_traction(robots[~still], _index(robots[~still]))  # their last instant
            live = live[still]
            if not len(live):
                break
            robots, at = rows[live], _index(live)
            ix = _index(robots)
        else:
            self._measure_traction(robots, ix)
        self.reward_terms[_index(rows)] = terms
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
            self._pool = None

    # ----------------------------------------------------------------------------------------
    def _store(self, robots: Rows, ix: Index, observed: list[Observation]) -> None:
        """Robots `robots` (indexed by `ix`) observed `observed` (one each): into the (n, …) arrays."""
        for i, obs in zip(robots, observed):
            self._obs[i] = obs
        self.k[ix] = [o.k for o in observed]
        self.t[ix] = [o.t for o in observed]
        six = np.array([(o.x, o.x_true, o.ref.x, o.ref.dx) for o in observed])  # (m, 4, 6)
        two = np.array([(o.d_true, o.f_push, o.pos_xy) for o in observed])  # (m, 3, 2)
        x, x_ref = six[:, 0], six[:, 2]
        self.x[ix], self.x_true[ix], self.x_ref[ix], self.dx_ref[ix] = x, six[:, 1], x_ref, six[:, 3]
        self.d_true[ix], self.f_push[ix], self.pos_xy[ix] = two[:, 0], two[:, 1], two[:, 2]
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

    def _advance(self, robots: Rows, ix: Index, u_applied: Array) -> None:
        envs = self.envs
        if self._pool is None or len(robots) < 2:
            observed = [envs[i].advance(u_applied[j]) for j, i in enumerate(robots)]
        else:
            observed = list(self._pool.map(lambda j: envs[robots[j]].advance(u_applied[j]), range(len(robots))))
        self._store(robots, ix, observed)

    def _command(self, robots: Rows, ix: Index) -> Rows:
        """The controller at the current instant of robots `robots` (indexed by `ix`, none
        diverged): u_base, d̂. Returns the robots whose torque is not finite (as `simulate`, a
        diverged run)."""
        if not len(robots):
            return robots
        u = self.controller.step(ix, self.t[ix], self.x[ix], self.x_ref[ix], self.dx_ref[ix])
        self.u_base[ix] = u
        self.d_hat[ix] = self.controller.d_hat[ix]
        finite = np.isfinite(u).all(axis=1)
        return robots[:0] if finite.all() else robots[~finite]



def _check_arguments(plant: str, scale: float, action_repeat: int) -> None:
    if plant not in ("mujoco", "analytic"):
        raise UsageError(f"plant: expected mujoco or analytic (got {plant!r})")
    if not (isinstance(action_repeat, int) and action_repeat >= 1):
        raise UsageError(f"action_repeat: expected a positive integer (got {action_repeat!r})")
    if not (math.isfinite(scale) and scale > 0):
        raise UsageError(f"action scale: expected a positive number of N·m (got {scale!r})")


_ONE = slice(0, 1)


class Robot:
    """One robot: RobotBatch's steps for a single robot, on the scenario's own controller object
    (the one `simulate` builds) and the environment's observations as they come, with the
    bookkeeping on (1, …) arrays through the same functions, so that robot i of a RobotBatch
    equals a Robot bit for bit (tests/test_envs.py) at about half the cost of a batch of one.
    Arguments as RobotBatch's (without n and threads)."""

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
        self.init_noise = init_noise
        self.Ts = scenario.control_period
        self.n_periods = scenario.steps
        self.controller = scenario_controller(scenario)
        self._contact_forces = self.env.plant.contact_forces if self.env.plant.measures_contact else None
        self.has_traction = self._contact_forces is not None
        self.slip_tracker = SlipTracker(1)
        self.traction = np.zeros(NU)
        self.wheel_load = np.zeros(NU)  # normal force per wheel [N]
        self.u_base, self.u_applied, self.d_hat = np.zeros(NU), np.zeros(NU), np.zeros(NU)
        self.slip, self.fell, self.diverged, self.reason = 0.0, False, False, ""
        self.reward_terms = np.zeros(len(REWARD_TERMS))
        """The reward of the last step, term by term (spaces.REWARD_TERMS)."""
        self.obs: Observation | None = None
        self._shown: tuple[Array, Array] = (np.zeros(NX), np.zeros(NX))  # last finite x and x_d

    def reset(self, seed: int | None, init_noise: InitNoise | None = None) -> None:
        """Start anew: sensor noise from default_rng(seed) (None: the scenario's seed), the start
        from init_rng(seed) (`envs.initial`, with `init_noise`, else the robot's own)."""
        noise = self.init_noise if init_noise is None else init_noise
        self.env.scenario = episode_scenario(self.scenario, noise, seed)
        obs = self.obs = self.env.reset(seed)
        self._shown = (obs.x, obs.ref.x)
        self.u_applied = np.zeros(NU)
        self.reward_terms = np.zeros(len(REWARD_TERMS))
        self.slip, self.fell, self.reason = 0.0, False, ""
        self.diverged = not np.isfinite(obs.x_true).all()
        self.slip_tracker.reset(_ONE, obs.x_true[None], obs.pos_xy[None])
        self.controller.reset(obs.x)
        self._command()
        self._measure_traction()

    def step(self, action: Array) -> tuple[float, bool, bool]:
        """Hold `action` (2,) for `action_repeat` periods: reward, terminated, truncated."""
        a = np.asarray(action, dtype=np.float64).reshape(1, NU)
        if not np.isfinite(a).all():
            raise ValueError(f"actions must be finite (got {a.tolist()})")
        env, controller = self.env, self.controller
        reward, terminated, truncated = 0.0, False, False
        terms = np.zeros(len(REWARD_TERMS))
        for _ in range(self.action_repeat):
            u = torques(a, self.residual, self.scale, self.u_base[None])[0]
            u_applied = self.u_applied = env.actuate(u)
            controller.note_applied(u_applied)
            obs = self.obs = env.advance(u_applied)
            if np.isfinite(obs.x).all():
                self._shown = (obs.x, obs.ref.x)
            self.slip = float(self.slip_tracker.update(_ONE, obs.x_true[None], obs.pos_xy[None])[0])
            why = env.termination(obs)
            ended = why is not None
            if why is not None:
                self.reason, self.diverged, self.fell = why.reason, why.status == DIVERGED, why.status == FELL
            ok = not self.diverged
            e, u_held = (obs.x_true - obs.ref.x)[None], np.asarray(u_applied, dtype=np.float64)[None]
            costs, parts = period_cost_and_terms(e, u_held, self.weights, self.Ts)
            cost = costs[0]
            if ok and not self._command():  # a non-finite torque: diverged, as in `simulate`
                ended = self.diverged = True
                self.reason = non_finite_torque(controller.name, obs.t).reason
            reward = reward - (cost if ok else 0.0) - (self.weights.fall_penalty if ended else 0.0)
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

    def _command(self) -> bool:
        obs = self.obs
        assert obs is not None
        self.u_base = self.controller.step(obs.t, obs.x, obs.ref)
        self.d_hat = self.controller.d_hat
        return bool(np.isfinite(self.u_base).all())

    def _measure_traction(self) -> None:
        if self._contact_forces is not None:
            forces = self._contact_forces()
            self.traction = traction_ratio(forces)
            self.wheel_load = forces[..., NORMAL].copy()

def _index(rows: Rows) -> Index:
    """Sorted distinct rows as an index: a slice when they are one run (basic indexing, no copies)."""
    n = len(rows)
    if n and int(rows[-1]) - int(rows[0]) == n - 1:
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows
