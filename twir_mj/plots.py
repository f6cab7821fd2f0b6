"""Plots of one run: `twir run ... --plots` and `twir plot DIR` (from DIR/log.npz + DIR/summary.json).

PNG files written in DIR (Matplotlib, Agg backend, each file written atomically):
- state.png        x, θ, ψ against the reference
- errors.png       tracking errors x − x_d, θ − θ_d, ψ − ψ_d
- torques.png      commanded wheel torques τ_L, τ_R
- disturbance.png  true d vs estimate d̂ per wheel, full run and the first 0.5 s (the form of the
                   paper's Fig. 2–3); accented symbols in labels are mathtext ($\\hat{d}$), never
                   combining characters (Matplotlib does not place them: d̂ reads as d)
- path.png         the floor path against the reference path (trajectories only)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from twir_mj.errors import UsageError
from twir_mj.state import S

__all__ = ["plot_run", "save_figure", "new_figure", "reference_path_xy", "is_trajectory", "PLOT_FILES", "DPI", "ZOOM_S"]

Array = NDArray[np.float64]

DPI = 100
"""PNG resolution [dots per inch]; figure sizes below are in inches, so 8×6 in → 800×600 px."""

ZOOM_S = 0.5
"""Length of the zoom on the start of the run in the disturbance plot [s] (paper Fig. 2a–3a)."""

PLOT_FILES = ("state.png", "errors.png", "torques.png", "disturbance.png")
"""Written for every run; path.png is added for trajectories."""

_LABELS = {S.X: "x [m]", S.THETA: "θ [rad]", S.PSI: "ψ [rad]"}


def reference_path_xy(t: Array, x_ref: Array, dx_ref: Array, start: Array) -> Array:
    """World path (N×2) [m] of a moving reference: ẋ_d (cos ψ_d, sin ψ_d) integrated from `start`."""
    v = x_ref[:, S.DX] if np.any(x_ref[:, S.DX]) else dx_ref[:, S.X]
    vel = np.stack([v * np.cos(x_ref[:, S.PSI]), v * np.sin(x_ref[:, S.PSI])], axis=1)
    steps = 0.5 * (vel[1:] + vel[:-1]) * np.diff(t)[:, None]
    return np.vstack([start[None, :], start[None, :] + np.cumsum(steps, axis=0)])


def is_trajectory(log: Mapping[str, Array]) -> bool:
    """True when the reference moves (a trajectory, not a setpoint)."""
    return bool(np.any(np.abs(log["dx_ref"]) > 0) or np.any(np.abs(np.diff(log["x_ref"], axis=0)) > 0))


def new_figure(nrows: int, ncols: int = 1, size: tuple[float, float] = (8.0, 6.0)):
    """A Matplotlib figure on the Agg canvas (no pyplot state, no display needed)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save_figure(fig, path: Path) -> Path:
    """Write `fig` as PNG at `path` atomically (a temporary file, then a rename)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from twir_mj.outputs import write_atomic

    FigureCanvasAgg(fig)
    write_atomic(Path(path), lambda fh: fig.savefig(fh, format="png", dpi=DPI), ".png")
    return Path(path)


def plot_run(log: Mapping[str, Array], summary: Mapping, out: Path) -> list[Path]:
    """Write the run's PNGs (PLOT_FILES, path.png for trajectories, traction.png where the log has
    the wheels' contact forces) into `out`; returns paths."""
    out = Path(out)
    t, x, x_ref, u = log["t"], log["x"], log["x_ref"], log["u"]
    title = f"{summary.get('scenario', '?')} on {summary.get('plant', '?')} ({summary.get('controller', '?')})"
    if summary.get("status", "completed") != "completed":
        title += f" — {str(summary['status']).upper()} at t = {summary.get('t_end', t[-1]):.3f} s"
    written = []

    fig, ax = new_figure(3)
    for row, i in enumerate((S.X, S.THETA, S.PSI)):
        a = ax[row, 0]
        a.plot(t, x[:, i], label="state")
        a.plot(t, x_ref[:, i], "--", label="reference")
        a.set_ylabel(_LABELS[i])
        a.grid(alpha=0.3)
    ax[0, 0].legend(loc="best")
    ax[0, 0].set_title(title)
    ax[-1, 0].set_xlabel("t [s]")
    written.append(save_figure(fig, out / "state.png"))

    fig, ax = new_figure(3)
    e = x - x_ref
    for row, i in enumerate((S.X, S.THETA, S.PSI)):
        a = ax[row, 0]
        a.plot(t, e[:, i])
        a.axhline(0.0, color="k", lw=0.5)
        a.set_ylabel("error " + _LABELS[i])
        a.grid(alpha=0.3)
    ax[0, 0].set_title("tracking errors x − x_d — " + title)
    ax[-1, 0].set_xlabel("t [s]")
    written.append(save_figure(fig, out / "errors.png"))

    fig, ax = new_figure(1, size=(8.0, 4.0))
    ax[0, 0].plot(t, u[:, 0], label=r"$\tau_L$")
    ax[0, 0].plot(t, u[:, 1], label=r"$\tau_R$")
    ax[0, 0].set_ylabel("commanded torque [N·m]")
    ax[0, 0].set_xlabel("t [s]")
    ax[0, 0].legend(loc="best")
    ax[0, 0].grid(alpha=0.3)
    ax[0, 0].set_title(title)
    written.append(save_figure(fig, out / "torques.png"))

    fig, ax = new_figure(2, 2, size=(10.0, 6.0))
    zoom = t <= ZOOM_S
    for wheel, name in ((0, "left"), (1, "right")):
        for col, sel, what in ((0, zoom, f"first {ZOOM_S:g} s"), (1, slice(None), "full run")):
            a = ax[wheel, col]
            a.plot(t[sel], log["d_true"][sel, wheel], label="true $d$")
            a.plot(t[sel], log["d_hat"][sel, wheel], "--", label=r"estimate $\hat{d}$")
            a.set_title(f"{name} wheel, {what}")
            a.set_ylabel("disturbance [N·m]")
            a.grid(alpha=0.3)
    ax[0, 0].legend(loc="best")
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(title)
    written.append(save_figure(fig, out / "disturbance.png"))

    if "wheel_contact" in log:
        written.append(_traction(t, log["wheel_contact"], title, out / "traction.png"))

    if is_trajectory(log):
        pos = log["pos_xy"]
        ref = reference_path_xy(t, x_ref, log["dx_ref"], pos[0])
        fig, ax = new_figure(1, size=(6.0, 6.0))
        ax[0, 0].plot(ref[:, 0], ref[:, 1], "--", label="reference")
        ax[0, 0].plot(pos[:, 0], pos[:, 1], label="robot")
        ax[0, 0].set_aspect("equal", adjustable="datalim")
        ax[0, 0].set_xlabel("x world [m]")
        ax[0, 0].set_ylabel("y world [m]")
        ax[0, 0].legend(loc="best")
        ax[0, 0].grid(alpha=0.3)
        ax[0, 0].set_title(title, fontsize=9)
        written.append(save_figure(fig, out / "path.png"))
    return written


