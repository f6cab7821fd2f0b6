"""Benchmark of the batched engine (`twir_mj.batch.simulate_batch`), measured side by side in one run.

Prints, each the median of 3 repetitions (the machine's load average noted first):
1. MuJoCo: the closed-loop cost per robot-period of a batch of N = 64 case-3 robots on 2 threads,
   as a ratio to one raw single-robot period (two raw mj_step calls of the same model, one
   thread). The batch's cost is its marginal cost: the wall time of a longer run minus a shorter
   one, per added robot-period (so the one-off setup — model compile, rest height — is not in it;
   it is reported apart, per robot). Target ≤ 0.6×. The engine is `mujoco.batch.Batch`
   (`batch_mujoco.MujocoBatch`); the previous one (`mujoco_engine="pool"`: one MjData per robot,
   mj_step1/mj_step2 from Python on a thread pool) is measured beside it, with the ratio of the two.
2. Analytic: 1,000 case-3 runs of 20 s, extrapolated from one batch of the 1,000 robots over
   short runs: 1,000 × (setup per robot + 20,000 periods × marginal cost per robot-period). (All
   1,000 logs of 20 s would be 5.8 GB, as 1,000 `simulate` results are; a sweep runs them in
   chunks, at a marginal cost that grows as the chunk shrinks.) Target ≤ 60 s.
3. MuJoCo Monte-Carlo: 1,000 runs of case 3, 20 s each, every robot on its own random
   perturbation scale (its own compiled model) and sensor seed, extrapolated the same way from
   item 1's marginal cost and the measured setup of such robots. Target ≤ 5 min.

    .venv/bin/python benchmarks/bench_batch.py            # ~2–3 min
    .venv/bin/python benchmarks/bench_batch.py --quick    # ~1 min, shorter runs (noisier)
    .venv/bin/python benchmarks/bench_batch.py --scaling  # cost per robot-period against N
    .venv/bin/python benchmarks/bench_batch.py --monte-carlo  # item 3 run for real (~4 min)
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Callable

import mujoco
import numpy as np

from twir_mj.batch.engine import simulate_batch
from twir_mj.plants.mujoco_plant import MujocoPlant
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import Scenario, load_scenario, shortened, with_changes

RUNS, RUN_SECONDS = 1000, 20.0


def case3(duration: float) -> Scenario:
    return shortened(load_scenario(resolve_scenario("paper_case3")), duration)


def monte_carlo(n: int, duration: float, seed: int = 0) -> list[Scenario]:
    """n case-3 robots, each with random factors on case 3's Δ (0–1.5) and its own sensor-noise seed."""
    rng = np.random.default_rng(seed)
    base = case3(duration)
    out = []
    for i in range(n):
        scale = {k: float(v) for k, v in zip("Mmlrd", rng.uniform(0.0, 1.5, 5))} | {"C": float(rng.uniform(0.0, 1.5))}
        out.append(with_changes(base, seed=i, plant={"perturbation": "case3", "perturbation_scale": scale},
                                sensor={"noise_std": {"dtheta": 0.01}}))
    return out


def raw_period(periods: int) -> tuple[float, float]:
    """Wall and CPU seconds of one raw single-robot control period: two mj_step calls of case 3's model."""
    sc = case3(0.1)
    p = MujocoPlant(sc.plant.params())
    p.reset(sc.initial_state.vector())
    m, d = p.model, p.data
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(periods):
        mujoco.mj_step(m, d)
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / periods, (time.process_time() - c0) / periods


def batch_wall(scenarios: list[Scenario], plant: str, threads: int = 2, engine: str = "batch") -> tuple[float, float]:
    """Wall and CPU (all threads) seconds of simulate_batch(scenarios, plant) on MuJoCo engine `engine`."""
    t0, c0 = time.perf_counter(), time.process_time()
    simulate_batch(scenarios, plant, threads=threads, mujoco_engine=engine)
    return time.perf_counter() - t0, time.process_time() - c0


def marginal(
    make: Callable[[int, float], list[Scenario]], n: int, d1: float, d2: float, plant: str, engine: str = "batch"
) -> tuple[float, float, float]:
    """(marginal wall seconds per robot-period, setup-and-fixed wall seconds per robot, marginal
    CPU seconds per robot-period) of a batch of n."""
    s1, s2 = make(n, d1), make(n, d2)
    (w1, c1), (w2, c2) = batch_wall(s1, plant, engine=engine), batch_wall(s2, plant, engine=engine)
    p1, p2 = s1[0].steps, s2[0].steps
    per = (w2 - w1) / (n * (p2 - p1))
    return per, (w1 - per * n * p1) / n, (c2 - c1) / (n * (p2 - p1))


def monte_carlo_direct(runs: int = RUNS, chunk: int = 64) -> None:
    """Item 3 measured, not extrapolated: `runs` Monte-Carlo robots of RUN_SECONDS each, in batches
    of `chunk` on 2 threads (each batch's logs dropped before the next)."""
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    t0 = time.perf_counter()
    scenarios = monte_carlo(runs, RUN_SECONDS, seed=7)
    completed = 0
    for i in range(0, runs, chunk):
        completed += sum(r.status == "completed" for r in simulate_batch(scenarios[i : i + chunk], "mujoco", threads=2))
    wall = time.perf_counter() - t0
    print(f"{runs} MuJoCo Monte-Carlo runs of case 3, {RUN_SECONDS:g} s each, batches of {chunk} on 2 threads: "
          f"{wall:.1f} s ({wall / 60:.1f} min; target ≤ 5 min); {completed} completed, {runs - completed} fell or diverged; "
          f"load average {os.getloadavg()[0]:.2f} at the end")


