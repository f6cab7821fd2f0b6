"""BalanceVectorEnv against Gymnasium's SyncVectorEnv of the single BalanceEnv, side by side.

Run: nice -n 10 .venv/bin/python benchmarks/bench_vector_env.py [--plant mujoco] [--num-envs 8 32]
     [--steps 300] [--repeats 3] [--threads 2]

For each N, the same episodes (paper_case3, residual mode, small random residuals, seeded, so
every variant steps the same robots through the same states) are stepped by:
    sync (make)   gymnasium.vector.SyncVectorEnv of gymnasium.make(...) environments: what
                  gymnasium.make_vec(..., vectorization_mode="sync") builds (each with Gymnasium's
                  PassiveEnvChecker and OrderEnforcing wrappers)
    sync (bare)   SyncVectorEnv of bare BalanceEnv objects (no wrappers)
    vector        BalanceVectorEnv (one RobotBatch: controller and bookkeeping on (N, …) arrays)
    vector+T      the same with the plants advanced on T threads
Prints microseconds per robot-step (best of the repeats, the resets included) and the ratios
sync / vector, all measured in this one run, interleaved, so the ratios hold on a noisy shared
machine where absolute times do not.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium.vector import SyncVectorEnv  # noqa: E402

import twir_mj.envs  # noqa: E402,F401
from twir_mj.envs import BalanceEnv, BalanceVectorEnv  # noqa: E402


def run(envs, actions: np.ndarray, seed: int) -> float:
    """Seconds to reset (seed) and step through `actions` (steps, N, 2)."""
    start = time.perf_counter()
    envs.reset(seed=seed)
    for a in actions:
        envs.step(a)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plant", default="mujoco", choices=("mujoco", "analytic"))
    ap.add_argument("--num-envs", type=int, nargs="+", default=[8, 32])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2, help="threads of the vector+T variant (0: skip it)")
    ap.add_argument("--duration", type=float, default=0.2, help="episode length [s] (autoresets included)")
    args = ap.parse_args()
    kwargs = dict(scenario="paper_case3", plant=args.plant, residual=True, duration=args.duration)
    print(
        f"paper_case3 on {args.plant}, residual mode, {args.duration:g} s episodes, {args.steps} steps, "
        f"best of {args.repeats}; {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs"
    )
    print(f"  {'N':>4s} {'variant':14s} {'µs/robot-step':>14s} {'sync(make)/this':>16s}")
    for n in args.num_envs:
        variants = {
            "sync (make)": SyncVectorEnv([lambda: gym.make("twir_mj/Balance-v0", **kwargs) for _ in range(n)]),
            "sync (bare)": SyncVectorEnv([lambda: BalanceEnv(**kwargs) for _ in range(n)]),
            "vector": BalanceVectorEnv(n, **kwargs),
        }
        if args.threads > 0:
            variants[f"vector+{args.threads}"] = BalanceVectorEnv(n, threads=args.threads, **kwargs)
        actions = np.random.default_rng(0).uniform(-0.1, 0.1, (args.steps, n, 2))
        best = {name: float("inf") for name in variants}
        for _ in range(args.repeats):  # interleaved: a slow spell of the machine hits every variant
            for name, envs in variants.items():
                best[name] = min(best[name], run(envs, actions, seed=0))
        per = {name: t / (args.steps * n) * 1e6 for name, t in best.items()}
        for name, us in per.items():
            print(f"  {n:4d} {name:14s} {us:14.1f} {per['sync (make)'] / us:16.2f}")
        print(
            f"  {n:4d} ratio vector vs sync: {per['sync (make)'] / per['vector']:.2f}x (vs make_vec sync), "
            f"{per['sync (bare)'] / per['vector']:.2f}x (vs bare single envs)"
        )
        for envs in variants.values():
            envs.close()


if __name__ == "__main__":
    main()
