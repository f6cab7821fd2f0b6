"""Train a residual policy on paper case 3 with stable-baselines3, and compare its return with the
paper's law (eq. 31 with the compound observer and the printed gain of eq. 45).

    pip install -e ".[rl]"                      # stable-baselines3 (and torch)
    python examples/train_residual.py           # PPO, 100k steps of 10 ms: 5-7 minutes on a CPU

The task is `twir_mj/Balance-v0` with residual=True: the action corrects the scenario's own
controller, u = u_paper + 0.5 N·m · a, so the learner starts from a robot that balances and an
all-zero policy *is* the paper's law. The reward is the quadratic cost of eq. (40) with the
weights the paper states (Q_c, R_c of §4), which eq. (45) does not minimise (docs/paper_notes.md):
there is room to improve on the paper's law, and a residual that learns shows it as a higher
(less negative) return. One step holds the action for 10 control periods (100 Hz policy, the
law still runs at 1 kHz); episodes are the first 3 s of case 3 (where nearly all of its cost is).

Printed: the return of the paper's law (zero residual), of the untrained policy and of the trained
one (both deterministic: the mean action), each over one episode (case 3 has no sensor noise, so
every episode is the same). Documented in docs/gymnasium.md, with the outcome of the runs made so
far — in them the trained return did NOT rise above the untrained one (PPO 100k steps: −6.33
against −6.21); not run in CI.
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import numpy as np

import twir_mj.envs  # noqa: F401 - registers twir_mj/Balance-v0
from twir_mj.envs import BalanceEnv


CLIP = 10.0
"""Training rewards are clipped to [-CLIP, 0] (see main)."""


def episode_return(env: BalanceEnv, policy=None) -> tuple[float, str, float]:
    """(return, how it ended, t_end [s]) of one episode; policy(obs) -> action, None: zero residual."""
    obs, info = env.reset(seed=0)
    total = 0.0
    while True:
        action = np.zeros(2) if policy is None else policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        if terminated or truncated:
            return total, "fell" if info["fell"] else "diverged" if info["diverged"] else "completed", info["t"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", choices=("ppo", "sac", "td3"), default="ppo")
    ap.add_argument("--timesteps", type=int, default=100_000, help="training steps (of --action-repeat periods)")
    ap.add_argument("--duration", type=float, default=3.0, help="episode length [s] (the first seconds of case 3)")
    ap.add_argument("--action-repeat", type=int, default=10, help="control periods per step")
    ap.add_argument("--plant", choices=("mujoco", "analytic"), default="mujoco")
    ap.add_argument("--residual-scale", type=float, default=0.5, help="[N·m] torque of a full residual action")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    try:
        import torch
        from stable_baselines3 import PPO, SAC, TD3
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError:
        print("examples/train_residual.py needs stable-baselines3: pip install -e '.[rl]'", file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # small networks: threads only cost (and the machine may be shared)
    kwargs = dict(
        scenario="paper_case3",
        plant=args.plant,
        residual=True,
        residual_scale=args.residual_scale,
        duration=args.duration,
        action_repeat=args.action_repeat,
    )
    evaluation = BalanceEnv(**kwargs)
    paper = episode_return(evaluation)
    # Learning only: each step's reward clipped at -CLIP. Near the paper's law the closed loop of
    # case 3 is fragile (some residuals of 0.1 N·m per unit error make the observer loop run away
    # before the robot falls, a cost of 1e6 and more), and such outliers would swamp the gradient;
    # at -CLIP a fall still costs far more than any upright episode (about -6). The returns printed
    # are the environment's own, unclipped.
    train_env = make_vec_env(
        "twir_mj/Balance-v0",
        n_envs=4,
        seed=args.seed,
        env_kwargs=kwargs,
        wrapper_class=gym.wrappers.ClipReward,
        wrapper_kwargs=dict(min_reward=-CLIP, max_reward=0.0),
    )
    if args.algo == "ppo":
        model = PPO(
            "MlpPolicy",
            train_env,
            n_steps=256,
            batch_size=256,
            n_epochs=10,
            learning_rate=3e-4,
            gamma=0.99,
            policy_kwargs=dict(net_arch=[64, 64], log_std_init=-2.0),  # exploration ±0.07 N·m
            seed=args.seed,
            verbose=0,
        )
    elif args.algo == "td3":
        model = TD3(
            "MlpPolicy",
            train_env,
            learning_starts=1000,
            batch_size=256,
            action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
            policy_kwargs=dict(net_arch=[64, 64]),
            seed=args.seed,
            verbose=0,
        )
    else:
        model = SAC("MlpPolicy", train_env, learning_starts=1000, seed=args.seed, verbose=0)

    def policy(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    untrained = episode_return(evaluation, policy)
    print(
        f"paper_case3, first {args.duration:g} s on {args.plant}, residual ±{args.residual_scale:g} N·m, "
        f"{args.action_repeat} periods a step, {args.algo}"
    )
    print(f"  paper's law (zero residual) return {paper[0]:9.4f} ({paper[1]} at {paper[2]:.2f} s)")
    print(f"  untrained {args.algo} policy     return {untrained[0]:9.4f} ({untrained[1]} at {untrained[2]:.2f} s)")
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    wall = time.perf_counter() - start
    trained = episode_return(evaluation, policy)
    seen = [e["r"] for e in model.ep_info_buffer]  # the last training episodes (exploring, unclipped)
    if seen:
        print(f"  last {len(seen)} training episodes: mean return {np.mean(seen):.4f}")
    print(f"  trained {args.algo} policy       return {trained[0]:9.4f} ({trained[1]} at {trained[2]:.2f} s)")
    print(f"  trained after {args.timesteps} steps in {wall:.0f} s; vs paper's law: {trained[0] - paper[0]:+.4f}, "
          f"vs untrained: {trained[0] - untrained[0]:+.4f} (higher is better)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
