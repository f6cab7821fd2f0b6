"""The output half of the run contract, for every subcommand (docs/reliability.md "Outputs").

1. A folder of the user's (files that are not this command's outputs) is refused, and nothing in
   it changes: `run`, `compare`, `reproduce`, `validate` alike; the committed renders/ folders are
   accepted as the outputs they are.
2. Every output is checked BEFORE any work: an existing file, a file used as a parent folder, a
   place under /proc (read-only even for root, where permission bits are not), the current folder
   for `twir run`. The work function is replaced by one that fails the test if called.
3. `twir plot` reads log.npz and summary.json within bounds and validates them (one line, exit 2),
   and writes its PNGs whole or not at all.
4. `twir linearize` and `twir view` refuse bad options in one line.
Runs are tiny (0.05 s on the analytic plant).
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from twir_mj.output import files as outputs
from twir_mj.output import plots
from twir_mj.cli import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, main
from twir_mj.studies.reproduce.run import REPORT_FILES as REPRODUCE_FILES
from twir_mj.studies.validation.report import REPORT_FILES as VALIDATE_FILES

ROOT = Path(__file__).resolve().parent.parent
TINY = {
    "duration": 0.05,
    "plant": {"perturbation": "none"},
    "initial_state": {"theta": 0.05},
    "reference": {"kind": "setpoint", "x": 0.1},
    "controller": {"kind": "lqr_dob", "gain": "paper_eq45"},
}


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.fixture
def no_work(monkeypatch):
    """Every command's work function, replaced by one that fails: a refusal must come before it."""

    def forbidden(*args, **kwargs):
        raise AssertionError("the work started before the outputs were checked")

    import twir_mj.studies.compare
    import twir_mj.studies.reproduce.run
    import twir_mj.sim.loop
    import twir_mj.studies.validation

    monkeypatch.setattr(twir_mj.sim.loop, "simulate", forbidden)
    monkeypatch.setattr(twir_mj.studies.compare, "compare", forbidden)
    monkeypatch.setattr(twir_mj.studies.reproduce.run, "_run_all", forbidden)
    monkeypatch.setattr(twir_mj.studies.validation, "run_validation", forbidden)


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("twir: error: ")
    return err[0]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (hidden ones included) and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def argv_for(command: str, out: str, scenario: Path) -> list[str]:
    return {
        "run": ["run", str(scenario), "--out", out, "--plant", "analytic"],
        "run --plots": ["run", str(scenario), "--out", out, "--plant", "analytic", "--plots"],
        "compare": ["compare", str(scenario), "--controllers", "lqr,lqr_dob", "--plant", "analytic", "--out", out],
        "reproduce": ["reproduce", "--out", out, "--plant", "analytic", "--workers", "1", "--no-comparator"],
        "validate": ["validate", "--out", out, "--perturbation", "none", "--duration", "0.05"],
        "render": ["render", str(scenario), "-o", out, "--plant", "analytic"],
    }[command]


FOLDER_COMMANDS = ("run", "run --plots", "compare", "reproduce", "validate")

COMPARE_FILES = ["compare.json", "compare.png", "index.html", "provenance.json", "scenario.yaml"]
"""What a compare folder holds (sorted): the comparison and the files that describe it."""


# 1. A user's folder ------------------------------------------------------------------------


@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_a_folder_of_the_users_is_refused_before_any_work(command, tmp_path, scenario, no_work, capsys) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.md").write_text("my own notes\n")
    (mine / "summary.json").write_text("{}")  # one of a run's files is not a run
    before = snapshot(mine)
    assert main(argv_for(command, str(mine), scenario)) == EXIT_BAD_INPUT
    line = one_error_line(capsys)
    assert line.startswith(f"twir: error: --out: {mine} holds files that are not a twir "), line
    assert snapshot(mine) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine", "tiny.yaml"]  # no temporary folder beside


@pytest.mark.parametrize(("folder", "markers", "what"), [
    ("renders", REPRODUCE_FILES, "a twir reproduce"),
    ("renders/validation", VALIDATE_FILES, "a twir validate"),
])
def test_the_committed_renders_are_accepted_as_their_commands_outputs(folder, markers, what) -> None:
    """The default --out folders as committed hold their command's files (and others beside):
    the check takes them as earlier outputs, so `twir reproduce --out renders` still works."""
    path = ROOT / folder
    assert all((path / m).is_file() for m in markers)
    assert outputs.check_output_folder(path, markers, what=what) == path.resolve()


