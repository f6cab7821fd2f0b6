"""`BalanceEnv`: one robot in one scenario, as a Gymnasium environment.

    import gymnasium, twir_mj.envs
    env = gymnasium.make("twir_mj/Balance-v0", scenario="paper_case3", residual=True)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Any scenario configures it (a shipped scenario's name, a YAML file, a mapping or a `Scenario`):
the plant ("mujoco" or "analytic") and its perturbation, the reference, the disturbances and
pushes, the sensor, the actuator, the timed events, the control period and the duration. One
`step` holds the action for `action_repeat` control periods (default: a 100 Hz policy,
DEFAULT_POLICY_RATE, so 10 periods at T_s = 1 ms), the scenario's controller still running every
period. Observation, action and reward: `twir_mj.envs.spaces` (the module docstring has the
layout, the bounds and the cost). The episode terminates when the robot falls (|θ| > π/2) or the
simulation diverges, and is truncated at the scenario's duration (`episode_steps` steps; the
registered ids' `max_episode_steps` is that number for their default scenario).

`info` (reset and step), at the instant of the observation it comes with:
    t [s], x_true (6), x_ref (6): the true state and the reference;
    d_true (2) [N·m]: the input disturbance d(t) (unknown to the controller);
    d_hat (2) [N·m]: the scenario controller's estimate d̂ (zeros without an observer);
    u_base (2) [N·m]: the scenario controller's torque for the coming period (what a zero
        residual applies);
    u_applied (2) [N·m]: the torque the motors held over the period that just ended (zeros at reset);
    f_push (2) [N], pos_xy (2) [m]: the push on the body and the axle's floor position;
    traction (2), slip [m]: `twir_mj.envs.contact` (traction None on the analytic plant);
    fell, diverged: how the episode ended, if it did;
    reward_x … reward_dpsi, reward_tau_L, reward_tau_R, reward_fall: the reward of the step, term
        by term (spaces.REWARD_TERMS; they sum to it); zeros at reset.

Seeding: `reset(seed=s)` draws the start (x0 + δ, `init_noise`, `twir_mj.envs.initial`) from
init_rng(s) and the sensor noise from numpy's default_rng(s), two independent streams, so the
same seed gives the same episode and two seeds two starts; `reset()` on a fresh environment is
`reset(seed=scenario.seed)`, and later unseeded resets draw their seed from the environment's
`np_random`. `reset(options={"init_noise": …})` sets the start's noise for that episode only.

With `init_noise=0`, `residual=True` and a zero action the episode is the scenario's closed loop:
its rows are `twir run`'s log.npz, bit for bit (tests/test_envs.py), at any `action_repeat`.

The environment pickles and deepcopies (single and vector, both plants); a copy steps as the
original, bit for bit (tests/test_env_conventions.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from twir_mj.envs.core import Robot
from twir_mj.envs.initial import InitNoise, InitNoiseArg, init_noise as make_init_noise
from twir_mj.envs.spaces import (
    DEFAULT_FALL_PENALTY,
    DEFAULT_MAX_TORQUE,
    DEFAULT_RESIDUAL_SCALE,
    RewardWeights,
    action_space,
    observation_space,
    reward_weights,
)
from twir_mj.errors import UsageError
from twir_mj.scenario.schema import Scenario, load_scenario, parse_scenario, shortened

__all__ = [
    "BalanceEnv",
    "DEFAULT_POLICY_RATE",
    "default_action_repeat",
    "episode_steps",
    "load_task_scenario",
    "reset_init_noise",
    "task_settings",
]

Array = NDArray[np.float64]

RENDER_MODES = ("rgb_array",)

DEFAULT_POLICY_RATE = 100.0
"""[Hz] the policy's rate when `action_repeat` is not given: what Gymnasium's MuJoCo tasks run at
(their frame skip gives 20–125 Hz), 10 control periods at the paper's T_s = 1 ms."""

RESET_OPTIONS = ("init_noise",)
"""The keys BalanceEnv.reset's `options` takes."""


def default_action_repeat(control_period: float) -> int:
    """Control periods per policy step for DEFAULT_POLICY_RATE at `control_period` [s] (≥ 1)."""
    return max(1, round(1.0 / (DEFAULT_POLICY_RATE * control_period)))


