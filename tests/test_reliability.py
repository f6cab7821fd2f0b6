"""The run contract under faults and signals: the physics time asked for, divergence reported as
divergence, outputs complete or absent (never partial, never mixed), SIGINT and SIGTERM handled."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.errors import UsageError
from twir_mj.output.files import PARTIAL_MARK
from twir_mj.model.params import PAPER
from twir_mj.plants.api import zero_disturbance
from twir_mj.plants import AnalyticPlant, MujocoPlant
from twir_mj.scenario.schema import parse_scenario
from twir_mj.sim.loop import simulate
from twir_mj.model.state import NX, S

ROOT = Path(__file__).resolve().parent.parent
BALANCE = {"reference": {"kind": "setpoint"}, "controller": {"kind": "lqr_dob"}, "initial_state": {"theta": 0.1}}


def write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("period, steps", [(0.001, 2), (0.0003, 1), (0.0012, 3), (0.0001, 1), (0.0025, 5)])
def test_mujoco_simulates_exactly_the_control_period(period: float, steps: int) -> None:
    """The physics step is the longest ≤ the model's 0.5 ms that divides T_s; time advances by T_s."""
    plant = MujocoPlant(PAPER)
    plant.reset(np.zeros(NX))
    for _ in range(7):
        plant.advance(np.zeros(2), zero_disturbance, 0.0, period)
    assert plant.physics_steps(period) == steps
    assert plant.data.time == pytest.approx(7 * period, rel=1e-12)
    assert plant.timestep <= 0.0005 + 1e-15


def test_a_run_at_any_period_covers_the_duration_and_agrees_with_the_default_period() -> None:
    """Open loop from a tilt: the body falls the same way whatever the control period (the
    physics step only changes from 0.5 to 0.3 ms), to within the O(h) of the integrator."""
    finals = {}
    for period in (0.001, 0.0003, 0.0012):
        sc = parse_scenario(
            BALANCE | {"duration": 0.3 - 0.3 % period if period == 0.0012 else 0.3, "control_period": period,
                       "controller": {"kind": "lqr", "gain": {"K": [[0] * 6, [0] * 6]}}}
        )
        r = simulate(sc, "mujoco")
        assert r.status == "completed" and r.t_end == pytest.approx(sc.duration, abs=1e-12)
        finals[period] = np.interp(0.288, r.t, r.x[:, S.THETA])
    assert finals[0.0003] == pytest.approx(finals[0.001], abs=2e-3)
    assert finals[0.0012] == pytest.approx(finals[0.001], abs=2e-3)
    assert finals[0.001] > 0.15  # it did fall forward from 0.1 rad (free fall: θ grows)


@pytest.mark.parametrize("plant, reason", [("mujoco", "MuJoCo: Nan, Inf or huge value in CTRL"), ("analytic", "analytic model")])
def test_absurd_sensor_noise_ends_as_diverged_not_completed(tmp_path: Path, plant: str, reason: str, capsys) -> None:
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.5, "sensor": {"noise_std": {"theta": 1e300}}})
    assert main(["run", str(sc), "--out", str(tmp_path / "o"), "--plant", plant]) == EXIT_OK
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["reason"].startswith(reason), summary["reason"]
    assert summary["t_end"] < 0.01
    assert "DIVERGED" in capsys.readouterr().out


def test_a_huge_gain_is_a_diverged_result_with_a_printed_summary(tmp_path: Path, capsys) -> None:
    big = [[-1e12] * 6, [-1e12] * 6]
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.2, "controller": {"kind": "lqr", "gain": {"K": big}}})
    for plant in ("mujoco", "analytic"):
        assert main(["run", str(sc), "--out", str(tmp_path / plant), "--plant", plant]) == EXIT_OK
        assert json.loads((tmp_path / plant / "summary.json").read_text())["status"] == "diverged"
    assert capsys.readouterr().out.count("DIVERGED") == 2


