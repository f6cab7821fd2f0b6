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
from twir_mj.model.state import S
from twir_mj.output.files import MAX_SUMMARY_BYTES  # the one bound on a summary.json read back

__all__ = ["plot_run", "load_run", "read_run_log", "read_run_summary", "save_figure", "new_figure", "drawable", "DRAW_LIMIT", "reference_path_xy", "is_trajectory", "PLOT_FILES", "DPI", "ZOOM_S"]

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

    from twir_mj.output.files import write_atomic

    FigureCanvasAgg(fig)

    def write(fh) -> None:
        import warnings

        # Matplotlib's own arithmetic and limit expansion on extreme (yet drawable) ranges: not the user's business.
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            fig.savefig(fh, format="png", dpi=DPI)

    write_atomic(Path(path), write, ".png")
    return Path(path)


DRAW_LIMIT = 1e150
"""Largest magnitude drawn; beyond it (a diverged run's last rows: 1e300 from sensor noise) a value
is a gap, like NaN and ±inf. Matplotlib cannot place ticks on a range that overflows float64
(1e308 − (−1e308)), and sums over a run's rows (the reference path) must stay finite."""


def drawable(a: Array) -> Array:
    """`a` as float64 with what cannot be drawn (non-finite, beyond ±DRAW_LIMIT) as NaN."""
    with np.errstate(all="ignore"):
        a = np.asarray(a, dtype=np.float64)
        return np.where(np.abs(a) <= DRAW_LIMIT, a, np.nan)


TITLE_CHARS = 60
"""Longest piece of summary.json text put in a title [characters]."""


def _title_part(value: object) -> str:
    """summary.json text as title text: printable characters only, cut to TITLE_CHARS, and `$`
    escaped (Matplotlib would parse $…$ as mathtext, and fail on a bad formula)."""
    text = "".join(ch for ch in str(value) if ch.isprintable())
    if len(text) > TITLE_CHARS:
        text = text[: TITLE_CHARS - 1] + "…"
    return text.replace("$", r"\$")


def plot_run(log: Mapping[str, Array], summary: Mapping, out: Path) -> list[Path]:
    """Write the run's PNGs (PLOT_FILES, path.png for trajectories, traction.png where the log has
    the wheels' contact forces) into `out`; returns paths."""
    out = Path(out)
    log = {k: drawable(v) for k, v in log.items()}
    t, x, x_ref, u = log["t"], log["x"], log["x_ref"], log["u"]
    name, plant, controller = (_title_part(summary.get(k, "?")) for k in ("scenario", "plant", "controller"))
    title = f"{name} on {plant} ({controller})"
    if summary.get("status", "completed") != "completed":
        t_end = summary.get("t_end")
        title += f" — {_title_part(summary['status']).upper()} at t = {float(t[-1] if t_end is None else t_end):.3f} s"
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
        with np.errstate(all="ignore"):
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


MAX_LOG_BYTES = 512 << 20
"""Bound on a log.npz read back [bytes], on the file and on its arrays' declared sizes: the
longest run a scenario may ask for (1,000,000 periods, about 40 float64 a row) is about 320 MB."""

MAX_MEMBERS = 64
"""Bound on the arrays of a log.npz (a run writes 12)."""

NX, NU, N_WHEELS, N_CONTACT = 6, 2, 2, 2

LOG_SHAPES: dict[str, tuple[int, ...]] = {
    "t": (), "x": (NX,), "x_ref": (NX,), "dx_ref": (NX,), "u": (NU,), "d_true": (NU,), "d_hat": (NU,), "pos_xy": (2,),
}
"""The arrays `plot_run` needs and the shape of one row of each (N rows, N ≥ 2)."""

OPTIONAL_SHAPES: dict[str, tuple[int, ...]] = {"wheel_contact": (N_WHEELS, N_CONTACT)}
"""Arrays `plot_run` draws when present (MuJoCo runs), and the shape of one row."""

SUMMARY_TEXT_KEYS = ("scenario", "plant", "controller", "status")
"""summary.json's keys `plot_run` prints in titles: strings when present."""

_REAL_KINDS = "biuf"  # numpy dtype kinds plotted: bool, signed and unsigned integers, floats


def _shape_text(row: tuple[int, ...]) -> str:
    return "(" + ", ".join(["N", *map(str, row)]) + (",)" if not row else ")")


def _npz_member(names: set[str], key: str) -> str | None:
    """The zip member np.load would open for `key` ("t" itself, else "t.npy"); None if absent."""
    return key if key in names else (key + ".npy" if key + ".npy" in names else None)


def _check_header(zf, member: str, key: str, row: tuple[int, ...], fail) -> None:
    """Check the .npy header of `member` before its data is read: version, real dtype, shape
    (N, *row), and a declared size within the member's (so nothing larger is ever allocated)."""
    import math

    from numpy.lib import format as npy

    info = zf.getinfo(member)
    try:
        with zf.open(info) as fh:
            version = npy.read_magic(fh)
            if version == (1, 0):
                shape, _fortran, dtype = npy.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, _fortran, dtype = npy.read_array_header_2_0(fh)
            else:
                raise fail(key, f"expected a .npy array of format 1.0 or 2.0 (got {version})")
    except UsageError:
        raise
    except Exception as exc:  # noqa: BLE001 - any unreadable header is bad input
        raise fail(key, f"expected a .npy array ({type(exc).__name__})") from None
    if dtype.hasobject or dtype.kind not in _REAL_KINDS or dtype.shape:
        raise fail(key, f"expected real numbers (got dtype {str(dtype)[:40]})")
    if len(shape) != 1 + len(row) or tuple(shape[1:]) != row:
        raise fail(key, f"expected an array of shape {_shape_text(row)} (got {tuple(shape)})")
    if math.prod(shape) * dtype.itemsize > min(info.file_size, MAX_LOG_BYTES):
        raise fail(key, f"expected an array of the size it declares (shape {tuple(shape)} of {dtype} is larger than its data)")