def episode_steps(n_periods: int, action_repeat: int) -> int:
    """Policy steps of a whole episode of `n_periods` control periods (the last may be shorter)."""
    return -(-n_periods // action_repeat)


def reset_init_noise(options: Mapping[str, Any] | None, allowed: tuple[str, ...], distribution: str) -> InitNoise | None:
    """The start's noise `options` asks for (None: the environment's own); UsageError on a key not in `allowed`."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise UsageError(f"reset: options: expected a dict (got {type(options).__name__})")
    unknown = sorted(str(k) for k in options if k not in allowed)
    if unknown:
        raise UsageError(f"reset: options: unknown keys {unknown}; expected only {', '.join(allowed)}")
    if "init_noise" not in options:
        return None
    return make_init_noise(options["init_noise"], distribution, option="options['init_noise']")


def load_task_scenario(scenario: str | Path | Mapping[str, Any] | Scenario, duration: float | None = None) -> Scenario:
    """A scenario from a shipped scenario's name, a YAML path, a mapping or a Scenario; its first
    `duration` seconds when given. Raises ScenarioError (a bad file or value)."""
    from twir_mj.resources import resolve_scenario

    if isinstance(scenario, Scenario):
        sc = scenario
    elif isinstance(scenario, Mapping):
        sc = parse_scenario(dict(scenario))
    else:
        sc = load_scenario(resolve_scenario(scenario))
    return sc if duration is None else shortened(sc, duration)


def task_settings(
    scenario: Scenario,
    residual: bool,
    max_torque: float | None,
    residual_scale: float,
    reward_weights_: RewardWeights | tuple[Any, Any] | None,
    fall_penalty: float,
) -> tuple[float, RewardWeights]:
    """The action's full scale [N·m] and the reward's weights for a task on `scenario`."""
    if residual:
        scale = residual_scale
    elif max_torque is not None:
        scale = max_torque
    else:
        limit = scenario.actuator.torque_limit
        scale = limit if limit is not None else DEFAULT_MAX_TORQUE
    if reward_weights_ is None:
        weights = reward_weights(scenario.controller, fall_penalty)
    elif isinstance(reward_weights_, RewardWeights):
        weights = reward_weights_
    else:
        Q, R = reward_weights_
        weights = RewardWeights(tuple(Q), tuple(R), fall_penalty)
    return float(scale), weights


class BalanceEnv(gym.Env[Array, Array]):
    """One robot of a scenario as a Gymnasium environment (see the module docstring).

    Args:
        scenario: shipped scenario name, YAML path, mapping or Scenario (default paper_case3).
        plant: "mujoco" or "analytic".
        residual: actions correct the scenario's controller instead of being the torques.
        duration: play only the first `duration` seconds of the scenario.
        action_repeat: control periods one action is held for (default: default_action_repeat,
            a 100 Hz policy; 10 at T_s = 1 ms).
        init_noise: the start's offset from the scenario's x0, drawn at every reset from its
            seed: one scale for all six states, six (state order), or {state name: scale}
            [m, rad, rad, m/s, rad/s, rad/s]; None: initial.DEFAULT_INIT_NOISE; 0: the exact x0.
        init_distribution: "uniform" (δ in ±scale) or "gaussian" (scale = standard deviation).
        max_torque: [N·m] torque of a full action without `residual` (default: the scenario's
            torque limit, else spaces.DEFAULT_MAX_TORQUE).
        residual_scale: [N·m] torque of a full action with `residual`.
        reward_weights: (Q (6), R (2)) diagonals or RewardWeights, instead of the scenario's.
        fall_penalty: subtracted from the reward when the robot falls or the run diverges.
        render_mode: None or "rgb_array" (an H×W×3 frame of the current state).
        width, height, camera: the frames' size [px] and camera ("follow", or one of models/twir.xml).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": DEFAULT_POLICY_RATE}

    def __init__(
        self,
        scenario: str | Path | Mapping[str, Any] | Scenario = "paper_case3",
        plant: str = "mujoco",
        *,
        residual: bool = False,
        duration: float | None = None,
        action_repeat: int | None = None,
        init_noise: InitNoiseArg = None,
        init_distribution: str = "uniform",
        max_torque: float | None = None,
        residual_scale: float = DEFAULT_RESIDUAL_SCALE,
        reward_weights: RewardWeights | tuple[Any, Any] | None = None,
        fall_penalty: float = DEFAULT_FALL_PENALTY,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera: str = "follow",
    ) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise UsageError(f"render_mode: expected None or one of {', '.join(RENDER_MODES)} (got {render_mode!r})")
        if render_mode == "rgb_array":  # before anything imports mujoco: it reads MUJOCO_GL then
            from twir_mj.output.render import select_backend

            select_backend()
        self.scenario = load_task_scenario(scenario, duration)
        self.residual = bool(residual)
        self.scale, self.weights = task_settings(
            self.scenario, self.residual, max_torque, residual_scale, reward_weights, fall_penalty
        )
        if action_repeat is None:
            action_repeat = default_action_repeat(self.scenario.control_period)
        self.init_noise = make_init_noise(init_noise, init_distribution)
        self._robot = Robot(
            self.scenario,
            plant,
            residual=self.residual,
            scale=self.scale,
            weights=self.weights,
            action_repeat=action_repeat,
            init_noise=self.init_noise,
        )
        self.plant = plant
        self.action_repeat = action_repeat
        self.episode_steps = episode_steps(self.scenario.steps, action_repeat)
        """Policy steps of a whole episode (the scenario's duration / (action_repeat T_s), rounded up)."""
        self.observation_space = observation_space()
        self.action_space = action_space()
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / (self.scenario.control_period * action_repeat)}
        self._render_args = (width, height, camera)
        self._view: Any = None
        self._running = False
        self._was_reset = False

    @property
    def environment(self) -> Any:
        """The robot's `twir_mj.sim.environment.Environment` (its plant, reference, conditions)."""
        return self._robot.env

    @property
    def robot(self) -> Robot:
        """The engine: the robot, its controller and its bookkeeping."""
        return self._robot

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: all but the renderer (made anew by the copy's first render)."""
        state = self.__dict__.copy()
        state["_view"] = None
        return state

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Array, dict[str, Any]]:
        """Start an episode (see the module docstring for the seed); options: {"init_noise": …}
        for this episode's start (as the keyword)."""
        noise = reset_init_noise(options, RESET_OPTIONS, self.init_noise.distribution)
        if not self._was_reset:
            self._check_time_limit()
        if seed is None and not self._was_reset:
            seed = self.scenario.seed
        super().reset(seed=seed)
        noise_seed = seed if seed is not None else int(self.np_random.integers(0, 2**63))
        self._was_reset = True
        self._robot.reset(noise_seed, noise)
        self._running = True
        return self._robot.observation(), self._robot.info()

    def step(self, action: Array) -> tuple[Array, float, bool, bool, dict[str, Any]]:
        if not self._running:
            raise RuntimeError("BalanceEnv.step: the episode has ended (or not begun): call reset() first")
        reward, terminated, truncated = self._robot.step(action)
        self._running = not (terminated or truncated)
        return self._robot.observation(), reward, terminated, truncated, self._robot.info()

    def _check_time_limit(self) -> None:
        """Warn when the registered max_episode_steps (gym.make's TimeLimit) would cut this
        environment's episode short (its action_repeat or duration changed)."""
        spec = self.spec
        if spec is None:
            return
        registered = gym.envs.registration.registry.get(spec.id)
        limit = registered.max_episode_steps if registered is not None else None
        if limit is not None and limit < self.episode_steps:
            gym.logger.warn(
                f"{spec.id}: the registered max_episode_steps={limit} is fewer than this environment's "
                f"{self.episode_steps} steps (action_repeat={self.action_repeat}, {self.scenario.duration:g} s): "
                f"gym.make's TimeLimit ends episodes early unless it is given max_episode_steps={self.episode_steps}"
            )

    def render(self) -> NDArray[np.uint8] | None:
        """With render_mode="rgb_array", the current frame (H×W×3 uint8); else None."""
        if self.render_mode is None:
            gym.logger.warn("BalanceEnv.render: no render_mode was given (use render_mode='rgb_array')")
            return None
        if self._view is None:
            from twir_mj.output.frames import OffscreenView

            self._view = OffscreenView(self.scenario, self.environment.plant, *self._render_args)
        r, obs = self._robot, self._robot.obs
        if obs is None:
            raise RuntimeError("BalanceEnv.render: call reset() first")
        return self._view.frame(obs.k, obs.t, obs.x_true, obs.ref.x, obs.pos_xy, r.d_hat, obs.d_true)

    def close(self) -> None:
        if self._view is not None:
            self._view.close()
            self._view = None
        self._robot.close()
        super().close()