def test_analytic_plant_reports_a_state_it_cannot_take() -> None:
    plant = AnalyticPlant(PAPER)
    x0 = np.zeros(NX)
    x0[S.DPSI] = np.inf
    plant.reset(x0)
    plant.advance(np.zeros(2), zero_disturbance, 0.0, 1e-3)
    assert not np.any(np.isfinite(plant.sense())) and "analytic model" in plant.failure_reason


def test_reset_undoes_the_conditions_of_an_earlier_run() -> None:
    for plant in (MujocoPlant(PAPER), AnalyticPlant(PAPER)):
        plant.reset(np.zeros(NX))
        plant.add_payload(1.0, 0.2)
        plant.set_slope(0.1)
        plant.reset(np.zeros(NX))
        assert plant.params == PAPER
        plant.advance(np.zeros(2), zero_disturbance, 0.0, 0.05)
        assert abs(plant.sense()[S.X]) < 1e-6  # level floor again: upright at rest stays put


def test_out_that_is_a_file_is_bad_input_before_the_run(tmp_path: Path, capsys) -> None:
    (tmp_path / "taken").write_text("x")
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 20.0})
    start = time.perf_counter()
    assert main(["run", str(sc), "--out", str(tmp_path / "taken")]) == EXIT_BAD_INPUT
    assert time.perf_counter() - start < 5.0  # refused before 20 s of simulation (≈ 2.5 s wall)
    assert "--out" in capsys.readouterr().err
    assert (tmp_path / "taken").read_text() == "x"


def test_rerun_replaces_the_whole_folder(tmp_path: Path) -> None:
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    assert main(["run", str(sc), "--out", str(out), "--plant", "analytic", "--plots"]) == EXIT_OK
    assert (out / "state.png").is_file()
    assert main(["run", str(sc), "--out", str(out), "--plant", "analytic"]) == EXIT_OK
    assert {p.name for p in out.iterdir()} == RUN_FOLDER_FILES | DESCRIBING_FILES  # no old plot left
    assert not [p for p in tmp_path.iterdir() if PARTIAL_MARK in p.name]


def test_a_folder_that_is_not_a_run_is_never_replaced(tmp_path: Path, capsys) -> None:
    """--out naming the user's own folder (not empty, not a twir run) is bad input: nothing deleted."""
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "thesis.tex").write_text("months of work")
    assert main(["run", str(sc), "--out", str(mine), "--plant", "analytic"]) == EXIT_BAD_INPUT
    assert "not a twir run" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]
    assert main(["run", str(sc), "--out", str(tmp_path / "empty"), "--plant", "analytic"]) == EXIT_OK


def _tree(folder: Path) -> dict[str, bytes | None]:
    """Every entry under `folder` (hidden ones included): a file's bytes, None for a folder."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


def _refused_untouched(argv: list[str], out: Path, foreign: str, capsys) -> None:
    """`twir run` into `out` is refused in one line naming `foreign`, before the run; nothing changes."""
    before = _tree(out)
    siblings = sorted(p.name for p in out.parent.iterdir())
    assert main(argv) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"twir: error: --out: {out} holds files twir run did not write ({foreign}); "
                   "choose a new or empty folder"], err
    assert _tree(out) == before
    assert sorted(p.name for p in out.parent.iterdir()) == siblings  # no temporary folder left beside


def test_a_run_folder_with_the_users_files_added_is_not_replaced(tmp_path: Path, capsys) -> None:
    """Audit: notes and a data folder put into an earlier run's folder survive a rerun into it (refused)."""
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "V1"
    argv = ["run", str(sc), "--out", str(out), "--plant", "analytic"]
    assert main(argv + ["--plots"]) == EXIT_OK
    (out / "my_notes.md").write_text("keep\n")
    (out / "mydata").mkdir()
    (out / "mydata" / "a.csv").write_text("x\n")
    capsys.readouterr()
    _refused_untouched(argv, out, "my_notes.md", capsys)
    (out / "my_notes.md").unlink()
    _refused_untouched(argv, out, "mydata/", capsys)  # a sub-folder alone: refused too


