"""Train a residual policy on paper case 3 with stable-baselines3 (PPO), on top of plain LQR.

    pip install -e ".[rl]"                      # stable-baselines3 (and torch)
    python examples/train_residual.py           # PPO, 60k steps of 10 ms: a few minutes on one core

The task: `twir_mj/Balance-v0` with residual=True on `paper_case3_lqr_only` — case 3 (perturbed
plant, the unknown input disturbance of eq. 46, setpoint x = 1.5 m, ψ = 0.4 rad from θ = 0.3)
under the paper's LQR gain (45) *without* the compound observer, plus the sensor noise of
scenarios/sensor_noise.yaml (so that episodes differ with the seed). The action corrects that
law, u = u_lqr + 0.5 N·m · a. Without the observer, the offset of eq. (46) (+0.2 / −0.2 N·m, a
yaw torque) holds the heading ~0.25 rad off the setpoint: there is something to learn, and the
paper's answer to it — the same law with the compound observer (`paper_case3`, lqr_dob) — is
the reference the learner is compared against.

The last layer of the policy's mean is zeroed at the start, so the untrained policy (mean action)
*is* the base law. One step holds the action for 10 control periods (a 100 Hz policy over the
1 kHz law; the environment's default, given here explicitly); episodes are the first 3 s. The
reward is −(cost of eq. 40) with the paper's weights Q_c, R_c (§4), the same for every row printed.
Every episode starts at case 3's own x0 (`init_noise=0`, the setting of the run docs/gymnasium.md
records); `--init-noise default` draws the start from the seed as the environment does by default.

Printed: the mean return over the same evaluation seeds (deterministic: mean actions) of the base
law (zero residual), the untrained policy, the trained one, and the paper's law. Not run in CI;
docs/gymnasium.md has a run's output.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import yaml

import twir_mj.envs  # noqa: F401 - registers twir_mj/Balance-v0
from twir_mj.envs import BalanceEnv
from twir_mj.resources import resolve_scenario

BASE = "paper_case3_lqr_only"
"""The base law's scenario: case 3 under LQR (45) without the observer."""
PAPER = "paper_case3"
"""The reference: case 3 under the paper's law, LQR (45) with the compound observer (eq. 31)."""
SENSOR = {"noise_std": {"dtheta": 0.01, "dx": 0.001}, "bias": {"theta": 0.002}}
"""The sensor of scenarios/sensor_noise.yaml."""
EVAL_SEEDS = (1000, 1001, 1002, 1003, 1004)
"""Evaluation episodes' seeds (training draws its own)."""

Policy = Callable[[np.ndarray], np.ndarray]


def task_scenario(name: str, sensor_noise: bool = True) -> dict[str, Any]:
    """A shipped scenario as a mapping, with the sensor of scenarios/sensor_noise.yaml if asked."""
    mapping = yaml.safe_load(resolve_scenario(name).read_text(encoding="utf-8"))
    if sensor_noise:
        mapping["sensor"] = SENSOR
    return mapping


def task_kwargs(name: str, *, plant: str, duration: float, action_repeat: int, residual_scale: float,
                sensor_noise: bool = True, init_noise: float | None = 0.0) -> dict[str, Any]:
    """BalanceEnv's keywords for the residual task on scenario `name`; init_noise: the start's
    scale (BalanceEnv's init_noise; 0: case 3's x0 in every episode, None: the environment's default)."""
    return dict(
        scenario=task_scenario(name, sensor_noise),
        plant=plant,
        residual=True,
        residual_scale=residual_scale,
        duration=duration,
        action_repeat=action_repeat,
        init_noise=init_noise,
    )


def init_noise_arg(text: str) -> float | None:
    """--init-noise: a number ≥ 0 (one scale for all six states), or "default"."""
    if text == "default":
        return None
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected a number ≥ 0 or 'default' (got {text!r})")
    return value


def episode_return(env: BalanceEnv, seed: int, policy: Policy | None = None) -> tuple[float, str]:
    """(return, how it ended) of one episode from reset(seed); policy None: zero residual."""
    obs, info = env.reset(seed=seed)
    total = 0.0
    while True:
        action = np.zeros(2) if policy is None else policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if terminated or truncated:
            return total, "fell" if info["fell"] else "diverged" if info["diverged"] else "completed"


