"""Plots of a run: the expected PNG files exist, are valid PNGs of the expected size, and bad input
to `twir plot` exits 2 without writing anything."""

from __future__ import annotations

import struct
import subprocess
import sys
import unicodedata
from pathlib import Path

import numpy as np
import yaml
import pytest

from twir_mj.cli import main
from twir_mj.output.plots import DPI, PLOT_FILES

ROOT = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
EXPECTED_SIZE = {  # figure size [in] × DPI → pixels (width, height)
    "state.png": (8 * DPI, 6 * DPI),
    "errors.png": (8 * DPI, 6 * DPI),
    "torques.png": (8 * DPI, 4 * DPI),
    "disturbance.png": (10 * DPI, 6 * DPI),
    "path.png": (6 * DPI, 6 * DPI),
}


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the IHDR chunk of a PNG; fails on anything that is not a PNG."""
    head = path.read_bytes()[:33]
    assert head[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


def _short(name: str, tmp_path: Path, duration: float) -> Path:
    """The shipped scenario with its duration set (a dict edit: it cannot silently miss)."""
    data = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text())
    assert "duration" in data
    data["duration"] = duration
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_run_plots_writes_valid_pngs_for_a_setpoint(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", str(_short("paper_case3", tmp_path, 1.0)), "--out", str(out), "--plant", "analytic", "--plots"]) == 0
    for name in PLOT_FILES:
        assert png_size(out / name) == EXPECTED_SIZE[name], name
        assert (out / name).stat().st_size > 10_000  # axes, lines and labels, not an empty canvas
    assert not (out / "path.png").exists()  # a setpoint has no path to compare
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_plot_command_replots_a_trajectory_with_its_path(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", str(_short("paper_case4_tracking", tmp_path, 1.0)), "--out", str(out), "--plant", "analytic"]) == 0
    assert not (out / "state.png").exists()
    assert main(["plot", str(out)]) == 0
    for name in (*PLOT_FILES, "path.png"):
        assert png_size(out / name) == EXPECTED_SIZE[name], name


def test_plot_disturbance_figure_shows_true_and_estimate() -> None:
    """The disturbance figure has the paper's four panels (two wheels × zoom / full) with two lines each."""
    from twir_mj.output import plots

    captured = {}
    real = plots.save_figure
    t = np.arange(0, 2.0, 0.001)
    d = np.stack([np.sin(t), np.cos(t)], 1)
    log = {"t": t, "x": np.zeros((len(t), 6)), "x_ref": np.zeros((len(t), 6)), "dx_ref": np.zeros((len(t), 6)),
           "u": d, "d_true": d, "d_hat": 0.9 * d, "pos_xy": np.zeros((len(t), 2))}
    try:
        plots.save_figure = lambda fig, path: captured.setdefault(Path(path).name, fig) and Path(path)
        plots.plot_run(log, {"scenario": "s"}, Path("/nonexistent"))
    finally:
        plots.save_figure = real
    fig = captured["disturbance.png"]
    axes = fig.get_axes()
    assert len(axes) == 4
    zoom = axes[0]
    assert len(zoom.get_lines()) == 2
    assert zoom.get_lines()[0].get_xdata().max() <= plots.ZOOM_S
    assert axes[1].get_lines()[0].get_xdata().max() == pytest.approx(t[-1])
    # The estimate's label is mathtext, so its hat is drawn: two distinct entries, not "d" twice.
    labels = [line.get_label() for line in zoom.get_lines()]
    assert labels == ["true $d$", r"estimate $\hat{d}$"]
    assert [x.get_text() for x in zoom.get_legend().get_texts()] == labels
    # No text of any figure uses a combining accent (the default font draws it without the accent).
    for name, f in captured.items():
        for text in f.findobj(lambda o: hasattr(o, "get_text")):
            assert not any(unicodedata.combining(c) for c in text.get_text()), (name, text.get_text())


def test_importing_plots_loads_neither_mujoco_nor_pyplot() -> None:
    code = "import sys, twir_mj.output.plots; print('mujoco' in sys.modules, 'matplotlib.pyplot' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "False"]


@pytest.mark.parametrize("setup", ["missing", "bad_npz", "bad_json"])
def test_plot_bad_input_exits_2_and_writes_nothing(tmp_path: Path, setup: str, capsys) -> None:
    d = tmp_path / "run"
    d.mkdir()
    if setup != "missing":
        (d / "log.npz").write_bytes(b"not an npz" if setup == "bad_npz" else b"")
        if setup == "bad_json":
            np.savez(d / "log.npz", t=np.zeros(3))
        (d / "summary.json").write_text("{not json" if setup == "bad_json" else "{}")
    before = sorted(p.name for p in d.iterdir())
    assert main(["plot", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("twir: error:")
    assert sorted(p.name for p in d.iterdir()) == before