def test_the_names_a_run_may_replace_are_the_names_twir_run_writes() -> None:
    """outputs.RUN_OUTPUT_NAMES (what `twir run` replaces whole) is a set of exact names: each file
    run.py, plots.py and the describing files write, and nothing else (no glob, no folder)."""
    import re

    from twir_mj.output import provenance
    from twir_mj.output import report_html

    src = ROOT / "twir_mj"
    plot_names = set(re.findall(r'out / "([^"/]+)"', (src / "output" / "plots.py").read_text()))
    run_names = set(re.findall(r'tmp / "([^"/]+)"', (src / "commands" / "run.py").read_text()))
    assert set(plots.PLOT_FILES) <= plot_names and {"path.png", "traction.png"} <= plot_names
    assert {"log.npz", "summary.json", "video.mp4"} <= run_names
    written = plot_names | run_names | {provenance.SCENARIO_YAML, provenance.PROVENANCE_JSON, report_html.INDEX_HTML}
    assert outputs.RUN_OUTPUT_NAMES == written


def test_an_earlier_run_with_its_plots_is_replaced_whole(tmp_path, scenario, capsys) -> None:
    """The other side of the refusal: a folder of twir run's own files (plots included) is replaced."""
    out = tmp_path / "o"
    assert main(argv_for("run --plots", str(out), scenario)) == EXIT_OK
    assert outputs.foreign_entry(out) is None
    old = (out / "provenance.json").read_bytes()
    assert main(argv_for("run", str(out), scenario)) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "log.npz", "provenance.json", "scenario.yaml",
                                                     "summary.json"]
    assert (out / "provenance.json").read_bytes() != old


def test_compare_replaces_its_own_files_and_keeps_the_users(tmp_path, scenario, capsys) -> None:
    out = tmp_path / "cmp"
    assert main(argv_for("compare", str(out), scenario)) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == COMPARE_FILES
    (out / "notes.md").write_text("kept\n")
    assert main(["compare", str(scenario), "--controllers", "lqr", "--plant", "analytic", "--out", str(out)]) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == sorted(COMPARE_FILES + ["notes.md"])
    assert list(json.loads((out / "compare.json").read_text())) == ["lqr"]  # the new comparison
    assert (out / "notes.md").read_text() == "kept\n"


def test_compare_writes_both_files_or_neither(tmp_path, scenario, monkeypatch, capsys) -> None:
    import twir_mj.studies.compare

    def broken_plot(results, path):
        raise RuntimeError("plot failed")

    monkeypatch.setattr(twir_mj.studies.compare, "plot_compare", broken_plot)
    out = tmp_path / "cmp"
    assert main(argv_for("compare", str(out), scenario)) == EXIT_FAILURE
    assert not out.exists()  # compare.json (written first) did not stay alone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.yaml"]


def test_reproduce_leaves_out_as_it_was_when_it_fails(tmp_path, monkeypatch) -> None:
    import twir_mj.studies.reproduce.run as rp

    def broken_report(*args, **kwargs):
        raise RuntimeError("report failed")

    def some_figures(rs, out):
        out.mkdir(parents=True, exist_ok=True)
        (out / "fig4_states.png").write_bytes(b"a figure")
        return [out / "fig4_states.png"]

    monkeypatch.setattr(rp, "_run_all", lambda scenarios, plants, progress, jobs: {p: {} for p in plants})
    monkeypatch.setattr(rp, "evaluate_claims", lambda runs: ([], {}))
    monkeypatch.setattr("twir_mj.studies.reproduce.figures.write_figures", some_figures)
    monkeypatch.setattr("twir_mj.studies.reproduce.report.write_report", broken_report)
    out = tmp_path / "repro"
    out.mkdir()
    for name in REPRODUCE_FILES:
        (out / name).write_text("earlier\n")
    with pytest.raises(RuntimeError, match="report failed"):
        rp.reproduce(out, ["analytic"], comparator=False)
    assert snapshot(out) == {name: b"earlier\n" for name in REPRODUCE_FILES}  # no figure of the failed call
    assert sorted(p.name for p in tmp_path.iterdir()) == ["repro"]


# 2. Outputs checked up front ---------------------------------------------------------------


