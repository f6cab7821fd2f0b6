"""Sweeps on the batched engine (`--engine batch`, the local default): each worker steps its share
of the runs in lockstep chunks, and results.jsonl is the one-at-a-time engine's, line for line
(apart from wall_time_s), resumable per chunk."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.errors import UsageError
from twir_mj.studies.sweep import RESULTS_FILE, read_results, run_sweep
from twir_mj.studies.sweep.executors import chunks, execute, execute_batch

ROOT = Path(__file__).resolve().parent.parent


def strip(rows: list[dict]) -> dict[str, dict]:
    return {r["id"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in rows}


SLOW_AXIS = {  # a condition the arrays cannot run: those runs are stepped as their own Environment in
    "mujoco": ("sensor.model", ["ideal", "imu"]),  # the batch (an axis takes scalars only: the analytic
    "analytic": ("actuator.latency_periods", [0, 1]),  # plant's (motor, slope, payload) are mixed in by hand below)
}
MOTOR = {"stall_torque": 3.0, "no_load_speed": 40.0}


def mixed_sweep(tmp_path: Path, plant: str = "analytic") -> Path:
    """Runs that complete, fall (θ0 = 1.2 rad with a 0.2 N·m torque limit), on MuJoCo run on the IMU (which the arrays cannot),
    and are invalid only in combination (0.0105 s is no whole number of 1 ms)."""
    key, values = SLOW_AXIS[plant]
    data = {
        "base": str(ROOT / "scenarios" / "paper_case1.yaml"),
        "controllers": ["lqr_dob", "lqr"],
        "set": {"actuator.torque_limit": 0.2},
        "grid": {"initial_state.theta": [0.1, 1.2], key: values,
                 "duration": [0.3, 0.0105], "control_period": [0.001, 0.0015]},
    }
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
@pytest.mark.parametrize("workers", [1, 2])
def test_batch_sweep_rows_equal_the_single_engines(tmp_path: Path, plant: str, workers: int) -> None:
    path = mixed_sweep(tmp_path, plant)
    single = run_sweep(path, tmp_path / "single", plant=plant, workers=1, engine="single", provenance={})
    batch = run_sweep(path, tmp_path / "batch", plant=plant, workers=workers, engine="batch", provenance={})
    statuses = {r["status"] for r in single}
    assert {"completed", "fell", "failed"} <= statuses, statuses  # what the sweep is meant to cover
    key, values = SLOW_AXIS[plant]
    assert any(r["values"][key] == values[1] and r["status"] == "completed" for r in single)
    assert strip(batch) == strip(single) and len(batch) == 32
    on_disk = [json.loads(line) for line in (tmp_path / "batch" / RESULTS_FILE).read_text().splitlines()]
    assert strip(on_disk) == strip(single)  # the file too, each run once
    assert all(isinstance(r["wall_time_s"], float) for r in on_disk if r["status"] != "failed")


def test_a_partial_results_file_resumes_on_the_batch_engine(tmp_path: Path) -> None:
    path = mixed_sweep(tmp_path)
    out = tmp_path / "o"
    full = run_sweep(path, out, plant="analytic", workers=2, provenance={})
    lines = (out / RESULTS_FILE).read_text().splitlines()
    kept = lines[:11]
    (out / RESULTS_FILE).write_text("\n".join(kept) + "\n" + lines[11][:30])  # a kill mid-chunk: a torn line
    announced = []
    again = run_sweep(path, out, plant="analytic", workers=2, provenance={},
                      announce=lambda done, todo: announced.append((done, todo)))
    assert announced == [(11, 21)]
    ids = [json.loads(line)["id"] for line in (out / RESULTS_FILE).read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 32 and ids[:11] == [json.loads(x)["id"] for x in kept]
    assert strip(again) == strip(full) == strip(list(read_results(out).values()))


def test_a_chunk_whose_batch_raises_is_run_alone_and_gives_the_single_rows(tmp_path: Path, monkeypatch) -> None:
    """A chunk mixing runs the arrays run and runs they cannot (a motor, a slope) gives the single
    rows; a run that raises makes its whole batch raise: the chunk is run again one run at a time,
    so its lines are still the single runs'."""
    import twir_mj.batch.engine as engine

    from twir_mj.studies.sweep.expansion import context_digest, expand, scenario_data
    from twir_mj.studies.sweep.spec import load_sweep

    path = mixed_sweep(tmp_path)
    spec, base, source = load_sweep(path)
    runs = expand(spec, context_digest(base, spec, "analytic"), str(path))[:6]
    tasks = [(scenario_data(base, spec, r, str(path)), f"{source} [{r.id}]", "analytic", r.id) for r in runs]
    tasks[1][0]["actuator"] = dict(tasks[1][0].get("actuator") or {}) | {"motor": MOTOR}
    tasks[4][0]["environment"] = {"slope": {"angle": 0.05}}
    single = [execute(t) for t in tasks]
    assert {r["status"] for r in single} >= {"completed", "fell"}
    assert strip(execute_batch(tasks)) == strip(single)

    def boom(*args, **kwargs):
        raise RuntimeError("a run raised")

    monkeypatch.setattr(engine, "simulate_batch", boom)
    assert strip(execute_batch(tasks)) == strip(single)


