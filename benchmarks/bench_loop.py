"""What a closed-loop period costs beside the physics, measured side by side in one run.

Run: .venv/bin/python benchmarks/bench_loop.py [--repeats 3] [--duration 5]
Prints, for the shipped case-3 scenario (median of the repeats, microseconds per 1 ms control
period): the raw physics of the same MuJoCo model (mj_step1/mj_step2 for each physics step, no
controller), the MuJoCo closed loop (`simulate`), the analytic closed loop, and their ratios;
then the whole `twir run` process against a process that imports the same stack and only steps
the physics for the same simulated time. Ratios hold on a noisy shared machine where absolute
times do not. Targets of the speed issue: loop ≤ 1.3× raw, process ≤ 1.5×.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time

import mujoco

from twir_mj.plants.mjcf import build_model
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import load_scenario, shortened
from twir_mj.sim.loop import simulate

RAW_PROCESS = """
import sys, time
import twir_mj.sim.loop, twir_mj.output.metrics, twir_mj.output.files, mujoco
from twir_mj.plants.mjcf import build_model
from twir_mj.scenario.schema import load_scenario
sc = load_scenario(sys.argv[1])
m = build_model(sc.plant.params(), friction=sc.plant.friction)
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
for _ in range(round(sc.control_period / m.opt.timestep) * sc.steps):
    mujoco.mj_step2(m, d)
    mujoco.mj_step1(m, d)
"""


def median_time(repeats: int, fn) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def raw_physics(scenario) -> None:
    model = build_model(scenario.plant.params(), friction=scenario.plant.friction)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    steps = round(scenario.control_period / model.opt.timestep) * scenario.steps
    for _ in range(steps):
        mujoco.mj_step2(model, data)
        mujoco.mj_step1(model, data)


def loop_costs(sc, repeats: int) -> dict[str, float]:
    """Median µs per control period of `sc`: raw MuJoCo physics, the MuJoCo and the analytic closed loop."""
    per = 1e6 / sc.steps
    return {
        "raw": median_time(repeats, lambda: raw_physics(sc)) * per,
        "loop": median_time(repeats, lambda: simulate(sc, "mujoco")) * per,
        "analytic": median_time(repeats, lambda: simulate(sc, "analytic")) * per,
    }


def process_costs(path, repeats: int) -> tuple[float, float]:
    """Median seconds of the whole `twir run PATH` process and of a process that imports the same
    stack and raw-steps the same robot for the same simulated time."""
    twir = [sys.executable, "-m", "twir_mj", "run", str(path)]
    with tempfile.TemporaryDirectory() as tmp:
        whole = median_time(repeats, lambda: subprocess.run([*twir, "--out", f"{tmp}/o"], check=True, capture_output=True))
        base = median_time(repeats, lambda: subprocess.run([sys.executable, "-c", RAW_PROCESS, str(path)], check=True))
    return whole, base


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds per in-process run")
    ap.add_argument("--scenario", default="paper_case3")
    args = ap.parse_args()
    path = resolve_scenario(args.scenario)
    full = load_scenario(path)
    sc = shortened(full, args.duration)
    c = loop_costs(sc, args.repeats)
    raw, loop, analytic = c["raw"], c["loop"], c["analytic"]
    print(f"{sc.name}: {sc.steps} periods of {sc.control_period * 1e3:g} ms, median of {args.repeats}")
    print(f"  raw MuJoCo physics        {raw:8.1f} µs/period")
    print(f"  MuJoCo closed loop        {loop:8.1f} µs/period   {loop / raw:5.2f}× raw   (target ≤ 1.3×)")
    print(f"  analytic closed loop      {analytic:8.1f} µs/period   {analytic / raw:5.2f}× raw"
          f"   ({analytic * full.steps / 1e6:.2f} s for the {full.duration:g} s case; target < 1 s)")
    whole, base = process_costs(path, args.repeats)
    print(f"  `twir run` process        {whole:8.2f} s    vs import + raw stepping {base:.2f} s: {whole / base:5.2f}×   (target ≤ 1.5×)")


if __name__ == "__main__":
    main()
