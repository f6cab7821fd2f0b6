"""What a sweep's folder holds and says (issue 21): the base's controller kind names a sweep
without `controllers:`; the theory's boundary for every kind whose loop it models, "not
applicable" with why for the rest; a fingerprint that refuses another sweep in one line and
`--force`, which starts afresh removing only the sweep's own files; "N done, M to run"; a one-axis
figure; the plant stated; progress lines; provenance, the sweep file's copy, the resolved base,
index.html (opened in headless Chromium); `--set` overrides of the base; -o, --workers, --plant."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_page_shows_its_figures

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.controllers.paper import PAPER_K
from twir_mj.controllers.registry import BUILTIN_KINDS, build_controller, controller_spec
from twir_mj.scenario.schema import load_scenario
from twir_mj.studies.sweep import FINGERPRINT_FILE, RESULTS_FILE, SWEEP_COPY, read_results
from twir_mj.studies.sweep.report import AXIS_FIGURE, theory_loop

ROOT = Path(__file__).resolve().parent.parent
CASE1 = str(ROOT / "scenarios" / "paper_case1.yaml")
SCALE_M, SCALE_L = "plant.perturbation_scale.M", "plant.perturbation_scale.l"


def sweep_file(tmp_path: Path, name: str = "sweep.yaml", **over) -> Path:
    """A tiny sweep: 2 × 2 runs of 3 ms on case 1 (its controller: lqr_dob)."""
    data = {"base": CASE1, "set": {"duration": 0.003}, "grid": {"initial_state.theta": [0.1, 0.2],
                                                                "initial_state.psi": [0.0, 0.1]}} | over
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def sweep(path: Path, out: Path, *extra: str, quiet: bool = True) -> int:
    return main(["sweep", str(path), "-o", str(out), "--plant", "analytic", "--workers", "1",
                 *(["--quiet"] if quiet else []), *extra])


def one_error(capsys, rc: int, *words: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == EXIT_BAD_INPUT and len(err) == 1 and err[0].startswith("twir: error: "), err
    for w in words:
        assert w in err[0], err[0]
    return err[0]


# 1. the report --------------------------------------------------------------------------------
def test_a_sweep_without_controllers_is_named_by_the_base_scenarios_kind_and_states_the_plant(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert sweep(sweep_file(tmp_path), out) == EXIT_OK
    names = sorted(p.name for p in out.iterdir())
    assert "map_lqr_dob.png" in names and not any("None" in n for n in names), names
    summary = (out / "summary.md").read_text()
    assert "| lqr_dob |" in summary and "None" not in summary
    assert "Plant: analytic." in summary and "Base scenario: paper_case1.yaml" in summary
    assert {r["controller"] for r in read_results(out).values()} == {None}  # results.jsonl as ever


def test_a_controller_kind_set_by_an_axis_names_each_runs_column_and_map(tmp_path: Path) -> None:
    out = tmp_path / "o"
    path = sweep_file(tmp_path, grid={"controller.kind": ["lqr", "tracking"], "initial_state.theta": [0.1, 0.2]})
    assert sweep(path, out) == EXIT_OK
    assert (out / "map_lqr.png").is_file() and (out / "map_tracking.png").is_file()
    assert not (out / "map_lqr_dob.png").exists()


@pytest.mark.parametrize("kind", BUILTIN_KINDS)  # python: no default factory
def test_the_theory_applies_to_each_kind_whose_sampled_loop_it_models(kind: str) -> None:
    """Static linear feedback near upright with the unfiltered compound observer (the *_dob
    kinds) or without one: the theory's loop; the robust kinds' Q-filter is a state it lacks."""
    loop = theory_loop(build_controller(controller_spec(kind=kind), 1e-3))
    if kind.endswith("_robust"):
        assert isinstance(loop, str) and loop.startswith("not applicable: its Q-filter"), loop
        return
    K, observer = loop
    assert observer == kind.endswith("_dob") and K.shape == (2, 6)
    if kind in ("lqr", "lqr_dob", "tracking", "tracking_dob"):
        np.testing.assert_array_equal(K, PAPER_K)
    if kind == "pd_cascade_dob":  # its equivalent gain: the law's own Jacobian near upright
        from twir_mj.controllers.baselines import PDCascade
        from twir_mj.signals.references import RefSample

        law, h = PDCascade(), 1e-6
        ref = RefSample(np.zeros(6), np.zeros(6))
        jac = np.column_stack([law.command(0.0, h * e, ref) / h for e in np.eye(6)])
        np.testing.assert_allclose(-jac, K, atol=1e-9)


def test_a_robust_kind_without_its_q_filter_is_the_observer_loop_again() -> None:
    spec = controller_spec(kind="lqr_dob_robust", q_bandwidth=None)
    K, observer = theory_loop(build_controller(spec, 1e-3))
    assert observer and np.array_equal(K, PAPER_K)


def test_the_boundary_is_drawn_on_every_map_the_theory_applies_to_and_not_applicable_is_said(
        tmp_path: Path, monkeypatch) -> None:
    import twir_mj.studies.sweep.report as report

    drawn: dict[str, bool] = {}
    real = report._map
    def spy(rows: list, c: str, kx: str, ky: str, theory, path: Path) -> Path:
        drawn[c] = theory is not None
        return real(rows, c, kx, ky, theory, path)

    monkeypatch.setattr(report, "_map", spy)
    path = sweep_file(tmp_path, controllers=["lqr_dob", "pd_cascade_dob", "lqr", "lqr_dob_robust"],
                      set={"duration": 0.003, "plant.perturbation": "case3"},
                      grid={SCALE_M: [0.0, 1.0], SCALE_L: [0.0, 3.0]})
    assert sweep(path, tmp_path / "o") == EXIT_OK
    assert drawn == {"lqr": True, "lqr_dob": True, "pd_cascade_dob": True, "lqr_dob_robust": False}
    summary = (tmp_path / "o" / "summary.md").read_text()
    assert re.search(r"- lqr_dob_robust: not applicable: its Q-filter .*q_bandwidth", summary), summary
    assert re.search(r"- lqr \(without observer.*\): \d+ % predicted unstable", summary)
    assert re.search(r"- pd_cascade_dob \(with the compound observer.*\): \d+ % predicted unstable", summary)


def test_a_one_axis_sweep_draws_completion_and_final_error_against_it_and_no_axis_says_why(tmp_path: Path) -> None:
    out = tmp_path / "o"
    path = sweep_file(tmp_path, controllers=["lqr_dob", "lqr"], grid={"initial_state.theta": [0.1, 0.2, 0.3]})
    assert sweep(path, out) == EXIT_OK
    summary = (out / "summary.md").read_text()
    assert (out / AXIS_FIGURE).stat().st_size > 10_000 and f"]({AXIS_FIGURE})" in summary
    assert "No map: a map needs two grid axes (this sweep has one)" in summary and not list(out.glob("map_*"))
    random = sweep_file(tmp_path, "random.yaml", grid={}, random={"n": 2, "ranges": {"initial_state.theta": [0.1, 0.2]}})
    assert sweep(random, tmp_path / "r") == EXIT_OK
    assert "None: a map needs two grid axes" in (tmp_path / "r" / "summary.md").read_text()


# the fingerprint, --force, "N done, M to run" ------------------------------------------------
def test_a_rerun_says_how_many_are_done_and_how_many_to_run(tmp_path: Path, capsys) -> None:
    path, out = sweep_file(tmp_path), tmp_path / "o"
    assert sweep(path, out) == EXIT_OK
    assert capsys.readouterr().out.splitlines()[0] == "4 runs: 0 done, 4 to run"
    lines = (out / RESULTS_FILE).read_text().splitlines()
    (out / RESULTS_FILE).write_text("\n".join(lines[:3]) + "\n")  # one run lost
    assert sweep(path, out) == EXIT_OK
    assert capsys.readouterr().out.splitlines()[0] == "4 runs: 3 done, 1 to run"
    assert sweep(path, out) == EXIT_OK
    first, second = capsys.readouterr().out.splitlines()[:2]
    assert first == "4 runs: 4 done, 0 to run" and second.startswith("4 runs: 4 completed")


def test_another_sweep_or_plant_into_the_same_out_is_one_line_and_force_removes_only_the_sweeps_files(
        tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    first = sweep_file(tmp_path, "first.yaml", controllers=["lqr_dob", "lqr"])
    assert sweep(first, out) == EXIT_OK
    (out / "notes.txt").write_text("mine\n")  # a file of the user's beside the sweep's
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    second = sweep_file(tmp_path, "second.yaml", controllers=["lqr"])
    one_error(capsys, sweep(second, out), "--out:", "holds another sweep (another sweep file", "--force")
    rc = main(["sweep", str(first), "-o", str(out), "--plant", "mujoco", "--workers", "1", "--quiet"])
    one_error(capsys, rc, "holds another sweep (on analytic, not mujoco)")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing written
    assert sweep(second, out, "--force") == EXIT_OK
    assert capsys.readouterr().out.startswith("4 runs: 0 done, 4 to run")
    assert not (out / "map_lqr_dob.png").exists() and (out / "notes.txt").read_text() == "mine\n"
    assert {r["controller"] for r in read_results(out).values()} == {"lqr"} and len(read_results(out)) == 4
    assert (out / SWEEP_COPY).read_bytes() == second.read_bytes()
    assert "notes.txt" not in json.loads((out / FINGERPRINT_FILE).read_text())["files"]


def test_a_folder_of_an_earlier_version_without_a_fingerprint_is_resumed_when_its_runs_are_this_sweeps(
        tmp_path: Path, capsys) -> None:
    path, out = sweep_file(tmp_path), tmp_path / "o"
    assert sweep(path, out) == EXIT_OK
    for p in out.iterdir():
        if p.name not in (RESULTS_FILE, "summary.md", "map_lqr_dob.png"):
            p.unlink()
    capsys.readouterr()
    assert sweep(path, out) == EXIT_OK and capsys.readouterr().out.startswith("4 runs: 4 done, 0 to run")
    (out / FINGERPRINT_FILE).unlink()
    one_error(capsys, sweep(sweep_file(tmp_path, "other.yaml", set={"duration": 0.004}), out),
              "holds another sweep's results (none of its 4 runs")


# 2. progress ------------------------------------------------------------------------------------
def test_off_a_terminal_a_line_per_tenth_of_the_runs_and_none_with_quiet(tmp_path: Path, capsys) -> None:
    path = sweep_file(tmp_path, controllers=["lqr_dob", "lqr"], grid={"initial_state.theta": [0.05 * i for i in range(1, 6)]})
    assert sweep(path, tmp_path / "o", quiet=False) == EXIT_OK
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 10 and all(re.fullmatch(rf"sweep: {10 * (i + 1)} % \({i + 1}/10 run\), .* elapsed.*", line)
                                  for i, line in enumerate(err)), err
    assert sweep(path, tmp_path / "q") == EXIT_OK and capsys.readouterr().err == ""


# 3. a self-describing folder --------------------------------------------------------------------
def test_the_folder_holds_provenance_the_sweep_file_the_resolved_base_and_an_index(tmp_path: Path) -> None:
    path, out = sweep_file(tmp_path), tmp_path / "o"
    assert sweep(path, out, "--set", "initial_state.x=0.05") == EXIT_OK
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["command"] == ["twir", "sweep", str(path), "-o", str(out), "--plant", "analytic", "--workers", "1",
                               "--quiet", "--set", "initial_state.x=0.05"], prov["command"]
    assert "versions" in prov and prov["started_utc"]
    assert (out / SWEEP_COPY).read_bytes() == path.read_bytes()
    base = load_scenario(out / "scenario.yaml")
    assert base == load_scenario(CASE1).model_copy(update={"initial_state": base.initial_state})
    assert base.initial_state.x == 0.05
    html = (out / "index.html").read_text()
    assert 'data-kind="sweep"' in html and "summary.md" in html and html.count("<img ") >= 1
    files = json.loads((out / FINGERPRINT_FILE).read_text())["files"]
    assert set(files) == {p.name for p in out.iterdir()}  # every file there is one the sweep lists as its own


def test_the_sweep_page_shows_its_figures_in_headless_chromium(tmp_path: Path) -> None:
    path = sweep_file(tmp_path, controllers=["lqr_dob"], set={"duration": 0.003, "plant.perturbation": "case3"},
                      grid={SCALE_M: [0.0, 1.0], SCALE_L: [0.0, 1.0]})
    out = tmp_path / "o"
    assert sweep(path, out) == EXIT_OK
    dom = assert_page_shows_its_figures(out / "index.html", tmp_path)
    assert "map_lqr_dob" in dom and "provenance" in dom.lower()


# 4. overrides of the base -----------------------------------------------------------------------
def test_set_overrides_the_base_enters_the_fingerprint_and_is_refused_on_a_key_the_sweep_sets(
        tmp_path: Path, capsys) -> None:
    path = sweep_file(tmp_path)
    assert sweep(path, tmp_path / "a") == EXIT_OK
    assert sweep(path, tmp_path / "b", "--set", "reference.x=0.5") == EXIT_OK
    a, b = read_results(tmp_path / "a"), read_results(tmp_path / "b")
    assert not set(a) & set(b)  # other ids: another context
    fa = sorted(r["final_error"]["x"] for r in a.values())
    fb = sorted(r["final_error"]["x"] for r in b.values())
    assert fa != fb and load_scenario(tmp_path / "b" / "scenario.yaml").reference.x == 0.5  # applied
    one_error(capsys, sweep(path, tmp_path / "a", "--set", "reference.x=0.5"), "other --set overrides")
    one_error(capsys, sweep(path, tmp_path / "c", "--set", "initial_state.theta=0.3"),
              "--set initial_state.theta=0.3: initial_state.theta: expected a key the sweep does not set",
              "grid.initial_state.theta")
    one_error(capsys, sweep(path, tmp_path / "c", "--set", "duration=1"), "set.duration")
    one_error(capsys, sweep(path, tmp_path / "c", "--set", "plant.fricton=1"),
              "twir: error: --set plant.fricton=1: plant.fricton: unknown key")
    one_error(capsys, sweep(sweep_file(tmp_path, controllers=["lqr"]), tmp_path / "c", "--set",
                            "controller.gain=paper_eq45"), "expected no controller key")
    one_error(capsys, sweep(path, tmp_path / "c", "--set", "nokey"), "--set nokey", "expected KEY=VALUE")
    assert not (tmp_path / "c").exists()


def test_one_dotted_key_implementation() -> None:
    import twir_mj.studies.sweep.expansion as expansion
    import twir_mj.studies.sweep.spec as spec
    from twir_mj.scenario import overrides

    for module in (spec, expansion):  # the overrides' keys and the sweep's entries
        assert not hasattr(module, "_set_key") and module.set_key is overrides.set_key


def test_the_old_names_of_the_sweep_resolve() -> None:
    """`twir_mj.sweep` is the package's face (each public name from its module); a name that moved
    out of `twir_mj.studies.sweep.spec` is still found there, with a DeprecationWarning."""
    import importlib
    import sys
    import warnings

    import twir_mj.studies.sweep as package
    import twir_mj.studies.sweep.run as run_module

    sys.modules.pop("twir_mj.sweep", None)  # the alias warns when first imported
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = importlib.import_module("twir_mj.sweep")
    assert old is package and any("twir_mj.studies.sweep" in str(w.message) for w in caught)
    for name, module in package._FACE.items():
        assert getattr(package, name) is getattr(importlib.import_module(module), name)
    assert set(package.__all__) <= set(package._FACE)
    import twir_mj.studies.sweep.spec as spec

    with pytest.warns(DeprecationWarning, match="twir_mj.studies.sweep.run.run_sweep"):
        assert spec.run_sweep is run_module.run_sweep
    assert not hasattr(spec, "no_such_name")


# 5. the shared options --------------------------------------------------------------------------
def test_out_workers_and_plant_are_the_shared_options(capsys) -> None:
    from twir_mj.cli import build_parser

    args = build_parser().parse_args(["sweep", "s.yaml", "-o", "d", "--workers", "2", "--plant", "analytic"])
    assert (args.out, args.workers, args.plant, args.overrides, args.force) == ("d", 2, "analytic", [], False)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", "s.yaml"])  # --out is required
    assert "-o" in capsys.readouterr().err