@pytest.mark.parametrize("name", ["mydata", ".git", "plots"])
def test_a_run_folder_with_a_sub_folder_is_not_replaced(tmp_path: Path, name: str, capsys) -> None:
    """Even an empty sub-folder, a hidden one or one of a plausible name: twir run writes none."""
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    argv = ["run", str(sc), "--out", str(out), "--plant", "analytic"]
    assert main(argv) == EXIT_OK
    (out / name).mkdir()
    capsys.readouterr()
    _refused_untouched(argv, out, f"{name}/", capsys)


def test_a_folder_with_a_log_and_a_summary_of_the_users_is_not_replaced(tmp_path: Path, capsys) -> None:
    """Audit: the user's own log.npz and summary.json beside their thesis are not an earlier run."""
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "summary.json").write_text('{"my": "data"}')
    np.savez(proj / "log.npz", a=np.arange(3))
    (proj / "thesis.tex").write_text("months of work")
    argv = ["run", str(sc), "--out", str(proj), "--plant", "analytic"]
    _refused_untouched(argv, proj, "thesis.tex", capsys)
    (proj / "thesis.tex").unlink()  # only a run's names left, but the summary is not a twir one
    _refused_untouched(argv, proj, "summary.json, not a twir run's summary", capsys)


@pytest.mark.parametrize("text", ["[1, 2]", "not json", '{"status": "completed"}',
                                  '{"scenario": "s", "plant": "p", "controller": "c", "status": 1, "steps": 3}',
                                  '{"scenario": "s", "plant": "p", "controller": "c", "status": "completed", "steps": "3"}'])
def test_a_summary_that_is_not_twirs_keeps_the_folder(tmp_path: Path, text: str, capsys) -> None:
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    argv = ["run", str(sc), "--out", str(out), "--plant", "analytic"]
    assert main(argv) == EXIT_OK
    (out / "summary.json").write_text(text)
    capsys.readouterr()
    _refused_untouched(argv, out, "summary.json, not a twir run's summary", capsys)


def test_a_huge_summary_is_not_read_whole(tmp_path: Path, capsys) -> None:
    """summary.json is read within bounds (readers.read_bounded): one over the bound is not twir's."""
    from twir_mj.output.files import MAX_SUMMARY_BYTES

    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    argv = ["run", str(sc), "--out", str(out), "--plant", "analytic"]
    assert main(argv) == EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    (out / "summary.json").write_text(json.dumps(summary | {"pad": "x" * MAX_SUMMARY_BYTES}))
    capsys.readouterr()
    _refused_untouched(argv, out, "summary.json, not a twir run's summary", capsys)


def test_a_link_of_a_runs_name_is_not_replaced(tmp_path: Path, capsys) -> None:
    """A run writes regular files only: a symbolic link (even to a twir file) is the user's."""
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    argv = ["run", str(sc), "--out", str(out), "--plant", "analytic"]
    assert main(argv) == EXIT_OK
    (tmp_path / "mine.png").write_bytes(b"png")
    (out / "state.png").symlink_to(tmp_path / "mine.png")
    capsys.readouterr()
    _refused_untouched(argv, out, "state.png", capsys)


def test_a_folder_filled_after_the_check_is_not_replaced(tmp_path: Path) -> None:
    """commit() checks again: a file put into the run folder during the run stays, and so does the old run."""
    from twir_mj.output.files import RunDirectory

    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    assert main(["run", str(sc), "--out", str(out), "--plant", "analytic"]) == EXIT_OK
    directory = RunDirectory(out)
    tmp = directory.prepare()
    (tmp / "log.npz").write_bytes(b"new")
    (out / "notes.md").write_text("written meanwhile")
    before = _tree(out)
    with pytest.raises(OSError):
        directory.commit()
    assert _tree(out) == before
    assert not [p for p in tmp_path.iterdir() if PARTIAL_MARK in p.name or ".old-" in p.name]


def test_bad_input_found_in_the_run_leaves_no_folder_behind(tmp_path: Path) -> None:
    """A friction change on the analytic plant (found when the run is set up) creates nothing,
    not even --out's parent folders."""
    sc = write(tmp_path / "s.yaml", BALANCE | {"duration": 0.05, "environment": {"friction_change": {"t": 0.01, "friction": 0.5}}})
    assert main(["run", str(sc), "--out", str(tmp_path / "a" / "b" / "c"), "--plant", "analytic"]) == EXIT_BAD_INPUT
    assert not (tmp_path / "a").exists()


