"""Study folders describe themselves (issue 21): `twir compare --out`, `twir reproduce` and
`twir validate` write provenance.json, scenario.yaml (compare: the folder is one scenario) and
index.html inside their whole-or-nothing staging; one set of flags (-o/--out, --workers with
--jobs deprecated, defaults outside the committed renders/); progress on stderr off a terminal
(none under --quiet). The validate and reproduce folders' own checks are in test_validate.py and
test_reproduce.py (they reuse those files' runs); runs here are the analytic plant, under 0.5 s.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import assert_page_shows_its_figures

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, build_parser, main
from twir_mj.scenario.overrides import load_with_overrides
from twir_mj.scenario.schema import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SHORT = {
    "name": "short_compare",
    "description": "A short look at two controllers, words of the scenario's own.",
    "duration": 2.0,  # --duration below makes it 0.3 s
    "initial_state": {"theta": 0.1},
    "reference": {"kind": "setpoint", "x": 0.2},
    "controller": {"kind": "lqr_dob"},
}
OVERRIDES = ("--set", "initial_state.theta=0.05", "--seed", "7", "--duration", "0.3")
COMPARE_FOLDER = ["compare.json", "compare.png", "index.html", "provenance.json", "scenario.yaml"]


def _compare_argv(scenario: Path, out: Path | None, *extra: str) -> list[str]:
    argv = ["compare", str(scenario), "--controllers", "lqr,lqr_dob", "--plant", "analytic", *OVERRIDES, *extra]
    return argv + ["-o", str(out)] if out is not None else argv


@pytest.fixture(scope="module")
def compared(tmp_path_factory) -> tuple[Path, Path, list[str]]:
    """One `twir compare ... -o DIR` (sys.argv as a shell would set it): (scenario file, DIR, argv)."""
    work = tmp_path_factory.mktemp("compare")
    scenario = work / "short.yaml"
    scenario.write_text(yaml.safe_dump(SHORT, allow_unicode=True), encoding="utf-8")
    out = work / "cmp"
    argv = _compare_argv(scenario, out)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "argv", ["twir", *argv])
        assert main(argv) == EXIT_OK
    return scenario, out, argv


# 1. Self-describing folders ---------------------------------------------------------------


def test_compare_folder_holds_its_scenario_provenance_and_page(compared) -> None:
    scenario, out, argv = compared
    assert sorted(p.name for p in out.iterdir()) == COMPARE_FOLDER  # no staging folder left beside or inside
    assert sorted(p.name for p in out.parent.iterdir()) == ["cmp", "short.yaml"]
    # scenario.yaml is the scenario as run: the file with --set, --seed and --duration applied
    ran = load_scenario(out / "scenario.yaml")
    assert ran == load_with_overrides(scenario, ["initial_state.theta=0.05"], duration=0.3, seed=7)
    assert (ran.duration, ran.seed, ran.initial_state.theta) == (0.3, 7, 0.05)
    prov = json.loads((out / "provenance.json").read_text(encoding="utf-8"))
    assert prov["command"] == ["twir", *argv]
    assert prov["versions"]["mujoco"] and prov["versions"]["twir_mj"]
    data = json.loads((out / "compare.json").read_text(encoding="utf-8"))
    for m in data.values():  # the overrides reached every controller's run
        assert (m["seed"], m["duration"], m["steps"]) == (7, 0.3, 301)
    page = (out / "index.html").read_text(encoding="utf-8")
    assert 'data-kind="compare"' in page and "Scenario (scenario.yaml)" in page and "Provenance" in page
    assert "short_compare on analytic" in page


def test_compare_page_shows_its_figures_in_chromium(compared, tmp_path) -> None:
    _, out, _ = compared
    dom = assert_page_shows_its_figures(out / "index.html", tmp_path)
    assert dom.count("<img ") >= 1  # compare.png, embedded
    assert "lqr_dob" in dom and "Comparison (compare.json)" in dom


def test_compare_without_out_writes_nothing(tmp_path, monkeypatch, capsys) -> None:
    scenario = tmp_path / "short.yaml"
    scenario.write_text(yaml.safe_dump(SHORT, allow_unicode=True), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert main(_compare_argv(scenario, None)) == EXIT_OK
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.yaml"]
    assert "lqr_dob" in capsys.readouterr().out


@pytest.mark.parametrize("broken", ["provenance.write", "provenance.write_scenario", "report_html.write_index"])
def test_compare_folder_is_whole_or_absent_when_a_description_fails(broken, tmp_path, monkeypatch, capsys) -> None:
    """The new files are written in the same staging: a failure in any leaves no folder at all."""
    import twir_mj.output.provenance
    import twir_mj.output.report_html

    def fail(*args, **kwargs):
        raise RuntimeError(f"{broken} failed")

    module, name = broken.split(".")
    monkeypatch.setattr({"provenance": twir_mj.output.provenance, "report_html": twir_mj.output.report_html}[module], name, fail)
    scenario = tmp_path / "short.yaml"
    scenario.write_text(yaml.safe_dump(SHORT, allow_unicode=True), encoding="utf-8")
    assert main(_compare_argv(scenario, tmp_path / "cmp")) == EXIT_FAILURE
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.yaml"]


def test_compare_into_an_earlier_compare_replaces_every_file(compared, tmp_path, capsys) -> None:
    """A second compare into the folder: its own five files are new, a file of the user's stays."""
    scenario, first, _ = compared
    out = tmp_path / "cmp"
    assert main(_compare_argv(scenario, out)) == EXIT_OK
    (out / "notes.md").write_text("kept\n")
    old = {n: (out / n).read_bytes() for n in COMPARE_FOLDER}
    argv = ["compare", str(scenario), "--controllers", "lqr", "--plant", "analytic", "--duration", "0.1", "-o", str(out)]
    assert main(argv) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == sorted([*COMPARE_FOLDER, "notes.md"])
    assert list(json.loads((out / "compare.json").read_text())) == ["lqr"]
    assert load_scenario(out / "scenario.yaml").duration == 0.1
    assert all((out / n).read_bytes() != old[n] for n in COMPARE_FOLDER)
    assert (out / "notes.md").read_text() == "kept\n"


