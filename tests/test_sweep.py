"""Sweeps: expansion (grid × seeded draws × controllers), resumable results, workers, the report,
and the linear theory's prediction it draws."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.controllers.paper import PAPER_K
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER, Perturbation
from twir_mj.model.stability import closed_loop_matrix, spectral_radius
from twir_mj.studies.sweep import RESULTS_FILE, SweepSpec, expand, read_results, run_sweep

ROOT = Path(__file__).resolve().parent.parent
TS = 1e-3


def sweep_file(tmp_path: Path, **over) -> Path:
    data = {
        "base": str(ROOT / "scenarios" / "paper_case1.yaml"),
        "set": {"duration": 0.05},
        "controllers": ["lqr_dob", "lqr"],
        "grid": {"initial_state.theta": [0.1, 0.2]},
    } | over
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_expansion_is_grid_times_draws_times_controllers_and_latin_hypercube_fills_every_stratum() -> None:
    spec = SweepSpec.model_validate({
        "base": "paper_case1", "controllers": ["lqr", "lqr_dob"], "grid": {"a.b": [1, 2, 3]},
        "random": {"n": 8, "seed": 3, "ranges": {"plant.friction": [0.5, 1.0], "x.y": [0.0, 8.0]}},
    })
    runs = expand(spec)
    assert len(runs) == 3 * 8 * 2 and len({r.id for r in runs}) == len(runs)
    draws = [r.values["x.y"] for r in runs if r.values["a.b"] == 1 and r.controller == "lqr"]
    assert sorted(int(v) for v in draws) == list(range(8))  # one draw in each [k, k+1) of [0, 8)
    assert [r.values for r in expand(spec)] == [r.values for r in runs]  # seeded: the same draws


def test_a_killed_sweep_resumes_with_every_run_exactly_once_and_workers_agree(tmp_path: Path) -> None:
    path = sweep_file(tmp_path)
    one = tmp_path / "one"
    rows = run_sweep(path, one, plant="analytic", workers=1)
    assert len(rows) == 4 and all(r["status"] == "completed" for r in rows)
    # A kill mid-write: the last line torn, one run lost.
    lines = (one / RESULTS_FILE).read_text().splitlines()
    (one / RESULTS_FILE).write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])
    again = run_sweep(path, one, plant="analytic", workers=1)
    whole = []
    for line in (one / RESULTS_FILE).read_text().splitlines():
        try:
            whole.append(json.loads(line)["id"])
        except ValueError:  # the torn line stays, skipped by readers
            pass
    assert sorted(whole) == sorted(r["id"] for r in again) and len(read_results(one)) == 4  # each once
    two = tmp_path / "two"
    parallel = run_sweep(path, two, plant="analytic", workers=2)
    strip = lambda rs: {r["id"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in rs}  # noqa: E731
    assert strip(parallel) == strip(rows)


def test_a_run_invalid_only_in_combination_is_recorded_as_failed_and_the_sweep_goes_on(tmp_path: Path) -> None:
    """Each value is valid in some run; two combinations are not a whole number of periods."""
    path = sweep_file(tmp_path, controllers=["lqr"], set={},
                      grid={"duration": [0.01, 0.0105], "control_period": [0.001, 0.0015]})
    rows = run_sweep(path, tmp_path / "o", plant="analytic")
    assert [r["status"] for r in rows] == ["completed", "failed", "failed", "completed"]
    assert all("duration: expected a whole number of control periods" in r["reason"] for r in rows[1:3])


def test_twir_sweep_writes_results_summary_and_maps_and_rejects_bad_input(tmp_path: Path, capsys) -> None:
    path = sweep_file(tmp_path, grid={"plant.perturbation_scale.M": [0.0, 1.0], "plant.perturbation_scale.l": [0.0, 3.0]},
                      controllers=["lqr_dob"])
    data = yaml.safe_load(path.read_text())
    data["set"] |= {"plant.perturbation": "case3"}
    path.write_text(yaml.safe_dump(data))
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--plant", "analytic", "--workers", "1",
                 "--quiet"]) == EXIT_OK
    summary = (tmp_path / "o" / "summary.md").read_text()
    assert "predicted unstable" in summary and (tmp_path / "o" / "map_lqr_dob.png").stat().st_size > 0
    bad = sweep_file(tmp_path, controllers=["pid"])
    assert main(["sweep", str(bad), "--out", str(tmp_path / "b")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "controllers" in err and "sweep.yaml" in err
    assert not (tmp_path / "b").exists()


def test_sampled_loop_without_observer_matches_the_continuous_poles() -> None:
    """For the slow poles (|λ| T_s ≪ 1), |λ(Φ − ΓK)| = e^{Re λ(A − BK) T_s} to O((|λ| T_s)²): an
    independent check of the sampled loop (the fast ones, |λ| T_s ~ 0.6, differ at first order)."""
    A, B = linear_ab(PAPER)
    cont = np.linalg.eigvals(A - B @ PAPER_K)
    slow = cont[np.abs(cont) * TS < 0.01]
    disc = np.sort(np.abs(np.linalg.eigvals(closed_loop_matrix(PAPER, PAPER, PAPER_K, TS, observer=False))))[-len(slow):]
    assert len(slow) == 4
    np.testing.assert_allclose(disc, np.sort(np.exp(slow.real * TS)), atol=(0.01**2))


def test_linear_theory_puts_the_observer_loop_boundary_between_150_and_300_percent_of_delta_l() -> None:
    dl = 0.1  # the case-3 Δl [m]
    assert spectral_radius(PAPER, PAPER, PAPER_K, TS) < 1
    assert spectral_radius(Perturbation(dl=1.5 * dl).apply(PAPER), PAPER, PAPER_K, TS) < 1.001
    assert spectral_radius(Perturbation(dl=3.0 * dl).apply(PAPER), PAPER, PAPER_K, TS) > 1.1
    # a heavier body alone (ΔM × 5) keeps it stable: the estimate's recursion I − PΓ barely moves
    assert spectral_radius(Perturbation(dM=5 * 1.235).apply(PAPER), PAPER, PAPER_K, TS) < 1


@pytest.mark.parametrize("name", ["case3_uncertainty", "case3_mass_com", "monte_carlo"])
def test_shipped_sweeps_load_and_expand(name: str) -> None:
    from twir_mj.studies.sweep.spec import load_sweep

    spec, base, _ = load_sweep(ROOT / "scenarios" / "sweeps" / f"{name}.yaml")
    assert len(expand(spec)) >= 40 and base["name"] == "paper_case3"


def test_another_plant_or_set_into_the_same_out_is_refused_and_force_starts_afresh(tmp_path: Path) -> None:
    """A resume never reuses another sweep's runs: another plant or `set` into the same --out is
    refused (it once appended to results.jsonl); with force the folder starts afresh."""
    from twir_mj.errors import UsageError

    path = sweep_file(tmp_path, controllers=["lqr"], grid={"initial_state.theta": [0.1]})
    out = tmp_path / "o"
    first = run_sweep(path, out, plant="analytic")
    with pytest.raises(UsageError, match="holds another sweep .on analytic, not mujoco"):
        run_sweep(path, out, plant="mujoco")
    again = run_sweep(path, out, plant="mujoco", force=True)
    assert first[0]["id"] != again[0]["id"] and again[0]["plant"] == "mujoco"
    assert list(read_results(out)) == [again[0]["id"]]  # the analytic run's line is gone
    data = yaml.safe_load(path.read_text())
    data["set"]["duration"] = 0.06
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(UsageError, match="another sweep file"):
        run_sweep(path, out, plant="mujoco")
    third = run_sweep(path, out, plant="mujoco", force=True)
    assert third[0]["id"] not in (first[0]["id"], again[0]["id"]) and list(read_results(out)) == [third[0]["id"]]


def test_a_huge_sweep_is_refused_before_it_is_built(tmp_path: Path, capsys) -> None:
    grid = {f"k{i}.v": list(range(40)) for i in range(6)}  # 40⁶ = 4.1e9 runs
    path = sweep_file(tmp_path, grid=grid)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert "at most" in capsys.readouterr().err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_sweep_killed_mid_way_with_workers_reruns_to_every_run_exactly_once(tmp_path: Path, sig: int) -> None:
    path = sweep_file(tmp_path, set={"duration": 0.4}, grid={"initial_state.theta": [0.05 * i for i in range(1, 9)]})
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "twir_mj", "sweep", str(path), "--out", str(out), "--plant", "analytic", "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / RESULTS_FILE).is_file() and len((out / RESULTS_FILE).read_bytes().splitlines()) >= 3:
            break
        time.sleep(0.02)
    children = _children(proc.pid)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    killed = len(read_results(out))
    assert 3 <= killed < 16, "the sweep finished before the kill: make its runs longer"
    for pid in children:  # the pool's workers go with it (SIGKILL: they die with their parent)
        for _ in range(200):
            if not Path(f"/proc/{pid}").exists() or "zombie" in _state(pid):
                break
            time.sleep(0.05)
        else:
            pytest.fail(f"worker {pid} outlived its sweep")
    assert main(["sweep", str(path), "--out", str(out), "--plant", "analytic", "--workers", "2"]) == EXIT_OK
    ids = []
    for line in (out / RESULTS_FILE).read_text().splitlines():
        try:
            ids.append(json.loads(line)["id"])
        except ValueError:  # a line torn by the kill stays, skipped by readers
            pass
    assert len(ids) == len(set(ids)) == 16


def _children(pid: int) -> list[int]:
    found = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(line.split(":\t", 1) for line in status.read_text().splitlines() if ":\t" in line)
        except OSError:
            continue
        if fields.get("PPid", "").strip() == str(pid):
            found.append(int(status.parent.name))
    return found


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return "zombie"


def test_a_map_cell_holds_every_run_of_the_axes_it_does_not_show() -> None:
    """Two axes on the map, a third beside them: a cell of 3 runs is completed when all 3 are,
    MIXED when 1 of 3 is (label 1/3 and that run's final |x|), and fell when none is."""
    from twir_mj.studies.sweep.report import MIXED, STATUS_CODES, map_cells

    def row(x: float, y: float, z: float, status: str, fx: float = 0.01) -> dict:
        return {"controller": "lqr_dob", "values": {"a": x, "b": y, "c": z}, "status": status,
                "final_error": {"x": fx} if status == "completed" else None}

    rows = [row(0.0, 0.0, z, "completed", 0.01 * (1 + z)) for z in (0.0, 1.0, 2.0)]
    rows += [row(1.0, 0.0, 0.0, "completed", 0.5), row(1.0, 0.0, 1.0, "fell"), row(1.0, 0.0, 2.0, "fell")]
    rows += [row(0.0, 1.0, z, "fell") for z in (0.0, 1.0, 2.0)]
    xv, yv, status, labels, several = map_cells(rows, "lqr_dob", "a", "b")
    assert xv == [0.0, 1.0] and yv == [0.0, 1.0] and several
    assert status[0, 0] == STATUS_CODES["completed"] and labels[0, 0] == "3/3\n2.0e-02"  # median of 0.01, 0.02, 0.03
    assert status[0, 1] == MIXED and labels[0, 1] == "1/3\n5.0e-01"
    assert status[1, 0] == STATUS_CODES["fell"] and labels[1, 0] == "0/3\nfell"
    assert np.isnan(status[1, 1])  # no run there