def scaling() -> None:
    """Marginal wall cost per robot-period against N (median of 3), beside one `simulate` run's and
    one raw single-robot period, all in this run: how a batch amortises the per-period Python."""
    from twir_mj.sim.loop import simulate

    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; median of 3; case 3, marginal cost")
    raw = statistics.median(raw_period(2000)[0] for _ in range(3))
    same = lambda n, d: [with_changes(case3(d), seed=i) for i in range(n)]
    for plant, sizes, d in (("mujoco", (1, 8, 64), (0.2, 0.6)), ("analytic", (1, 64, 1000), (0.2, 0.6))):
        single = []
        for _ in range(3):
            t = [time.perf_counter()]
            for dur in d:
                simulate(case3(dur), plant)
                t.append(time.perf_counter())
            single.append(((t[2] - t[1]) - (t[1] - t[0])) / round((d[1] - d[0]) / 0.001))
        line = [f"simulate {statistics.median(single) * 1e6:.1f}"]
        for n in sizes:
            per = statistics.median(marginal(same, n, *d, plant)[0] for _ in range(3))
            line.append(f"N = {n}: {per * 1e6:.2f}")
        print(f"{plant:9s} µs per robot-period: " + ", ".join(line) + f"  (raw MuJoCo period {raw * 1e6:.1f} µs)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (about a minute, noisier)")
    ap.add_argument("--scaling", action="store_true", help="cost per robot-period against the batch size instead")
    ap.add_argument("--monte-carlo", action="store_true", help="run item 3's 1,000 runs for real (about 4 minutes)")
    args = ap.parse_args()
    if args.scaling:
        scaling()
        return
    if args.monte_carlo:
        monte_carlo_direct()
        return
    mj_d = (0.1, 0.3) if args.quick else (0.2, 0.8)
    an_n, an_d = (500, (0.1, 0.3)) if args.quick else (1000, (0.2, 0.6))
    mc_n = 16 if args.quick else 32
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} on {os.cpu_count()} CPUs; "
          f"numpy {np.__version__}, mujoco {mujoco.__version__}; median of 3")

    same = lambda n, d: [with_changes(case3(d), seed=i) for i in range(n)]
    raw, raw_cpu, mj, mj_cpu, mj_setup, an, an_setup, mc_setup = [], [], [], [], [], [], [], []
    pool, pool_cpu = [], []
    for rep in range(3):
        for _ in range(2):
            w, c = raw_period(2000)
            raw.append(w)
            raw_cpu.append(c)
        per, setup, cpu = marginal(same, 64, *mj_d, "mujoco")
        mj.append(per)
        mj_setup.append(setup)
        mj_cpu.append(cpu)
        per, _, cpu = marginal(same, 64, *mj_d, "mujoco", engine="pool")
        pool.append(per)
        pool_cpu.append(cpu)
        per, setup, _ = marginal(same, an_n, *an_d, "analytic")
        an.append(per)
        an_setup.append(setup)
        s = monte_carlo(mc_n, mj_d[0], seed=rep)
        w, _ = batch_wall(s, "mujoco")
        mc_setup.append(w / mc_n - statistics.median(mj) * s[0].steps)
    raw_s, mj_s = statistics.median(raw), statistics.median(mj)
    periods = round(RUN_SECONDS / 0.001)
    print(f"1. MuJoCo, N = 64, 2 threads: {mj_s * 1e6:.1f} µs per robot-period (marginal; setup "
          f"{statistics.median(mj_setup) * 1e3:.1f} ms per robot) vs raw single-robot period "
          f"(2 × mj_step) {raw_s * 1e6:.1f} µs: ratio {mj_s / raw_s:.2f}× (target ≤ 0.6×)")
    cpu_s, raw_c = statistics.median(mj_cpu), statistics.median(raw_cpu)
    print(f"   CPU time (both threads, load-independent): {cpu_s * 1e6:.1f} µs per robot-period vs raw "
          f"{raw_c * 1e6:.1f} µs: {cpu_s / raw_c:.2f}× (on 2 free cores the wall ratio is at best half of it)")
    pool_s, pool_c = statistics.median(pool), statistics.median(pool_cpu)
    print(f"   previous engine (one MjData per robot on a Python thread pool): {pool_s * 1e6:.1f} µs per "
          f"robot-period ({pool_s / raw_s:.2f}× raw), CPU {pool_c * 1e6:.1f} µs ({pool_c / raw_c:.2f}× raw); "
          f"mujoco.batch is {pool_s / mj_s:.2f}× faster (wall), {pool_c / cpu_s:.2f}× (CPU)")
    an_s = statistics.median(an)
    an_total = RUNS * (statistics.median(an_setup) + periods * an_s)
    print(f"2. analytic, N = {an_n}: {an_s * 1e6:.2f} µs per robot-period, setup "
          f"{statistics.median(an_setup) * 1e3:.2f} ms per robot → {RUNS} case-3 runs of {RUN_SECONDS:g} s "
          f"≈ {an_total:.0f} s extrapolated from {an_d[1]:g} s runs (target ≤ 60 s)")
    mc_total = RUNS * (max(0.0, statistics.median(mc_setup)) + periods * mj_s)
    print(f"3. MuJoCo Monte-Carlo, {RUNS} case-3 runs of {RUN_SECONDS:g} s (random perturbation, own model "
          f"each; setup {statistics.median(mc_setup) * 1e3:.1f} ms per robot measured on N = {mc_n}): "
          f"≈ {mc_total / 60:.1f} min extrapolated from item 1, in batches of 64 on 2 threads (target ≤ 5 min)")


if __name__ == "__main__":
    main()
