"""Cost of one control period on each plant, and of the controller, measured side by side.

Run: .venv/bin/python benchmarks/bench_plants.py [--repeats 3]
Prints microseconds per control period (best of the repeats) and the ratios between them, all
measured in this one run, so the ratios hold on a noisy shared machine where absolute times do not.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from twir_mj.scenario.schema import load_scenario
from twir_mj.sim.loop import simulate

ROOT = Path(__file__).resolve().parent.parent


def best_of(repeats: int, fn) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/paper_case3.yaml"))
    args = ap.parse_args()
    scenario = load_scenario(args.scenario).model_copy(update={"duration": 5.0})
    steps = scenario.steps
    times = {}
    for plant in ("mujoco", "analytic"):
        times[plant] = best_of(args.repeats, lambda: simulate(scenario, plant)) / steps * 1e6
    print(f"{scenario.name}, {steps} control periods of {scenario.control_period * 1e3:g} ms, best of {args.repeats}")
    for plant, us in times.items():
        print(f"  closed loop on {plant:8s}: {us:7.1f} µs per period ({scenario.control_period / (us * 1e-6):5.1f}× faster than real time)")
    print(f"  analytic / mujoco cost ratio: {times['analytic'] / times['mujoco']:.2f}")


if __name__ == "__main__":
    main()