def _bad_places(tmp_path: Path) -> dict[str, tuple[str, str]]:
    """Places no output can go: (path, what the error says)."""
    afile = tmp_path / "afile"
    afile.write_text("a file\n")
    return {
        "a file": (str(afile), "exists and is not a directory"),
        "under a file": (str(afile / "sub"), "(Not a directory)"),
        "under /proc": ("/proc/twir-no-such/out", "cannot write"),
    }


@pytest.mark.parametrize("place", ["a file", "under a file", "under /proc"])
@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_an_output_folder_that_cannot_be_written_is_refused_before_any_work(
        command, place, tmp_path, scenario, no_work, capsys) -> None:
    path, says = _bad_places(tmp_path)[place]
    assert main(argv_for(command, path, scenario)) == EXIT_BAD_INPUT
    line = one_error_line(capsys)
    assert line.startswith("twir: error: --out: ") and says in line, line
    assert (tmp_path / "afile").read_text() == "a file\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "tiny.yaml"]


@pytest.mark.parametrize(("target", "says"), [
    ("afile/clip.mp4", "exists and is not a directory"),
    ("/proc/twir-no-such/clip.mp4", "cannot write"),
    ("clip.avi", "expected a file name ending in .mp4"),
    ("adir", "expected a file name ending in .mp4"),
])
def test_render_checks_its_output_before_running(target, says, tmp_path, scenario, no_work, capsys) -> None:
    (tmp_path / "afile").write_text("a file\n")
    (tmp_path / "adir.mp4").mkdir()
    path = target if target.startswith("/") else str(tmp_path / target)
    assert main(argv_for("render", path, scenario)) == EXIT_BAD_INPUT
    line = one_error_line(capsys)
    assert line.startswith("twir: error: -o: ") and says in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir.mp4", "afile", "tiny.yaml"]


def test_render_onto_a_folder_named_mp4_is_refused(tmp_path, scenario, no_work, capsys) -> None:
    (tmp_path / "adir.mp4").mkdir()
    assert main(argv_for("render", str(tmp_path / "adir.mp4"), scenario)) == EXIT_BAD_INPUT
    assert "is a directory" in one_error_line(capsys)


@pytest.mark.parametrize("out", [".", ".."])
def test_run_into_the_current_folder_or_above_is_refused_before_the_run(out, tmp_path, scenario, no_work,
                                                                        monkeypatch, capsys) -> None:
    """An empty current folder passes the user's-folder check, but a run's folder is replaced whole
    by a rename, which `.` cannot be: refused at once, not after the run (as it was)."""
    here = tmp_path / "empty" / "here"
    here.mkdir(parents=True)
    monkeypatch.chdir(here)
    assert main(argv_for("run", out, scenario)) == EXIT_BAD_INPUT
    assert "is the current folder or one above it" in one_error_line(capsys)
    assert not any(here.iterdir()) and sorted(p.name for p in here.parent.iterdir()) == ["here"]


def test_compare_into_an_empty_current_folder_writes_there(tmp_path, scenario, monkeypatch, capsys) -> None:
    """Where files are moved in one by one (compare, plot, reproduce, validate), `.` is a place."""
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert main(argv_for("compare", ".", scenario)) == EXIT_OK
    assert sorted(p.name for p in here.iterdir()) == COMPARE_FILES


# 3. twir plot: a bounded, validating reader; PNGs whole or not at all ----------------------


def run_dir(tmp_path: Path, scenario: Path) -> Path:
    out = tmp_path / "run"
    assert main(argv_for("run", str(out), scenario)) == EXIT_OK
    return out


def log_arrays(d: Path) -> dict[str, np.ndarray]:
    with np.load(d / "log.npz") as npz:
        return {k: npz[k] for k in npz.files}


def _replace(key: str, value):
    def change(log: dict) -> None:
        log[key] = value
    return change


def _drop(key: str):
    def change(log: dict) -> None:
        del log[key]
    return change