def read_run_log(path: Path, shown: str | None = None) -> dict[str, Array]:
    """The arrays `plot_run` needs from a log.npz (LOG_SHAPES, and OPTIONAL_SHAPES when present),
    as float64 (`drawable`: the plots draw what is finite), read within bounds and validated.

    The file is read with `readers.read_bounded` (a regular file of at most MAX_LOG_BYTES); each
    array's header (shape, dtype) is checked against what the plots need and against its declared
    size BEFORE its data is read (a zip bomb or a header declaring a huge shape is refused); then
    np.load(allow_pickle=False). Raises UsageError `PATH: KEY: expected …` (one line)."""
    import io
    import zipfile

    from twir_mj.readers import read_bounded

    shown = shown or str(path)

    def fail(key: str, expected: str) -> UsageError:
        return UsageError(f"{shown}: {key}: {expected}")

    data = read_bounded(Path(path), MAX_LOG_BYTES, fail,
                        limit_text=f"expected a log.npz of at most {MAX_LOG_BYTES >> 20} MiB")
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
    except Exception as exc:  # noqa: BLE001 - not a zip (BadZipFile, a bad central directory …)
        raise fail("(file)", f"expected a .npz archive, as `twir run` writes ({type(exc).__name__})") from None
    with zf:
        if len(infos) > MAX_MEMBERS:
            raise fail("(file)", f"expected at most {MAX_MEMBERS} arrays (got {len(infos)})")
        if sum(i.file_size for i in infos) > MAX_LOG_BYTES:
            raise fail("(file)", f"expected at most {MAX_LOG_BYTES >> 20} MiB of arrays uncompressed")
        names = {i.filename for i in infos}
        missing = [k for k in LOG_SHAPES if _npz_member(names, k) is None]
        if missing:
            raise fail(missing[0], f"expected the arrays {', '.join(LOG_SHAPES)} of `twir run` (missing {', '.join(missing)})")
        wanted = {**LOG_SHAPES, **{k: r for k, r in OPTIONAL_SHAPES.items() if _npz_member(names, k) is not None}}
        for key, row in wanted.items():
            _check_header(zf, _npz_member(names, key), key, row, fail)
    log: dict[str, Array] = {}
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            for key in wanted:
                try:
                    a = npz[key]
                except Exception as exc:  # noqa: BLE001 - a bad CRC, truncated data, a bad stream
                    raise fail(key, f"expected a readable array ({type(exc).__name__})") from None
                log[key] = drawable(a)
    except UsageError:
        raise
    except Exception as exc:  # noqa: BLE001 - np.load's own refusal
        raise fail("(file)", f"expected a .npz archive, as `twir run` writes ({type(exc).__name__})") from None
    n = len(log["t"])
    if n < 2:
        raise fail("t", f"expected at least 2 rows (got {n})")
    for key, a in log.items():
        if len(a) != n:
            raise fail(key, f"expected {n} rows, as t has (got {len(a)})")
    return log


def read_run_summary(path: Path, shown: str | None = None) -> dict:
    """summary.json as `plot_run` uses it: a JSON object of at most MAX_SUMMARY_BYTES whose
    SUMMARY_TEXT_KEYS are strings and `t_end` a number [s] when present. Raises UsageError."""
    import math

    from twir_mj.readers import read_bounded

    shown = shown or str(path)

    def fail(key: str, expected: str) -> UsageError:
        return UsageError(f"{shown}: {key}: {expected}")

    raw = read_bounded(Path(path), MAX_SUMMARY_BYTES, fail)
    try:
        summary = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise fail("(file)", f"expected UTF-8 text (byte at offset {exc.start} is not)") from None
    except (ValueError, RecursionError) as exc:
        where = f"line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else "(file)"
        raise fail(where, "expected JSON, as `twir run` writes") from None
    if not isinstance(summary, dict):
        raise fail("(top level)", f"expected a JSON object (got {type(summary).__name__})")
    for key in SUMMARY_TEXT_KEYS:
        if key in summary and not isinstance(summary[key], str):
            raise fail(key, f"expected a string (got {type(summary[key]).__name__})")
    t_end = summary.get("t_end")
    if t_end is not None:
        try:
            ok = isinstance(t_end, (int, float)) and not isinstance(t_end, bool) and math.isfinite(float(t_end))
        except OverflowError:  # an integer beyond float's range
            ok = False
        if not ok:
            raise fail("t_end", "expected a finite number of seconds")
    return summary


def load_run(directory: Path) -> tuple[dict[str, Array], dict]:
    """The validated arrays of DIR/log.npz and mapping of DIR/summary.json (`read_run_log`,
    `read_run_summary`). Raises UsageError (one line: file, key, what was expected)."""
    shown = str(directory).rstrip("/") or "/"
    directory = Path(directory)
    log = read_run_log(directory / "log.npz", f"{shown}/log.npz")
    summary = read_run_summary(directory / "summary.json", f"{shown}/summary.json")
    return log, summary
