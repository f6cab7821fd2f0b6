"""The shipped 162-run sweep on the batched engine against one run at a time, same machine,
interleaved: `.venv/bin/python benchmarks/bench_sweep.py [--repeats N] [--workers W] [--quick]`.

Each repeat runs `run_sweep(scenarios/sweeps/case3_uncertainty.yaml, plant mujoco, workers W)`
with `engine="single"` and `engine="batch"` (order alternated), and, with `--threads`, the batch
in one process on 2 MuJoCo threads as well; prints each time, the median ratio, the load average,
and whether every results.jsonl row is equal (all fields but wall_time_s). `--quick`: runs of 1 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import twir_mj.studies.sweep.run as sweep_run  # noqa: E402
from twir_mj.studies.sweep.run import run_sweep  # noqa: E402

SWEEP = ROOT / "scenarios" / "sweeps" / "case3_uncertainty.yaml"


def quick_sweep(tmp: Path, duration: float) -> Path:
    data = yaml.safe_load(SWEEP.read_text())
    data["base"] = str((SWEEP.parent / data["base"]).resolve())
    data["set"] = dict(data.get("set") or {}) | {"duration": duration}
    path = tmp / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def rows_of(rows: list[dict]) -> dict[str, dict]:
    return {r["id"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", action="store_true", help="also the batch in one process on 2 MuJoCo threads")
    ap.add_argument("--quick", action="store_true", help="runs of 1 s")
    args = ap.parse_args()
    modes = [("single", args.workers, 1), ("batch", args.workers, 1)] + ([("batch", 1, 2)] if args.threads else [])
    times: dict[tuple, list[float]] = {m: [] for m in modes}
    seen: dict[tuple, dict] = {}
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        sweep = quick_sweep(Path(tmp), 1.0) if args.quick else SWEEP
        for i in range(args.repeats):
            for m in (modes if i % 2 == 0 else modes[::-1]):
                engine, workers, threads = m
                sweep_run.BATCH_THREADS = threads
                start = time.perf_counter()
                got = run_sweep(sweep, Path(tmp) / f"{engine}_{workers}_{threads}_{i}", plant="mujoco",
                                workers=workers, engine=engine, provenance={})
                times[m].append(time.perf_counter() - start)
                seen[m] = rows_of(got)
                print(f"  {engine:6s} workers {workers} threads {threads}: {times[m][-1]:6.1f} s "
                      f"(load {os.getloadavg()[0]:.2f})", flush=True)
    base = statistics.median(times[modes[0]])
    for m in modes[1:]:
        print(f"{m[0]} workers {m[1]} threads {m[2]}: {statistics.median(times[m]):.1f} s, "
              f"{base / statistics.median(times[m]):.2f}x faster than single ({base:.1f} s), "
              f"pairs {', '.join(f'{a / b:.2f}' for a, b in zip(times[modes[0]], times[m]))}")
    equal = all(seen[m] == seen[modes[0]] for m in modes)
    print(f"{len(seen[modes[0]])} runs; results {'equal' if equal else 'DIFFER'}; load average "
          f"{os.getloadavg()[0]:.2f} at the end")
    sys.exit(0 if equal else 1)


if __name__ == "__main__":
    main()
