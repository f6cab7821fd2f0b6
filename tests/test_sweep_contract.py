"""The contract of `twir sweep` (docs/reliability.md, "Sweeps"): every value recorded as applied is
applied; a folder of the user's is never written into; what a sweep expands to and what is read
back are bounded; the report copes with any recorded rows; a damaged results.jsonl is resumed
with every run exactly once; a key or value that makes every run invalid is bad input (exit 2,
one line, nothing written), a combination that is invalid is that run's result."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.studies.sweep import MAX_LINE_BYTES, RESULTS_FILE, expand, load_sweep, read_results, run_sweep, validate_runs

ROOT = Path(__file__).resolve().parent.parent
CASE1 = str(ROOT / "scenarios" / "paper_case1.yaml")


def sweep_file(tmp_path: Path, name: str = "sweep.yaml", **over) -> Path:
    data = {"base": CASE1, "set": {"duration": 0.02}, "controllers": ["lqr_dob", "lqr"],
            "grid": {"initial_state.theta": [0.1, 0.2]}} | over
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def sweep(path: Path, out: Path, *extra: str) -> int:
    """`twir sweep` on the analytic plant in this process, without progress lines (--quiet: stderr
    then holds only what these tests assert; tests/test_sweep_outputs.py checks the progress)."""
    return main(["sweep", str(path), "--out", str(out), "--plant", "analytic", "--workers", "1", "--quiet", *extra])


def refused(capsys, rc: int, *words: str) -> str:
    """Assert exit 2 with one line `twir: error: …` holding `words`; return it."""
    err = capsys.readouterr().err
    assert rc == EXIT_BAD_INPUT, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twir: error: "), err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def result_ids(out: Path) -> list[str]:
    """The ids of the whole result lines of out/results.jsonl, in file order (bad lines left out)."""
    ids = []
    for raw in (out / RESULTS_FILE).read_bytes().split(b"\n"):
        try:
            row = json.loads(raw.decode("utf-8"))
        except ValueError:
            continue
        if isinstance(row, dict) and isinstance(row.get("id"), str) and "status" in row:
            ids.append(row["id"])
    return ids


# 1. every value recorded as applied is applied ------------------------------------------------
def test_a_controller_option_axis_is_applied_to_the_kind_that_controllers_names(tmp_path: Path) -> None:
    path = sweep_file(tmp_path, set={"duration": 0.3}, controllers=["lqr_dob_robust"],
                      grid={"controller.q_bandwidth": [0.001, 1000.0]})
    rows = run_sweep(path, tmp_path / "o", plant="analytic")
    assert [r["values"]["controller.q_bandwidth"] for r in rows] == [0.001, 1000.0]
    assert all(r["status"] == "completed" for r in rows)
    assert rows[0]["rms_error"] != rows[1]["rms_error"]  # the two bandwidths made two different runs


def test_an_option_that_a_named_kind_lacks_or_a_kind_set_beside_controllers_is_refused(tmp_path: Path, capsys) -> None:
    path = sweep_file(tmp_path, controllers=["lqr_dob", "lqr_dob_robust"], grid={"controller.q_bandwidth": [1.0, 10.0]})
    refused(capsys, sweep(path, tmp_path / "o"), "sweep.yaml: grid.controller.q_bandwidth:",
            "not an option of controller kind 'lqr_dob'")
    path = sweep_file(tmp_path, set={"duration": 0.02, "controller.kind": "lqr"})
    refused(capsys, sweep(path, tmp_path / "o"), "set.controller.kind:", "controllers")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("over", [
    {"grid": {"initial_state.theta": [0.1]}, "random": {"n": 2, "ranges": {"initial_state.theta": [0.1, 0.2]}}},
    {"grid": {"initial_state": [0.1], "initial_state.theta": [0.1]}},
    {"set": {"duration": 0.02, "initial_state.theta": 0.1}},
])
def test_a_key_set_twice_is_refused_so_no_recorded_value_is_overwritten(tmp_path: Path, capsys, over: dict) -> None:
    refused(capsys, sweep(sweep_file(tmp_path, **over), tmp_path / "o"), "expected each scenario key set")
    assert not (tmp_path / "o").exists()


# 2. a folder of the user's is never written into ----------------------------------------------
def test_a_folder_of_the_users_is_refused_and_an_earlier_sweeps_is_resumed(tmp_path: Path, capsys) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "summary.md").write_text("my notes\n")
    refused(capsys, sweep(sweep_file(tmp_path), mine), "--out:", "not a twir sweep")
    assert (mine / "summary.md").read_text() == "my notes\n" and sorted(os.listdir(mine)) == ["summary.md"]
    out = tmp_path / "o"
    assert sweep(sweep_file(tmp_path), out) == EXIT_OK
    before = (out / RESULTS_FILE).read_bytes()
    assert sweep(sweep_file(tmp_path), out) == EXIT_OK  # an earlier sweep's folder: resumed, nothing to run
    assert (out / RESULTS_FILE).read_bytes() == before


# 3. bounds --------------------------------------------------------------------------------------
def test_an_aliased_string_under_many_axes_is_refused_before_anything_is_built(tmp_path: Path, capsys) -> None:
    """The audit's file: one 10,000-character string aliased as the value of 1,000 unknown axes,
    100 draws: 1 GB of results.jsonl before; refused now before anything is built (no wall-time
    bound here: that is flaky on a loaded machine; the refusal and the absent folder are the contract)."""
    axes = "\n".join(f"  k{i}.v: [*s]" for i in range(1, 1000))
    text = (f"base: {CASE1}\nset: {{duration: 0.02}}\ngrid:\n  k0.v: [&s {'x' * 10_000}]\n{axes}\n"
            "random: {n: 100, ranges: {initial_state.theta: [0.1, 0.2]}}\n")
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    assert len(text) < 40_000
    refused(capsys, sweep(path, tmp_path / "o"), "bomb.yaml: grid", "characters")
    assert not (tmp_path / "o").exists()


def test_workers_are_capped_at_the_usable_cpus_and_the_cap_is_said(tmp_path: Path, capsys, monkeypatch) -> None:
    import twir_mj.studies.sweep.executors as sx

    sizes: list[int] = []

    class Pool(sx.ProcessPoolExecutor):
        def __init__(self, max_workers: int, **kw) -> None:
            sizes.append(max_workers)
            super().__init__(max_workers=max_workers, **kw)

    monkeypatch.setattr(sx, "ProcessPoolExecutor", Pool)
    monkeypatch.setattr(sx, "usable_cpus", lambda: 2)
    path = sweep_file(tmp_path, grid={"initial_state.theta": [0.05, 0.1, 0.15, 0.2]})
    rc = main(["sweep", str(path), "--out", str(tmp_path / "o"), "--plant", "analytic", "--workers", "16", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == EXIT_OK and err == ["twir: note: --workers 16: capped at 2, the CPUs this process may use"]
    assert sizes == [2]


@pytest.mark.parametrize("kind", ["directory", "fifo"])
def test_a_results_file_that_is_not_a_regular_file_is_refused_without_blocking(tmp_path: Path, kind: str) -> None:
    """Run in a child process with a timeout, so that a read that blocks (opening a FIFO with no
    writer does) is a failure of this test, not a hung test run."""
    out = tmp_path / "o"
    out.mkdir()
    if kind == "directory":
        (out / RESULTS_FILE).mkdir()
    else:
        os.mkfifo(out / RESULTS_FILE)
    argv = [sys.executable, "-m", "twir_mj", "sweep", str(sweep_file(tmp_path)), "--out", str(out),
            "--plant", "analytic", "--workers", "1", "--quiet"]
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL, cwd=ROOT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"twir sweep blocked on a {kind} as {RESULTS_FILE} (killed after 60 s)")
    lines = done.stderr.strip().splitlines()
    assert done.returncode == EXIT_BAD_INPUT, done.stderr
    assert len(lines) == 1 and lines[0].startswith("twir: error: "), done.stderr
    got = {"directory": "a directory", "fifo": "a FIFO"}[kind]
    assert f"{RESULTS_FILE}: (file): expected a regular file (got {got})" in lines[0], lines[0]
    assert os.listdir(out) == [RESULTS_FILE]


# 4. the report copes; a damaged results.jsonl is resumed ---------------------------------------
def test_a_value_out_of_range_for_every_run_is_refused_and_the_report_copes_with_any_rows(tmp_path: Path, capsys) -> None:
    path = sweep_file(tmp_path, controllers=["lqr_dob"],
                      grid={"plant.perturbation_scale.M": [0.0, 20.0], "plant.perturbation_scale.l": [0.0, 1.0]})
    refused(capsys, sweep(path, tmp_path / "o"), "grid.plant.perturbation_scale.M:", "less than or equal to 10")
    from twir_mj.studies.sweep.report import write_report

    kx, ky = "plant.perturbation_scale.M", "plant.perturbation_scale.l"
    rows = [
        {"id": "a", "values": {kx: 0.0, ky: 0.0}, "controller": "lqr_dob", "status": "completed",
         "final_error": {"x": 0.1, "psi": "oops"}},
        {"id": "b", "values": {kx: 20.0, ky: "high"}, "controller": "lqr_dob", "status": "failed"},  # no figures
        {"id": "c", "values": {kx: "x", ky: 1.0}, "controller": None, "status": "fell", "final_error": None},
        {"id": "d", "values": {kx: 1, ky: True}, "controller": "lqr_dob", "status": "diverged", "reason": ["?"]},
    ]
    out = tmp_path / "r"
    paths = write_report(rows, [kx, ky], out, title="t", base_plant={"perturbation": "case3"})
    text = (out / "summary.md").read_text()
    assert "4 runs: 1 completed, 1 fell, 1 diverged, 1 failed" in text and "Not computed" in text
    assert [p.name for p in paths] == ["summary.md", "map_base.png", "map_lqr_dob.png"]  # a row without its kind


DAMAGE = {
    "no status": lambda line: json.dumps({k: v for k, v in json.loads(line).items() if k != "status"}).encode(),
    "id a list": lambda line: json.dumps(json.loads(line) | {"id": [json.loads(line)["id"]]}).encode(),
    "values not a mapping": lambda line: json.dumps(json.loads(line) | {"values": [1, 2]}).encode(),
    "values not its id's": lambda line: json.dumps(json.loads(line) | {"values": {"initial_state.theta": 9}}).encode(),
    "torn in θ": lambda line: json.dumps(json.loads(line) | {"reason": "θ π"}, ensure_ascii=False).encode()[:-6],
    "too long": lambda line: line[:-1] + b', "pad": "' + b"x" * MAX_LINE_BYTES + b'"}',
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_line_is_skipped_with_one_warning_and_its_run_is_run_again(tmp_path: Path, capsys, damage: str) -> None:
    path, out = sweep_file(tmp_path), tmp_path / "o"
    assert sweep(path, out) == EXIT_OK
    lines = (out / RESULTS_FILE).read_bytes().splitlines()
    damaged = json.loads(lines[1])["id"]
    lines[1] = DAMAGE[damage](lines[1])
    (out / RESULTS_FILE).write_bytes(b"\n".join(lines) + b"\n")
    capsys.readouterr()
    assert sweep(path, out) == EXIT_OK
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("twir: warning: ") and "1 bad line skipped (line 2:" in err[0], err
    after = (out / RESULTS_FILE).read_bytes().splitlines()
    assert after[:4] == lines and len(after) == 5 and json.loads(after[4])["id"] == damaged  # that run, once more
    assert sorted(read_results(out)) == sorted(r.id for r in expand_of(path))


def expand_of(path: Path, plant: str = "analytic"):
    from twir_mj.studies.sweep.expansion import context_digest

    spec, base, _ = load_sweep(path)
    return expand(spec, context_digest(base, spec, plant))


def test_a_torn_last_line_is_cut_off_once_and_later_resumes_are_quiet(tmp_path: Path, capsys) -> None:
    path, out = sweep_file(tmp_path), tmp_path / "o"
    assert sweep(path, out) == EXIT_OK
    data = (out / RESULTS_FILE).read_bytes()
    last = data[:-1].rfind(b"\n") + 1
    (out / RESULTS_FILE).write_bytes(data[:last] + "{\"id\": \"θ".encode()[:-1])  # torn inside θ, no newline
    capsys.readouterr()
    for _ in range(2):
        assert sweep(path, out) == EXIT_OK
        assert capsys.readouterr().err == ""
        assert (out / RESULTS_FILE).read_bytes().endswith(b"\n")
    ids = result_ids(out)
    assert len(ids) == len(set(ids)) == 4 and len(read_results(out)) == 4


# 5. a key or value that makes every run invalid is bad input; duplicates are refused ------------
def test_a_typo_axis_is_refused_up_front_naming_the_sweep_file_and_the_axis(tmp_path: Path, capsys) -> None:
    path = sweep_file(tmp_path, grid={"plant.fricton": [0.5, 1.0]})
    refused(capsys, sweep(path, tmp_path / "o"), "sweep.yaml: grid.plant.fricton: unknown key")
    path = sweep_file(tmp_path, random={"n": 3, "ranges": {"actuator.latency_periods": [0.0, 2.0]}}, grid={})
    refused(capsys, sweep(path, tmp_path / "o"), "random.ranges.actuator.latency_periods:", "integer")
    path = sweep_file(tmp_path, set={"duration": 0.02, "sensor.noise": 1})
    refused(capsys, sweep(path, tmp_path / "o"), "set.sensor.noise: unknown key")
    path = sweep_file(tmp_path, grid={"initial_state.theta": [0.1, 2.0]})
    refused(capsys, sweep(path, tmp_path / "o"), "grid.initial_state.theta:", "initial_state.theta = 2.0")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("over", [
    {"grid": {"initial_state.theta": [0.1, 0.1]}},
    {"grid": {"actuator.latency_periods": [1, 1.0]}},
    {"random": {"n": 3, "ranges": {"initial_state.theta": [0.1, 0.1]}}},
    {"random": {"n": 3, "ranges": {}}},
])
def test_identical_runs_are_refused(tmp_path: Path, capsys, over: dict) -> None:
    refused(capsys, sweep(sweep_file(tmp_path, **over), tmp_path / "o"), "sweep.yaml: ")
    assert not (tmp_path / "o").exists()


def test_every_run_is_validated_with_each_controller_design_solved_once(tmp_path: Path, monkeypatch) -> None:
    """A random sweep of 2,000 runs on an LQR-designed gain: every run's scenario validated, the
    design (~12 ms) solved once, not per run."""
    import twir_mj.controllers.paper as control

    calls = []
    lqr_gain = control.lqr_gain
    monkeypatch.setattr(control, "lqr_gain", lambda *a: calls.append(1) or lqr_gain(*a))
    path = sweep_file(tmp_path, controllers=["lqr"], grid={},
                      set={"duration": 0.02, "controller.gain": {"lqr": {"Q": [1, 1, 1, 1, 1, 1], "R": [1, 1]}}},
                      random={"n": 2000, "ranges": {"initial_state.theta": [0.0, 0.3], "plant.friction": [0.5, 1.0]}})
    spec, base, source = load_sweep(path)
    runs = expand(spec)
    t = time.perf_counter()
    durations = validate_runs(spec, base, runs, str(path), source)
    elapsed = time.perf_counter() - t
    assert len(durations) == 2000 and set(durations) == {0.02} and len(calls) == 1
    print(f"validated 2000 runs in {elapsed:.2f} s")


# 5. what the plant cannot represent, runs that are the same simulation, shipped names ----------
@pytest.mark.parametrize(("grid", "key", "words"), [
    ({"plant.friction": [0.5, 1.0]}, "grid.plant.friction", ["analytic plant never slips", "a friction of 0.5", "(in every run)"]),
    ({"sensor.model": ["ideal", "imu"]}, "grid.sensor.model", ["for imu", "(in every run with sensor.model = 'imu')"]),
])
def test_a_condition_the_plant_cannot_represent_is_refused_up_front_naming_the_axis(
        tmp_path: Path, capsys, grid: dict, key: str, words: list[str]) -> None:
    path, out = sweep_file(tmp_path, controllers=[], grid=grid), tmp_path / "o"
    line = refused(capsys, sweep(path, out), f"{path}: {key}: expected --plant mujoco", *words)
    assert not out.exists()


def test_a_friction_axis_is_accepted_on_the_plant_that_slips(tmp_path: Path) -> None:
    spec, base, source = load_sweep(sweep_file(tmp_path, controllers=[], grid={"plant.friction": [0.5, 1.0]}))
    assert validate_runs(spec, base, expand(spec), "s.yaml", source, plant="mujoco") == [0.02, 0.02]
    assert validate_runs(spec, base, expand(spec), "s.yaml", source, plant=None) == [0.02, 0.02]  # the schema only


@pytest.mark.parametrize(("over", "key", "words"), [
    ({"grid": {"plant.perturbation": ["none", "case3"], "plant.perturbation_scale.M": [0.0, 1.0]}},
     "grid.plant.perturbation_scale.M", ["plant.perturbation = 'none', plant.perturbation_scale.M = 0.0",
                                         "plant.perturbation = 'none', plant.perturbation_scale.M = 1.0",
                                         "the same plant parameters"]),
    ({"grid": {"seed": [0, 1]}}, "grid.seed", ["seed = 0", "seed = 1", "the seed does nothing"]),
])
def test_runs_that_are_the_same_simulation_are_refused_naming_both(tmp_path: Path, capsys, over: dict, key: str,
                                                                   words: list[str]) -> None:
    path, out = sweep_file(tmp_path, controllers=[], **over), tmp_path / "o"
    line = refused(capsys, sweep(path, out), f"{path}: {key}: expected runs that simulate differently", *words)
    assert "are the same simulation" in line and not out.exists()


def test_a_seed_axis_with_sensor_noise_or_a_scale_of_a_real_perturbation_is_a_sweep(tmp_path: Path) -> None:
    for over in ({"grid": {"seed": [0, 1]}, "set": {"duration": 0.02, "sensor.noise_std.theta": 0.001}},
                 {"grid": {"plant.perturbation_scale.M": [0.0, 1.0]}, "set": {"duration": 0.02, "plant.perturbation": "case3"}}):
        spec, base, source = load_sweep(sweep_file(tmp_path, controllers=[], **over))
        assert len(validate_runs(spec, base, expand(spec), "s.yaml", source, plant="analytic")) == 2


def test_the_seed_matters_exactly_where_something_draws_random_numbers() -> None:
    from twir_mj.scenario.schema import load_scenario, with_changes
    from twir_mj.studies.sweep.expansion import draws_random_numbers, simulation_digest

    sc = load_scenario(CASE1)
    assert not draws_random_numbers(sc)
    assert simulation_digest(sc) == simulation_digest(with_changes(sc, seed=7, description="other words"))
    noisy = with_changes(sc, sensor={"noise_std": {"theta": 1e-3}})
    assert draws_random_numbers(noisy) and simulation_digest(noisy) != simulation_digest(with_changes(noisy, seed=7))
    imu = with_changes(sc, sensor={"model": "imu"})
    assert draws_random_numbers(imu)  # the gyro's and the accelerometer's noise
    quiet = with_changes(sc, sensor={"model": "imu", "imu": {"gyro_noise_std": 0.0, "accel_noise_std": 0.0}})
    assert not draws_random_numbers(quiet)


def test_a_shipped_sweep_is_found_by_the_name_twir_list_prints(tmp_path: Path, capsys) -> None:
    assert main(["list", "sweeps"]) == EXIT_OK
    assert "sweeps/case3_mass_com" in capsys.readouterr().out
    out = tmp_path / "o"
    # the name resolves (the sweep is then refused for an override it sets itself: nothing runs)
    rc = main(["sweep", "sweeps/case3_mass_com", "--out", str(out), "--plant", "analytic", "--quiet",
               "--set", "plant.perturbation_scale.M=1.0"])
    line = refused(capsys, rc, "plant.perturbation_scale.M: expected a key the sweep does not set (its grid.")
    assert "No such file" not in line and not out.exists()
    refused(capsys, main(["sweep", "sweeps/case3_mass_cmo", "--out", str(out), "--quiet"]),
                   "expected a sweep file or a shipped sweep's name", "sweeps/case3_mass_com")
    assert not out.exists()