def evaluate(env: BalanceEnv, seeds: Sequence[int], policy: Policy | None = None) -> tuple[float, float, int]:
    """(mean return, its standard deviation, episodes that fell or diverged) over `seeds`."""
    results = [episode_return(env, s, policy) for s in seeds]
    returns = np.array([r for r, _ in results])
    return float(returns.mean()), float(returns.std()), sum(how != "completed" for _, how in results)


def zero_last_layer(model: Any) -> None:
    """Zero the weights and bias of a stable-baselines3 policy's action head: mean action 0."""
    import torch

    head = model.policy.action_net if hasattr(model.policy, "action_net") else model.policy.actor.mu[-2]
    with torch.no_grad():
        head.weight.zero_()
        head.bias.zero_()


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timesteps", type=int, default=60_000, help="training steps (of --action-repeat periods)")
    ap.add_argument("--duration", type=float, default=3.0, help="episode length [s] (the first seconds of case 3)")
    ap.add_argument("--action-repeat", type=int, default=10, help="control periods per step")
    ap.add_argument("--plant", choices=("mujoco", "analytic"), default="mujoco")
    ap.add_argument("--residual-scale", type=float, default=0.5, help="[N·m] torque of a full residual action")
    ap.add_argument("--no-sensor-noise", action="store_true", help="case 3's exact sensor (every episode the same)")
    ap.add_argument("--init-noise", type=init_noise_arg, default=0.0,
                    help="the start's offset scale (BalanceEnv's init_noise), or 'default' (its default); 0: case 3's x0")
    ap.add_argument("--n-envs", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
    except ImportError:
        print("examples/train_residual.py needs stable-baselines3: pip install -e '.[rl]'", file=sys.stderr)
        return 2
    torch.set_num_threads(1)  # small networks: threads only cost (and the machine may be shared)
    common = dict(plant=args.plant, duration=args.duration, action_repeat=args.action_repeat,
                  residual_scale=args.residual_scale, sensor_noise=not args.no_sensor_noise, init_noise=args.init_noise)
    base_kwargs = task_kwargs(BASE, **common)
    evaluation = BalanceEnv(**base_kwargs)
    seeds = EVAL_SEEDS

    def show(label: str, result: tuple[float, float, int]) -> None:
        mean, std, bad = result
        print(f"  {label:<34} return {mean:9.4f} ± {std:.4f}" + (f"  ({bad} fell/diverged)" if bad else ""), flush=True)

    print(f"case 3 (perturbed plant, eq. 46), first {args.duration:g} s on {args.plant}, "
          f"{'sensor noise' if not args.no_sensor_noise else 'no sensor noise'}, residual ±{args.residual_scale:g} N·m "
          f"on plain LQR (45), {args.action_repeat} periods a step; mean ± std over seeds {seeds[0]}…{seeds[-1]}")
    base = evaluate(evaluation, seeds)
    show("base law: LQR (45), zero residual", base)

    train_env = make_vec_env("twir_mj/Balance-v0", n_envs=args.n_envs, seed=args.seed, env_kwargs=base_kwargs)
    model = PPO(
        "MlpPolicy",
        train_env,
        n_steps=512,
        batch_size=256,
        n_epochs=10,
        learning_rate=3e-4,
        gamma=0.99,
        gae_lambda=0.95,
        policy_kwargs=dict(net_arch=[64, 64], log_std_init=-1.0),  # exploration ±0.18 N·m
        seed=args.seed,
        verbose=0,
    )
    zero_last_layer(model)

    def policy(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    untrained = evaluate(evaluation, seeds, policy)
    show("untrained PPO policy", untrained)
    start = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    wall = time.perf_counter() - start
    trained = evaluate(evaluation, seeds, policy)
    show(f"trained PPO policy ({args.timesteps} steps)", trained)
    paper = evaluate(BalanceEnv(**task_kwargs(PAPER, **common)), seeds)
    show("paper's law: LQR (45) + observer", paper)
    print(f"  trained in {wall:.0f} s; trained − untrained: {trained[0] - untrained[0]:+.4f}, "
          f"trained − paper's law: {trained[0] - paper[0]:+.4f} (higher is better)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