def _traction(t: Array, contact: Array, title: str, path: Path) -> Path:
    """traction.png: each wheel's normal force and its ratio |tangential| / normal (the friction the
    floor must supply; at the floor's μ the wheel slides); `contact` is (N, 2 wheels, [N, |T|]) [N]."""
    fig, ax = new_figure(2, size=(8.0, 5.5))
    for wheel, name in ((0, "left"), (1, "right")):
        normal, tangential = contact[:, wheel, 0], contact[:, wheel, 1]
        ax[0, 0].plot(t, normal, label=f"{name} wheel")
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(normal > 1e-9, tangential / normal, np.nan)
        ax[1, 0].plot(t, ratio, label=f"{name} wheel")
    ax[0, 0].set_ylabel("normal force [N]")
    ax[1, 0].set_ylabel("|tangential| / normal")
    ax[1, 0].set_xlabel("t [s]")
    for a in ax[:, 0]:
        a.grid(alpha=0.3)
        a.legend(loc="best")
    ax[0, 0].set_title("wheel contact (MuJoCo) — " + title, fontsize=9)
    return save_figure(fig, path)


def load_run(directory: Path) -> tuple[dict[str, Array], dict]:
    """The arrays of DIR/log.npz and the mapping of DIR/summary.json. Raises UsageError."""
    from twir_mj.outputs import read_log

    directory = Path(directory)
    log_path, summary_path = directory / "log.npz", directory / "summary.json"
    for p in (log_path, summary_path):
        if not p.is_file():
            raise UsageError(f"{p}: expected the output of `twir run` (file missing)")
    try:
        log = read_log(log_path)
    except Exception as exc:  # noqa: BLE001 - any unreadable archive is bad input
        raise UsageError(f"{log_path}: expected a readable log.npz ({type(exc).__name__})") from None
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise UsageError(f"{summary_path}: expected valid JSON") from None
    needed = ("t", "x", "x_ref", "dx_ref", "u", "d_true", "d_hat", "pos_xy")
    missing = [k for k in needed if k not in log]
    if missing:
        raise UsageError(f"{log_path}: expected arrays {', '.join(needed)} (missing {', '.join(missing)})")
    if len(log["t"]) < 2:
        raise UsageError(f"{log_path}: t: expected at least 2 rows")
    return log, summary
