"""The report's PNGs: eigenvalues, open-loop runs, each closed-loop case on both plants, contacts.

Palette PNGs at PLOT_DPI (small files: they are committed under renders/validation/).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from twir_mj.model.state import S, U
from twir_mj.studies.validation.closed_loop import ClosedLoopRun
from twir_mj.studies.validation.linearisation import Linearisation
from twir_mj.studies.validation.open_loop import OpenLoopRun
from twir_mj.studies.validation.run import Validation

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PLOT_DPI", "write_plots"]

PLOT_DPI = 55
"""Resolution of the report's PNGs (small files: they are committed under renders/validation/)."""

_LABELS = ((S.THETA, "θ [rad]"), (S.X, "x [m]"), (S.PSI, "ψ [rad]"))
"""The state components plotted, and their axis labels."""


def _pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _compress_png(path: Path) -> None:
    """Re-save a PNG with a 64-colour palette (line plots lose nothing visible; ~3× smaller)."""
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - pillow comes with matplotlib
        return
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)


def _eigenvalues(linearisation: dict[str, Linearisation]) -> Figure:
    """Both eigenvalue sets (A, A − BK) in the complex plane, symlog real axis [1/s]."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, key in zip(axes, ("A", "A-BK")):
        for name, lin in linearisation.items():
            ev = lin.eigenvalues[key]
            ax.plot(ev.closed_form.real, ev.closed_form.imag, "o", mfc="none", ms=9, label=f"closed form ({name})")
            ax.plot(ev.mujoco.real, ev.mujoco.imag, "x", ms=7, label=f"MuJoCo ({name})")
            if ev.printed is not None:
                ax.plot(ev.printed.real, ev.printed.imag, "+", ms=9, label="printed (43)–(45)")
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_title(f"eigenvalues of {key}")
        ax.set_xlabel("Re λ [1/s]")
        ax.set_ylabel("Im λ [1/s]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def _open_loop(runs: tuple[OpenLoopRun, ...]) -> Figure:
    """One row per experiment: θ, x, ψ of both plants to the fall, the valid horizon dotted."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(runs), 3, figsize=(11, 2.4 * len(runs)), constrained_layout=True, squeeze=False)
    for row, r in zip(axes, runs):
        for ax, (idx, lab) in zip(row, _LABELS):
            ax.plot(r.t_full, r.x_analytic_full[:, idx], "-", lw=2, alpha=0.6, label="analytic")
            ax.plot(r.t_full, r.x_mujoco_full[:, idx], "--", lw=1.2, label="MuJoCo")
            ax.axvline(r.horizon, color="0.5", lw=0.8, ls=":")
            ax.set_ylabel(lab)
            ax.grid(True, alpha=0.3)
        row[0].set_title(r.name, fontsize=9, loc="left")
        row[0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def _closed_loop(cl: ClosedLoopRun) -> Figure:
    """x, θ, ψ, d̂ overlaid (left) and their differences (right, log time axis: the start
    transient, where the plants part most, and the whole run)."""
    plt = _pyplot()
    rm, ra = cl.result_mujoco, cl.result_analytic
    n = min(len(rm.t), len(ra.t))
    fig, axes = plt.subplots(4, 2, figsize=(10, 9), constrained_layout=True)
    for row, (idx, lab) in zip(axes[:3], _LABELS):
        row[0].plot(ra.t, ra.x[:, idx], "-", lw=2, alpha=0.6, label="analytic")
        row[0].plot(rm.t, rm.x[:, idx], "--", lw=1.2, label="MuJoCo")
        row[0].plot(rm.t, rm.x_ref[:, idx], ":", color="0.4", lw=1, label="reference")
        row[0].set_ylabel(lab)
        row[1].plot(rm.t[1:n], rm.x[1:n, idx] - ra.x[1:n, idx], lw=1)
        row[1].set_ylabel("Δ" + lab + " (MuJoCo − analytic)")
    axes[0, 0].legend(fontsize=7)
    for k, side in ((U.LEFT, "L"), (U.RIGHT, "R")):
        axes[3, 0].plot(ra.t, ra.d_hat[:, k], "-", lw=2, alpha=0.6, label=f"d̂_{side} analytic")
        axes[3, 0].plot(rm.t, rm.d_hat[:, k], "--", lw=1.2, label=f"d̂_{side} MuJoCo")
        axes[3, 0].plot(rm.t, rm.d_true[:, k], ":", color="0.4", lw=1)
        axes[3, 1].plot(rm.t[1:n], rm.d_hat[1:n, k] - ra.d_hat[1:n, k], lw=1, label=f"Δd̂_{side}")
    axes[3, 0].set_ylabel("d̂ [N·m] (dotted: true d)")
    axes[3, 1].set_ylabel("Δd̂ [N·m]")
    axes[3, 0].legend(fontsize=6, ncol=2)
    axes[3, 1].legend(fontsize=7)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    for ax in axes[:, 1]:
        ax.set_xscale("log")
    axes[3, 0].set_xlabel("t [s]")
    axes[3, 1].set_xlabel("t [s] (log)")
    fig.suptitle(f"{cl.scenario}: both plants (left), differences (right)", fontsize=10)
    return fig


def _contact(runs: tuple[ClosedLoopRun, ...]) -> Figure:
    """Friction ratio, slip speed, load share and penetration of every case, log time axis."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), constrained_layout=True)
    for cl in runs:
        log = cl.contact_log
        fn = log.fn_L + log.fn_R
        share = np.where(fn > 1e-9, log.fn_L / np.where(fn > 1e-9, fn, 1.0), np.nan)
        series = (
            (log.ratio, "max |F_t|/F_n"),
            (log.slip, "max slip speed [m/s]"),
            (share, "left wheel's share of F_n"),
            (1e3 * log.penetration, "max penetration [mm]"),
        )
        for ax, (y, lab) in zip(axes.ravel(), series):
            ax.plot(log.t, y, lw=1, label=cl.scenario)
            ax.set_ylabel(lab)
    for ax in axes.ravel():
        ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    axes[0, 0].set_yscale("log")
    axes[0, 1].set_yscale("log")
    axes[0, 0].legend(fontsize=6)
    return fig


def write_plots(v: Validation, out: Path) -> list[Path]:
    """The report's PNGs in `out` (matplotlib, Agg, PLOT_DPI); returns their paths."""
    plt = _pyplot()
    files: list[Path] = []

    def save(fig: Figure, name: str) -> None:
        path = out / name
        fig.savefig(path, dpi=PLOT_DPI)
        plt.close(fig)
        _compress_png(path)
        files.append(path)

    save(_eigenvalues(v.linearisation), "eigenvalues.png")
    for name, runs in v.open_loop.items():
        save(_open_loop(runs), f"open_loop_{name}.png")
    for cl in v.closed_loop:
        save(_closed_loop(cl), f"closed_loop_{cl.scenario}.png")
    if v.closed_loop:
        save(_contact(v.closed_loop), "contact.png")
    return files