# 2. One set of flags ----------------------------------------------------------------------


@pytest.mark.parametrize("command", [
    ["compare", "paper_case1", "--controllers", "lqr"], ["reproduce"], ["validate"],
])
def test_out_is_spelled_o_or_out(command) -> None:
    parser = build_parser()
    assert parser.parse_args([*command, "-o", "somewhere"]).out == "somewhere"
    assert parser.parse_args([*command, "--out", "somewhere"]).out == "somewhere"


@pytest.mark.parametrize(("command", "default"), [("reproduce", "reproduction"), ("validate", "validation")])
def test_default_out_is_not_a_committed_folder(command, default) -> None:
    """Run in the checkout without --out, neither command overwrites the committed renders/."""
    assert build_parser().parse_args([command]).out == default
    done = subprocess.run(["git", "-C", str(ROOT), "ls-files", "--", default], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"not a git checkout ({done.stderr.strip()}): which files are committed is unknown")
    assert done.stdout == "", f"{default} holds committed files"


def _fake_reproduce(calls: list[dict]):
    def fake(out, plants, **kwargs):
        calls.append({"out": out, "plants": plants, **kwargs})
        for done in range(4):
            kwargs["progress"](done, 3)
        return {"claims": [], "runs": {}, "gain": {}, "notes": [], "figures": {}}

    return fake


def test_reproduce_takes_workers_and_the_old_jobs_with_a_warning(tmp_path, monkeypatch, capsys) -> None:
    import twir_mj.studies.reproduce.run
    import twir_mj.studies.sweep.executors

    calls: list[dict] = []
    monkeypatch.setattr(twir_mj.studies.reproduce.run, "reproduce", _fake_reproduce(calls))
    monkeypatch.setattr(twir_mj.studies.sweep.executors, "usable_cpus", lambda: 8)
    assert main(["reproduce", "--workers", "3", "--plant", "analytic", "-o", str(tmp_path / "r")]) == EXIT_OK
    assert "deprecated" not in capsys.readouterr().err
    assert main(["reproduce", "--jobs", "2", "--plant", "analytic", "-o", str(tmp_path / "r")]) == EXIT_OK
    err = capsys.readouterr().err
    assert "twir: warning: --jobs is deprecated" in err and "--workers" in err
    assert main(["reproduce", "--plant", "analytic"]) == EXIT_OK
    assert [c["workers"] for c in calls] == [3, 2, 4]
    assert calls[2]["out"] == Path("reproduction") and calls[0]["plants"] == ["analytic"]
    assert all(c["provenance"]["command"] for c in calls)  # collected by the command, as it starts