LOG_CASES = {  # name: (change to a valid log, the error's KEY: expected … as it must read)
    "1-D x": (_replace("x", np.zeros(5)), "x: expected an array of shape (N, 6) (got (5,))"),
    "x of 5 columns": (_replace("x", np.zeros((51, 5))), "x: expected an array of shape (N, 6) (got (51, 5))"),
    "shorter u": (_replace("u", np.zeros((7, 2))), "u: expected 51 rows, as t has (got 7)"),
    "string t": (_replace("t", np.array(["a"] * 51)), "t: expected real numbers (got dtype <U1)"),
    "complex d_hat": (_replace("d_hat", np.zeros((51, 2), complex)), "d_hat: expected real numbers (got dtype complex128)"),
    "2-D t": (_replace("t", np.zeros((51, 1))), "t: expected an array of shape (N,) (got (51, 1))"),
    "one row": (lambda log: log.update({k: v[:1] for k, v in log.items()}), "t: expected at least 2 rows (got 1)"),
    "no pos_xy": (_drop("pos_xy"), "pos_xy: expected the arrays t, x, x_ref, dx_ref, u, d_true, d_hat, pos_xy of `twir run` (missing pos_xy)"),
    "bad wheel_contact": (_replace("wheel_contact", np.zeros((51, 2))), "wheel_contact: expected an array of shape (N, 2, 2) (got (51, 2))"),
}


@pytest.mark.parametrize("case", list(LOG_CASES))
def test_plot_refuses_a_log_it_cannot_draw_in_one_line(case, tmp_path, scenario, capsys) -> None:
    d = run_dir(tmp_path, scenario)
    log = log_arrays(d)
    change, expected = LOG_CASES[case]
    change(log)
    np.savez(d / "log.npz", **log)
    before = snapshot(d)
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    assert one_error_line(capsys) == f"twir: error: {d}/log.npz: {expected}"
    assert snapshot(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "tiny.yaml"]


def test_plot_refuses_an_object_array_without_unpickling_it(tmp_path, scenario, capsys) -> None:
    d = run_dir(tmp_path, scenario)
    log = log_arrays(d)
    log["x"] = np.array([object()] * 51, dtype=object)
    np.savez(d / "log.npz", **log)  # pickled: np.load(allow_pickle=False) must never get there
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    assert one_error_line(capsys) == f"twir: error: {d}/log.npz: x: expected real numbers (got dtype object)"


def _npy_header_only(shape: tuple[int, ...]) -> bytes:
    """A .npy of float64 that declares `shape` and holds no data."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return buf.getvalue()


def test_plot_refuses_a_declared_huge_shape_before_allocating_it(tmp_path, scenario, capsys) -> None:
    """x declares 10¹² rows (48 TB) in a few bytes: refused from its header, nothing allocated."""
    d = run_dir(tmp_path, scenario)
    log = log_arrays(d)
    del log["x"]
    buf = io.BytesIO()
    np.savez(buf, **log)
    with zipfile.ZipFile(buf, "a") as zf:
        zf.writestr("x.npy", _npy_header_only((10**12, 6)))
    (d / "log.npz").write_bytes(buf.getvalue())
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    line = one_error_line(capsys)
    assert line.startswith(f"twir: error: {d}/log.npz: x: expected an array of the size it declares"), line


def test_plot_refuses_a_zip_bomb_from_the_declared_sizes(tmp_path, scenario, monkeypatch, capsys) -> None:
    """A compressed member that expands far past the bound is refused from the zip's headers."""
    d = run_dir(tmp_path, scenario)
    log = log_arrays(d)
    log["x_true"] = np.zeros((300_000, 6))  # 14 MB of zeros, about 14 KB compressed
    np.savez_compressed(d / "log.npz", **log)
    assert (d / "log.npz").stat().st_size < 1 << 20
    monkeypatch.setattr(plots, "MAX_LOG_BYTES", 1 << 20)
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    assert one_error_line(capsys) == f"twir: error: {d}/log.npz: (file): expected at most 1 MiB of arrays uncompressed"


def test_plot_refuses_a_log_larger_than_the_bound(tmp_path, scenario, monkeypatch, capsys) -> None:
    d = run_dir(tmp_path, scenario)
    monkeypatch.setattr(plots, "MAX_LOG_BYTES", 1000)
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    assert one_error_line(capsys) == f"twir: error: {d}/log.npz: (file): expected a log.npz of at most 0 MiB"


