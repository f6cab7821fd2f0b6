"""A `twir run` folder describes itself: scenario.yaml (the scenario as run, after --set, --seed and
--duration), provenance.json and index.html beside log.npz and summary.json; rerunning its
scenario.yaml gives the same log.npz bit for bit; the page opens in Chromium with its figures;
`twir plot DIR` rewrites the page whole or not at all. The video flags are `twir render`'s
(--camera, --width, --height, --fps, --quality), the --video-* spellings deprecated."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import assert_page_shows_its_figures
from twir_mj.output import plots
from twir_mj.output import report_html
from twir_mj.cli import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, main
from twir_mj.output.files import read_log
from twir_mj.scenario.overrides import load_with_overrides
from twir_mj.resources import resolve_scenario
from twir_mj.scenario.schema import load_scenario

RUN_FOLDER = {"log.npz", "summary.json", "scenario.yaml", "provenance.json", "index.html"}


def _arrays_bitwise_equal(a: Path, b: Path) -> None:
    la, lb = read_log(a), read_log(b)
    assert sorted(la) == sorted(lb)
    for key in la:
        assert la[key].dtype == lb[key].dtype and la[key].shape == lb[key].shape, key
        assert la[key].tobytes() == lb[key].tobytes(), key  # NaN rows included


RERUNS = {
    # the case (its plant.friction=1.0 is MuJoCo's: the analytic plant never slips, and refuses
    # a friction): a paper case with two overrides and a duration
    "paper_case3+overrides": ["paper_case3", "--set", "plant.perturbation_scale.M=0.5", "--set",
                              "controller.kind=lqr_dob_robust", "--duration", "0.5"],
    # Gaussian rate noise drawn from the seed, given on the command line
    "sensor_noise+seed": ["sensor_noise", "--seed", "5", "--duration", "0.3"],
}


@pytest.mark.parametrize("argv", RERUNS.values(), ids=RERUNS.keys())
def test_rerunning_scenario_yaml_gives_the_same_log_bit_for_bit(tmp_path: Path, argv: list[str], capsys) -> None:
    first, second = tmp_path / "X", tmp_path / "X2"
    assert main(["run", *argv, "--plant", "analytic", "--out", str(first)]) == EXIT_OK
    assert {p.name for p in first.iterdir()} == RUN_FOLDER
    resolved = load_scenario(first / "scenario.yaml")
    sets = [a for i, a in enumerate(argv) if i and argv[i - 1] == "--set"]
    seed = int(argv[argv.index("--seed") + 1]) if "--seed" in argv else None
    expected = load_with_overrides(resolve_scenario(argv[0]), sets, duration=float(argv[argv.index("--duration") + 1]),
                                   seed=seed)
    assert resolved == expected  # every override is in the file
    assert main(["run", str(first / "scenario.yaml"), "--plant", "analytic", "--out", str(second)]) == EXIT_OK
    assert (first / "log.npz").read_bytes() == (second / "log.npz").read_bytes()
    _arrays_bitwise_equal(first / "log.npz", second / "log.npz")
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first, second))
    for timing in ("wall_time_s", "compute_per_step_mean_s", "compute_per_step_max_s", "compute_over_period"):  # the machine's
        a.pop(timing), b.pop(timing)
    assert a == b
    if seed is not None:  # the seed mattered: the sensed state is not the true one, and another seed differs
        log = read_log(first / "log.npz")
        assert resolved.seed == seed and not np.array_equal(log["x"], log["x_true"])
        other = tmp_path / "X3"
        assert main(["run", *argv[:argv.index("--seed") + 1], "6", *argv[argv.index("--seed") + 2:], "--plant", "analytic",
                     "--out", str(other)]) == EXIT_OK
        assert not np.array_equal(read_log(other / "log.npz")["x"], log["x"])


def test_provenance_is_collected_at_the_start(tmp_path: Path, monkeypatch, capsys) -> None:
    out = tmp_path / "run"
    argv = ["run", "paper_case1", "--plant", "analytic", "--duration", "0.1", "--out", str(out)]
    monkeypatch.setattr(sys, "argv", ["pytest", "-q"])  # the caller's, not the command's
    assert main(argv) == EXIT_OK
    data = json.loads((out / "provenance.json").read_text())
    assert data["command"] == ["twir", *argv]
    assert data["versions"]["twir_mj"] and data["versions"]["numpy"] == np.__version__
    summary = json.loads((out / "summary.json").read_text())
    assert {"started_utc", "cwd", "platform", "cpu", "git"} <= set(data) and summary["status"] == "completed"


def test_index_opens_in_chromium_with_its_plots(tmp_path: Path, capsys) -> None:
    """The issue's done-when, short: `twir run … --plots` on the analytic plant; no figure needs
    MuJoCo (traction.png, the wheels' contact forces, is MuJoCo's only, and absent here)."""
    out = tmp_path / "X"
    assert main(["run", "paper_case3", "--set", "plant.perturbation_scale.M=0.5", "--set", "controller.kind=lqr_dob_robust",
                 "--duration", "0.5", "--plant", "analytic", "--plots", "--out", str(out)]) == EXIT_OK
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs and "traction.png" not in pngs
    page = out / "index.html"
    html = page.read_text(encoding="utf-8")
    assert html.count("<img ") == len(pngs)
    assert "Scenario (scenario.yaml)" in html and "Provenance (provenance.json)" in html and "lqr_dob_robust" in html
    assert_page_shows_its_figures(page, tmp_path)


def test_plot_rewrites_the_page_to_show_its_pngs(tmp_path: Path, capsys) -> None:
    out = tmp_path / "X"
    assert main(["run", "paper_case1", "--plant", "analytic", "--duration", "0.2", "--out", str(out)]) == EXIT_OK
    assert "<img " not in (out / "index.html").read_text(encoding="utf-8")
    capsys.readouterr()
    assert main(["plot", str(out)]) == EXIT_OK
    assert str(out / "index.html") in capsys.readouterr().out.splitlines()
    html = (out / "index.html").read_text(encoding="utf-8")
    pngs = {p.name for p in out.glob("*.png")}
    assert pngs == set(plots.PLOT_FILES) and html.count("<img ") == len(pngs)
    assert "folder X " in html and "Summary (summary.json)" in html and "Scenario (scenario.yaml)" in html
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X"]  # no temporary folder left beside


def test_plot_leaves_the_page_as_it_was_when_it_fails(tmp_path: Path, monkeypatch, capsys) -> None:
    out = tmp_path / "X"
    assert main(["run", "paper_case1", "--plant", "analytic", "--duration", "0.2", "--out", str(out)]) == EXIT_OK
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(report_html, "render_index", broken)
    assert main(["plot", str(out)]) == EXIT_FAILURE
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no PNG, the old page
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X"]


def test_plot_leaves_a_page_twir_did_not_write(tmp_path: Path, capsys) -> None:
    out = tmp_path / "X"
    assert main(["run", "paper_case1", "--plant", "analytic", "--duration", "0.2", "--out", str(out)]) == EXIT_OK
    (out / "index.html").write_text("<html>my notes</html>", encoding="utf-8")
    capsys.readouterr()
    assert main(["plot", str(out)]) == EXIT_OK
    assert (out / "index.html").read_text(encoding="utf-8") == "<html>my notes</html>"
    assert "not written by twir" in capsys.readouterr().out


def test_old_video_flags_work_and_warn_once(tmp_path: Path, capsys) -> None:
    import imageio_ffmpeg

    out = tmp_path / "v"
    assert main(["run", "paper_case3", "--plant", "analytic", "--duration", "0.2", "--out", str(out), "--video",
                 "--video-width", "64", "--height", "48", "--video-fps", "10", "--quality", "fast"]) == EXIT_OK
    err = capsys.readouterr().err.splitlines()
    warnings = [line for line in err if "deprecated" in line]
    assert warnings == [
        "twir: warning: --video-width is deprecated and will be removed in the next release; use --width",
        "twir: warning: --video-fps is deprecated and will be removed in the next release; use --fps",
    ]
    reader = imageio_ffmpeg.read_frames(str(out / "video.mp4"))
    meta = next(reader)
    assert tuple(meta["size"]) == (64, 48) and meta["fps"] == 10
    assert imageio_ffmpeg.count_frames_and_secs(str(out / "video.mp4"))[0] == 3  # t = 0, 0.1, 0.2
    assert {p.name for p in out.iterdir()} == RUN_FOLDER | {"video.mp4"}
    assert "<video" in (out / "index.html").read_text(encoding="utf-8")


@pytest.mark.parametrize("argv, says", [
    (["--width", "320"], "twir: error: --width: a video option; add --video to render DIR/video.mp4"),
    (["--video-camera", "side"], "twir: error: --camera: a video option; add --video to render DIR/video.mp4"),
    (["--video", "--width", "101"], "twir: error: --width/--height: expected even numbers"),
    (["--video", "--camera", "top"], "twir: error: --camera: expected one of follow"),
])
def test_bad_video_flags_exit_2_in_one_line_before_the_run(tmp_path: Path, argv, says, capsys) -> None:
    out = tmp_path / "o"
    assert main(["run", "paper_case1", "--plant", "analytic", "--out", str(out), *argv]) == EXIT_BAD_INPUT
    err = [line for line in capsys.readouterr().err.splitlines() if "deprecated" not in line]
    assert len(err) == 1 and err[0].startswith(says), err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_out_has_its_short_spelling(tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    assert main(["run", "paper_case1", "--plant", "analytic", "--duration", "0.1", "-o", str(out)]) == EXIT_OK
    assert {p.name for p in out.iterdir()} == RUN_FOLDER