def test_reproduce_workers_are_capped_at_the_cpus(monkeypatch, tmp_path, capsys) -> None:
    import twir_mj.studies.reproduce.run
    import twir_mj.studies.sweep.executors

    calls: list[dict] = []
    monkeypatch.setattr(twir_mj.studies.reproduce.run, "reproduce", _fake_reproduce(calls))
    monkeypatch.setattr(twir_mj.studies.sweep.executors, "usable_cpus", lambda: 2)
    assert main(["reproduce", "--workers", "16", "-o", str(tmp_path / "r")]) == EXIT_OK
    assert main(["reproduce", "-o", str(tmp_path / "r")]) == EXIT_OK
    assert [c["workers"] for c in calls] == [2, 2]
    assert "capped at 2" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--workers", "--jobs"])
def test_reproduce_refuses_no_workers_in_one_line(flag, tmp_path, monkeypatch, capsys) -> None:
    import twir_mj.studies.reproduce.run

    monkeypatch.setattr(twir_mj.studies.reproduce.run, "reproduce", _fake_reproduce(calls := []))
    assert main(["reproduce", flag, "0", "-o", str(tmp_path / "r")]) == EXIT_BAD_INPUT
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("twir: warning:")]
    assert err == ["twir: error: --workers: expected a positive number of processes (got 0)"]
    assert calls == [] and not any(tmp_path.iterdir())


# 3. Progress everywhere -------------------------------------------------------------------


def test_compare_progress_is_plain_lines_off_a_terminal_and_none_when_quiet(compared, tmp_path, capsys) -> None:
    scenario, _, _ = compared
    assert main(_compare_argv(scenario, None)) == EXIT_OK
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("compare short_compare [analytic]: ")]
    assert 1 < len(lines) <= 10 and lines[-1].split(": ", 1)[1].startswith("100 % (602/602 step)"), lines
    assert main(["--quiet", *_compare_argv(scenario, None)]) == EXIT_OK
    assert capsys.readouterr().err == ""


def test_reproduce_progress_is_plain_lines_off_a_terminal_and_none_when_quiet(tmp_path, monkeypatch, capsys) -> None:
    import twir_mj.studies.reproduce.run

    monkeypatch.setattr(twir_mj.studies.reproduce.run, "reproduce", _fake_reproduce([]))
    assert main(["reproduce", "-o", str(tmp_path / "r")]) == EXIT_OK
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("reproduce: ")]
    assert [ln.split(" (", 1)[1].split(")")[0] for ln in lines] == ["1/3 run", "2/3 run", "3/3 run"], lines
    assert main(["--quiet", "reproduce", "-o", str(tmp_path / "r")]) == EXIT_OK
    assert capsys.readouterr().err == ""


def test_reproduce_counts_every_run(monkeypatch) -> None:
    """_run_all reports (0, n) first, then (k, n) after the k-th run, in this process and in a pool."""
    import twir_mj.studies.reproduce.run as rp

    monkeypatch.setattr(rp, "_simulate", lambda sc, plant: RuntimeError("not run"))
    scenarios = [load_scenario(ROOT / "scenarios" / f"paper_case{i}.yaml") for i in (1, 2)]
    seen: list[tuple[int, int]] = []
    runs = rp._run_all(scenarios, ["analytic", "mujoco"], lambda d, t: seen.append((d, t)), 1)
    assert seen == [(k, 4) for k in range(5)]
    assert list(runs) == ["analytic", "mujoco"] and list(runs["mujoco"]) == ["paper_case1", "paper_case2"]
