"""Controller compute per step with 1 and 2 OpenBLAS threads, two runs side by side.

Run: .venv/bin/python benchmarks/bench_blas_threads.py
Starts two `twir run` processes at once for each setting (as `pytest -n 2` or
`twir reproduce --jobs 2` do on a 2-core machine) on a 1 s `hinf_relin` scenario, whose
Riccati solve every period is the testbed's heaviest linear algebra, and prints the mean
compute per step of each and the ratio, all measured in this one run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

SCENARIO = """duration: 1.0
initial_state: {theta: 0.1}
reference: {kind: setpoint, x: 0.2}
controller: {kind: hinf_relin}
"""


def side_by_side(threads: int, tmp: Path) -> list[float]:
    env = os.environ | {"OPENBLAS_NUM_THREADS": str(threads)}
    scenario = tmp / "hinf.yaml"
    scenario.write_text(SCENARIO)
    procs, outs = [], []
    for i in range(2):
        out = tmp / f"t{threads}_{i}"
        outs.append(out)
        cmd = [sys.executable, "-m", "twir_mj", "run", str(scenario), "--out", str(out), "--plant", "analytic"]
        procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL))
    for p in procs:
        if p.wait() != 0:
            raise SystemExit(f"twir run failed with OPENBLAS_NUM_THREADS={threads}")
    return [json.loads((o / "summary.json").read_text())["compute_per_step_mean_s"] * 1e3 for o in outs]


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        one, two = side_by_side(1, Path(d)), side_by_side(2, Path(d))
    print("hinf_relin compute per step, two runs side by side [ms]")
    print(f"  OPENBLAS_NUM_THREADS=1: {one[0]:.3f}, {one[1]:.3f}")
    print(f"  OPENBLAS_NUM_THREADS=2: {two[0]:.3f}, {two[1]:.3f}")
    print(f"  ratio 2 threads / 1 thread: {sum(two) / sum(one):.1f}")


if __name__ == "__main__":
    main()
