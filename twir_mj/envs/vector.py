"""`BalanceVectorEnv`: N robots of one scenario as one `gymnasium.vector.VectorEnv`.

    import gymnasium, twir_mj.envs
    envs = gymnasium.make_vec("twir_mj/Balance-v0", num_envs=16, residual=True)  # this class
    obs, info = envs.reset(seed=0)             # robot i seeded with 0 + i (its start and its noise)
    obs, rewards, terminations, truncations, info = envs.step(actions)   # actions (16, 2)

Each robot is what `BalanceEnv` is (same observation, action, reward, info, seeding): the N
robots are one `twir_mj.envs.core.RobotBatch`, whose controller and bookkeeping run on (N, …)
arrays while each robot's `twir_mj.sim.environment.Environment` advances its own plant. Robot i of this
environment equals `gymnasium.vector.SyncVectorEnv` of N `BalanceEnv`s, observation for
observation, bit for bit (tests/test_envs.py), and is faster per step
(benchmarks/bench_vector_env.py; docs/gymnasium.md has the measured ratio).

Resets are per robot: Gymnasium's autoreset modes (`autoreset_mode`, default NEXT_STEP: a robot
whose episode ended is reset by the next `step`, which returns its first observation with a zero
reward), and `reset(options={"reset_mask": mask})` to reset some robots only (with
"init_noise": that reset's start noise). `info` is Gymnasium's vector form: each key an (N, …)
array and "_key" a mask of the robots it is for. `max_episode_steps` (which gymnasium.make_vec
passes from the registration) truncates each robot's episode after that many steps, as the
TimeLimit of gymnasium.make does for the single environment.

`threads=T` advances the robots' plants on T threads. It does not pay here: MuJoCo's step
releases the GIL, but most of a period's time is the plant's and the environment's Python (the
disturbance and push functions at every physics step, the sensing), which holds it (see the
benchmark).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from twir_mj.envs.balance import (
    DEFAULT_POLICY_RATE,
    RENDER_MODES,
    default_action_repeat,
    episode_steps,
    load_task_scenario,
    reset_init_noise,
    task_settings,
)
from twir_mj.envs.initial import InitNoiseArg, init_noise as make_init_noise
from twir_mj.envs.core import RobotBatch
from twir_mj.envs.spaces import (
    DEFAULT_FALL_PENALTY,
    DEFAULT_RESIDUAL_SCALE,
    RewardWeights,
    action_space,
    observation_space,
)
from twir_mj.errors import UsageError
from twir_mj.scenario.schema import Scenario

__all__ = ["BalanceVectorEnv"]

Array = NDArray[np.float64]


class BalanceVectorEnv(VectorEnv):
    """N robots of a scenario, stepped together (see the module docstring).

    Args:
        num_envs: N.
        autoreset_mode: NEXT_STEP (default), SAME_STEP or DISABLED (gymnasium.vector.AutoresetMode).
        threads: advance the plants on this many threads (0: none).
        max_episode_steps: truncate each robot's episode after this many steps (None: at the
            scenario's duration only).
        (the others: as BalanceEnv)
    """

    metadata = {
        "render_modes": list(RENDER_MODES),
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_fps": DEFAULT_POLICY_RATE,
    }

    def __init__(
        self,
        num_envs: int = 1,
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
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        threads: int = 0,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera: str = "follow",
    ) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise UsageError(f"render_mode: expected None or one of {', '.join(RENDER_MODES)} (got {render_mode!r})")
        if render_mode == "rgb_array":
            from twir_mj.output.render import select_backend

            select_backend()
        self.autoreset_mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else AutoresetMode(autoreset_mode)
        self.scenario = load_task_scenario(scenario, duration)
        self.residual = bool(residual)
        self.scale, self.weights = task_settings(
            self.scenario, self.residual, max_torque, residual_scale, reward_weights, fall_penalty
        )
        if action_repeat is None:
            action_repeat = default_action_repeat(self.scenario.control_period)
        self.init_noise = make_init_noise(init_noise, init_distribution)
        self._batch = RobotBatch(
            self.scenario,
            plant,
            num_envs,
            residual=self.residual,
            scale=self.scale,
            weights=self.weights,
            action_repeat=action_repeat,
            threads=threads,
            init_noise=self.init_noise,
        )
        self.action_repeat = action_repeat
        self.episode_steps = episode_steps(self.scenario.steps, action_repeat)
        """Policy steps of a whole episode (the scenario's duration / (action_repeat T_s), rounded up)."""
        if max_episode_steps is not None and not (
            isinstance(max_episode_steps, (int, np.integer)) and not isinstance(max_episode_steps, bool) and max_episode_steps >= 1
        ):
            raise UsageError(f"max_episode_steps: expected None or a positive integer (got {max_episode_steps!r})")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        if self.max_episode_steps is not None and self.max_episode_steps < self.episode_steps:
            from gymnasium import logger

            logger.warn(
                f"BalanceVectorEnv: max_episode_steps={self.max_episode_steps} ends episodes before the scenario's "
                f"{self.episode_steps} steps (action_repeat={action_repeat}, {self.scenario.duration:g} s)"
            )
        self.num_envs = num_envs
        self.plant = plant
        self.render_mode = render_mode
        self.single_observation_space = observation_space()
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = {
            **type(self).metadata,
            "autoreset_mode": self.autoreset_mode,
            "render_fps": 1.0 / (self.scenario.control_period * action_repeat),
        }
        self._render_args = (width, height, camera)
        self._views: list[Any] = [None] * num_envs
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._was_reset = np.zeros(num_envs, dtype=bool)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._elapsed = np.zeros(num_envs, dtype=np.intp)  # steps of each robot's episode
        self._all = np.arange(num_envs, dtype=np.intp)

    def __getstate__(self) -> dict[str, Any]:
        """For pickle and deepcopy: all but the renderers (made anew by the copy's first render)."""
        state = self.__dict__.copy()
        state["_views"] = [None] * self.num_envs
        return state

    @property
    def batch(self) -> RobotBatch:
        """The engine: the RobotBatch of the N robots."""
        return self._batch

    # ----------------------------------------------------------------------------------------
    def _noise_seeds(self, rows: Sequence[int], seeds: Sequence[int | None]) -> list[int]:
        """Each robot seeded as BalanceEnv.reset seeds itself (per-robot np_random)."""
        out = []
        for i, seed in zip(rows, seeds):
            if seed is None and not self._was_reset[i]:
                seed = self.scenario.seed
            if seed is not None:
                self._rngs[i], _ = seeding.np_random(seed)
                out.append(int(seed))
            else:
                rng = self._rngs[i]
                if rng is None:  # pragma: no cover - every robot is seeded at its first reset
                    rng, _ = seeding.np_random()
                    self._rngs[i] = rng
                out.append(int(rng.integers(0, 2**63)))
            self._was_reset[i] = True
        return out

    def _infos(self, rows: Array) -> dict[str, Any]:
        """Gymnasium's vector info for robots `rows`: (N, …) arrays and "_key" masks."""
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[rows] = True
        full = self._batch.infos(self._all)
        out: dict[str, Any] = {}
        for key, value in full.items():
            value = np.array(value)
            if not mask.all():  # as SyncVectorEnv leaves the robots not reset: zeros, or None
                value[~mask] = None if value.dtype == object else 0
            out[key] = value
            out[f"_{key}"] = mask.copy()
        return out

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Array, dict[str, Any]]:
        """Reset all robots (or those of options["reset_mask"]); seed: None, an int (robot i gets
        seed + i) or one per robot."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset: expected {self.num_envs} seeds (got {len(seeds)})")
        rows = self._all
        noise = reset_init_noise(options, ("reset_mask", "init_noise"), self.init_noise.distribution)
        if options is not None and "reset_mask" in options:
            mask = options["reset_mask"]
            if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (self.num_envs,)):
                raise ValueError(f"options['reset_mask']: expected a bool array of shape ({self.num_envs},)")
            if not mask.any():
                raise ValueError("options['reset_mask']: expected at least one True")
            rows = np.flatnonzero(mask).astype(np.intp)
        self._batch.reset(rows, self._noise_seeds(rows, [seeds[i] for i in rows]), noise)
        self._ended[rows] = False
        self._elapsed[rows] = 0
        return self._batch.observation(self._all), self._infos(rows)

    def step(self, actions: Array) -> tuple[Array, Array, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, 2):
            raise ValueError(f"step: expected actions of shape ({self.num_envs}, 2) (got {actions.shape})")
        n = self.num_envs
        rewards = np.zeros(n)
        terminations = np.zeros(n, dtype=bool)
        truncations = np.zeros(n, dtype=bool)
        mode = self.autoreset_mode
        if mode == AutoresetMode.NEXT_STEP:
            restart = np.flatnonzero(self._ended).astype(np.intp)
            run = np.flatnonzero(~self._ended).astype(np.intp)
            if len(restart):
                self._batch.reset(restart, self._noise_seeds(restart, [None] * len(restart)))
                self._elapsed[restart] = 0
        else:
            if mode == AutoresetMode.DISABLED and self._ended.any():
                raise RuntimeError(f"step: robots {np.flatnonzero(self._ended).tolist()} ended: reset them first (autoreset disabled)")
            run = self._all
        if len(run):
            r, te, tr = self._batch.step(run, actions[run])
            rewards[run], terminations[run], truncations[run] = r, te, tr
            self._elapsed[run] += 1
            if self.max_episode_steps is not None:
                truncations[run] |= self._elapsed[run] >= self.max_episode_steps
        self._ended = terminations | truncations
        infos = self._infos(self._all)
        if mode == AutoresetMode.SAME_STEP and self._ended.any():
            done = np.flatnonzero(self._ended).astype(np.intp)
            final_obs = self._batch.observation(done)
            for j, i in enumerate(done):
                infos = self._add_info(infos, {"final_obs": final_obs[j], "final_info": self._batch.info(i)}, i)
            self._batch.reset(done, self._noise_seeds(done, [None] * len(done)))
            self._elapsed[done] = 0
            fresh = self._batch.infos(done)
            for key, value in fresh.items():
                infos[key][done] = value
            self._ended[done] = False
        return self._batch.observation(self._all), rewards, terminations, truncations, infos

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """With render_mode="rgb_array", one frame per robot."""
        if self.render_mode is None:
            return None
        from twir_mj.output.frames import OffscreenView

        b = self._batch
        frames = []
        for i in range(self.num_envs):
            if self._views[i] is None:
                self._views[i] = OffscreenView(self.scenario, b.envs[i].plant, *self._render_args)
            frames.append(
                self._views[i].frame(int(b.k[i]), float(b.t[i]), b.x_true[i], b.x_ref[i], b.pos_xy[i], b.d_hat[i], b.d_true[i])
            )
        return tuple(frames)

    def close_extras(self, **kwargs: Any) -> None:
        for view in self._views:
            if view is not None:
                view.close()
        self._views = [None] * self.num_envs
        self._batch.close()