def test_chunks_are_whole_rounds_split_where_the_control_period_changes() -> None:
    task = lambda i, period=None: ({"duration": 5.0} | ({"control_period": period} if period else {}), "s", "mujoco", str(i))  # noqa: E731
    sizes = [len(c) for c in chunks([task(i) for i in range(162)], 2)]
    assert sum(sizes) == 162 and max(sizes) <= 32 and len(sizes) >= 8
    mixed = [task(i, 0.001) for i in range(5)] + [task(i, 0.002) for i in range(5, 8)]
    got = list(chunks(mixed, 1, most=32))
    assert [[t[3] for t in c] for c in got] == [["0", "1", "2", "3", "4"], ["5", "6", "7"]]


def test_engine_is_checked(tmp_path: Path, capsys) -> None:
    path = mixed_sweep(tmp_path)
    with pytest.raises(UsageError, match="--engine"):
        run_sweep(path, tmp_path / "a", plant="analytic", engine="fast")
    with pytest.raises(UsageError, match="--engine batch: only with --executor local"):
        run_sweep(path, tmp_path / "b", plant="analytic", engine="batch", executor="ray")
    assert main(["sweep", str(path), "--out", str(tmp_path / "c"), "--engine", "batch", "--executor", "ray"]) == EXIT_BAD_INPUT
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not any((tmp_path / d).exists() for d in "abc")
    assert main(["sweep", str(path), "--out", str(tmp_path / "d"), "--plant", "analytic", "--engine", "single",
                 "--workers", "1", "--quiet"]) == EXIT_OK


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
def test_compare_on_the_batch_engine_gives_the_single_engines_results(plant: str) -> None:
    """compare(engine="batch"): one lockstep batch of the controllers, each log simulate's bit for
    bit and every figure but the timing ones equal (a fall included, and a run on the IMU on MuJoCo)."""
    import numpy as np

    from twir_mj.scenario.schema import load_scenario, with_changes
    from twir_mj.studies.compare import compare

    base = load_scenario(ROOT / "scenarios" / "latency.yaml")  # the observer law falls
    sc = with_changes(base, "short", duration=0.4, **({"sensor": {"model": "imu"}} if plant == "mujoco" else {}))
    kinds = ["lqr_dob", "lqr", "pd_cascade"]
    single, rs = compare(sc, kinds, plant, engine="single")
    batch, rb = compare(sc, kinds, plant, engine="batch")
    timing = {"wall_time_s", "compute_per_step_mean_s", "compute_per_step_max_s", "compute_over_period"}
    assert list(batch) == kinds and {m["status"] for m in single.values()} >= {"fell"}
    for k in kinds:
        assert {a: v for a, v in batch[k].items() if a not in timing} == {a: v for a, v in single[k].items() if a not in timing}
        for field in ("t", "x", "u", "x_ref"):
            np.testing.assert_array_equal(getattr(rb[k], field), getattr(rs[k], field))
    with pytest.raises(UsageError, match="--engine"):
        compare(sc, kinds, plant, engine="fast")