@pytest.mark.parametrize("kind", ["directory", "fifo", "not a zip", "a bare .npy"])
def test_plot_refuses_a_log_npz_that_is_not_an_archive(kind, tmp_path, scenario, capsys) -> None:
    d = run_dir(tmp_path, scenario)
    (d / "log.npz").unlink()
    if kind == "directory":
        (d / "log.npz").mkdir()
    elif kind == "fifo":
        os.mkfifo(d / "log.npz")  # reading it would block forever: never opened blocking
    elif kind == "not a zip":
        (d / "log.npz").write_bytes(b"PK\x03\x04 truncated")
    else:
        np.save(d / "x.npy", np.zeros(3))
        (d / "x.npy").rename(d / "log.npz")
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    line = one_error_line(capsys)
    expected = {"directory": "expected a regular file (got a directory)", "fifo": "expected a regular file (got a FIFO)"}
    assert line.startswith(f"twir: error: {d}/log.npz: (file): {expected.get(kind, 'expected a .npz archive')}"), line
    assert not list(d.glob("*.png"))


SUMMARY_CASES = {
    "a list": (b"[1, 2]", "(top level): expected a JSON object (got list)"),
    "not JSON": (b"{not json", "line 1: expected JSON, as `twir run` writes"),
    "not UTF-8": (b'{"a": "\xff"}', "(file): expected UTF-8 text (byte at offset 7 is not)"),
    "deep": (b"[" * 100_000, "(file): expected JSON, as `twir run` writes"),
    "status a number": (b'{"status": 3}', "status: expected a string (got int)"),
    "t_end a string": (b'{"status": "fell", "t_end": "1"}', "t_end: expected a finite number of seconds"),
    "t_end huge": (b'{"t_end": ' + b"9" * 400 + b"}", "t_end: expected a finite number of seconds"),
}


@pytest.mark.parametrize("case", list(SUMMARY_CASES))
def test_plot_refuses_a_summary_it_cannot_use_in_one_line(case, tmp_path, scenario, capsys) -> None:
    d = run_dir(tmp_path, scenario)
    content, expected = SUMMARY_CASES[case]
    (d / "summary.json").write_bytes(content)
    before = snapshot(d)
    capsys.readouterr()
    assert main(["plot", str(d)]) == EXIT_BAD_INPUT
    assert one_error_line(capsys) == f"twir: error: {d}/summary.json: {expected}"
    assert snapshot(d) == before


def test_plot_writes_its_pngs_whole_or_not_at_all(tmp_path, scenario, monkeypatch, capsys) -> None:
    """A failure at the third figure leaves no PNG of this call (nor a temporary folder)."""
    d = run_dir(tmp_path, scenario)
    before = snapshot(d)
    real, calls = plots.save_figure, []

    def failing_third(fig, path):
        calls.append(path)
        if len(calls) == 3:
            raise RuntimeError("disk full")
        return real(fig, path)

    monkeypatch.setattr(plots, "save_figure", failing_third)
    assert main(["plot", str(d)]) == EXIT_FAILURE
    assert len(calls) == 3 and all(p.parent != d for p in calls)  # drawn elsewhere, not in DIR
    assert snapshot(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "tiny.yaml"]
    monkeypatch.setattr(plots, "save_figure", real)
    assert main(["plot", str(d)]) == EXIT_OK
    assert sorted(p.name for p in d.glob("*.png")) == sorted(plots.PLOT_FILES)


def test_plot_title_text_is_escaped_not_parsed_as_mathtext(tmp_path, scenario, capsys) -> None:
    """A scenario name with `$…$` (Matplotlib's mathtext: a bad formula raises when drawn) or
    control characters is drawn as text."""
    d = run_dir(tmp_path, scenario)
    summary = json.loads((d / "summary.json").read_text())
    summary.update(scenario="a $\\frac{$ b\n\x00" + "x" * 500, status="diverged")
    (d / "summary.json").write_text(json.dumps(summary))
    assert main(["plot", str(d)]) == EXIT_OK
    assert sorted(p.name for p in d.glob("*.png")) == sorted(plots.PLOT_FILES)


# 4. linearize and view: bad options in one line --------------------------------------------


@pytest.mark.parametrize(("argv", "says"), [
    (["linearize", "--perturbation", "case9"], "--perturbation: expected one of"),
    (["view", "paper_case1", "--speed", "nan"], "--speed: expected"),
    (["view", "paper_case1", "--speed", "-1"], "--speed: expected"),
    (["view", "paper_case1", "--duration", "inf"], "--duration: (value): expected a positive number of seconds"),
    (["view", "nosuch.yaml"], "nosuch.yaml: (file): expected a readable file"),
])
def test_linearize_and_view_refuse_bad_input_in_one_line(argv, says, capsys) -> None:
    assert main(argv) == EXIT_BAD_INPUT
    assert says in one_error_line(capsys)