def _default_sigint() -> None:
    """In the child before exec: SIGINT at its default. A test run from a non-interactive
    background job (`cmd &` in a script, nohup, some CI runners) inherits SIGINT *ignored*; Python
    then installs no KeyboardInterrupt handler and every child ignores the test's Ctrl-C, which
    the test would read as "every run finished first" (found reproducing the flaky failure)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _twir(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    code = "import sys; from twir_mj.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)


def _complete_run(out: Path) -> dict:
    """The summary of a complete run folder, checking its log is the same run's."""
    names = {p.name for p in out.iterdir()}
    assert RUN_FOLDER_FILES <= names <= RUN_FOLDER_FILES | DESCRIBING_FILES, sorted(names)
    summary = json.loads((out / "summary.json").read_text())
    with np.load(out / "log.npz") as log:
        assert len(log["t"]) == summary["steps"]
    if "scenario.yaml" in names:  # the same run's scenario: its duration gives the log's rows
        from twir_mj.scenario.schema import load_scenario

        rows = load_scenario(out / "scenario.yaml").steps + 1
        assert rows == summary["steps"] if summary["status"] == "completed" else rows >= summary["steps"]
    return summary


RUN_FOLDER_FILES = {"log.npz", "summary.json"}
"""What every run folder holds."""
DESCRIBING_FILES = {"scenario.yaml", "provenance.json", "index.html"}
"""What a run folder may hold besides (written by `twir run` to describe the run), nothing else."""


def test_concurrent_runs_into_one_folder_leave_one_complete_run(tmp_path: Path) -> None:
    a = write(tmp_path / "a.yaml", BALANCE | {"duration": 0.3})
    b = write(tmp_path / "b.yaml", BALANCE | {"duration": 0.4})
    procs = [_twir(["run", str(s), "--out", "o", "--plant", "analytic"], tmp_path) for s in (a, b, a, b)]
    assert [p.wait(120) for p in procs] == [0, 0, 0, 0]
    assert _complete_run(tmp_path / "o")["scenario"] in ("a", "b")
    assert not [p for p in tmp_path.iterdir() if PARTIAL_MARK in p.name or ".old-" in p.name]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_at_any_moment_leaves_the_old_run_or_the_new_one(tmp_path: Path, signum: int) -> None:
    """Kill `twir run` at random moments (seeded): the folder holds the earlier complete run or the
    new complete one, never a mix or a part; no temporary folder stays behind."""
    case = write(tmp_path / "c.yaml", yaml.safe_load((ROOT / "scenarios/paper_case1.yaml").read_text()) | {"duration": 2.0})
    out = tmp_path / "o"
    assert main(["run", str(case), "--out", str(out), "--plant", "analytic"]) == EXIT_OK
    old = _complete_run(out)
    rng = random.Random(signum)
    outcomes = set()
    for delay in [rng.uniform(0.0, 2.5) for _ in range(4)] + [0.05]:
        proc = _twir(["run", str(case), "--out", "o", "--plant", "analytic"], tmp_path)
        time.sleep(delay)
        proc.send_signal(signum)
        rc = proc.wait(120)
        summary = _complete_run(out)
        # 0: it finished first; 1: handled (Ctrl-C, SIGTERM), before the new run was moved into
        # place (the old run stays) or after (while printing); −signum: it came while Python could
        # not handle it (interpreter start-up, before anything was written, or shut-down, after).
        # Whichever: the folder holds one complete run (checked above).
        assert rc in (0, 1, -signum), proc.stderr.read()
        outcomes.add("new" if summary["wall_time_s"] != old["wall_time_s"] else "old")
        old = summary
        assert not [p for p in tmp_path.iterdir() if PARTIAL_MARK in p.name or ".old-" in p.name]
    assert "old" in outcomes  # at least one signal arrived mid-run (0.05 s: during imports/simulation)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_inside_commit_leaves_the_old_run_or_the_new_one(tmp_path: Path, monkeypatch, signum: int) -> None:
    """The moment the random signals of the test above hit about once in a hundred (a few ms of a
    2 s run, longer under load): the signal lands while commit removes the old run it set aside,
    after `--out` was emptied and before the new run is renamed in."""
    import os
    import shutil

    from twir_mj.output import files as outputs

    case = write(tmp_path / "c.yaml", BALANCE | {"duration": 0.05})
    out = tmp_path / "o"
    assert main(["run", str(case), "--out", str(out), "--plant", "analytic"]) == EXIT_OK
    real = shutil.rmtree

    def rmtree_signalled(path, *args, **kwargs):  # the signal arrives here, as it may in a real run
        if ".old-" in str(path):
            os.kill(os.getpid(), signum)
        return real(path, *args, **kwargs)

    monkeypatch.setattr(outputs.shutil, "rmtree", rmtree_signalled)
    old_sigint = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        rc = main(["run", str(case), "--out", str(out), "--plant", "analytic"])
    finally:
        signal.signal(signal.SIGINT, old_sigint)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    assert rc in (EXIT_OK, 1)
    assert out.is_dir(), sorted(p.name for p in tmp_path.iterdir())  # the old run or the new one, not none
    _complete_run(out)
    assert not [p for p in tmp_path.iterdir() if PARTIAL_MARK in p.name or ".old-" in p.name]


# simulate_batch's arguments: a wrong type is named, not an AttributeError deep inside ------------
@pytest.mark.parametrize(
    "call, error, text",
    [
        (lambda sc: ([sc, {"duration": 1.0}], {}), TypeError, "scenarios[1]: expected a twir_mj.scenario.Scenario (got dict)"),
        (lambda sc: (["paper_case1"], {}), TypeError, "scenarios[0]: expected a twir_mj.scenario.Scenario (got str)"),
        (lambda sc: (sc, {}), TypeError, "scenarios: expected a sequence of twir_mj.scenario.Scenario (got Scenario)"),
        (lambda sc: ("paper_case1", {}), TypeError, "scenarios: expected a sequence of twir_mj.scenario.Scenario (got str)"),
        (lambda sc: (3, {}), TypeError, "scenarios: expected a sequence of twir_mj.scenario.Scenario (got int)"),
        (lambda sc: ([sc], {"plant": None}), TypeError, "plant: expected a str (got NoneType)"),
        (lambda sc: ([sc], {"threads": 2.0}), TypeError, "threads: expected an int (got float)"),
        (lambda sc: ([sc], {"threads": True}), TypeError, "threads: expected an int (got bool)"),
        (lambda sc: ([sc], {"progress": "yes"}), TypeError, "progress: expected a callable progress(done, total) or None (got str)"),
        (lambda sc: ([sc], {"mujoco_engine": 1}), TypeError, "mujoco_engine: expected a str (got int)"),
        (lambda sc: ([sc], {"threads": 0}), UsageError, "threads: expected at least 1 (got 0)"),
        (lambda sc: ([sc], {"plant": "gazebo"}), UsageError, "plant: expected one of"),
    ],
    ids=["dict-element", "str-element", "one-scenario", "str", "int", "plant", "threads-float", "threads-bool", "progress",
         "engine", "threads-0", "plant-unknown"],
)
def test_simulate_batch_names_a_wrong_argument(call, error: type, text: str) -> None:
    from twir_mj.batch.engine import simulate_batch

    sc = parse_scenario(BALANCE | {"duration": 0.01}, "s.yaml")
    args, kwargs = call(sc)
    with pytest.raises(error) as info:
        simulate_batch(args, **({"plant": "analytic"} | kwargs))
    assert str(info.value).startswith(text), str(info.value)


def test_simulate_batch_takes_any_iterable_of_scenarios_and_a_numpy_int() -> None:
    from twir_mj.batch.engine import simulate_batch

    sc = parse_scenario(BALANCE | {"duration": 0.01}, "s.yaml")
    results = simulate_batch((s for s in [sc, sc]), "analytic", threads=np.int64(1))
    assert [r.status for r in results] == ["completed", "completed"]
