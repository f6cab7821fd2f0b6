"""A sweep's results as a report: DIR/summary.md and PNG maps, with the linear theory beside them.

- per axis (and per controller): the share of runs that completed and the median final errors;
- for the first two grid axes: a robustness map per controller (completed / fell / diverged /
  failed, and the final |x| error), and, where both axes scale the plant's perturbation
  (plant.perturbation_scale.*), the boundary ρ(F) = 1 the linear theory predicts for the
  observer loop under the nominal design (twir_mj.stability), so simulation and prediction can be
  compared where they part.

The report copes with any rows a results file can hold: failed runs without figures, an axis
whose values mix numbers and strings, a figure missing or not a number (shown as –), an axis
value for which the theory cannot be computed (the report says so and draws no boundary).
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from twir_mj.plots import new_figure, save_figure
from twir_mj.yaml_input import one_line

__all__ = ["write_report", "map_cells", "SUMMARY_FILE", "MIXED"]

SUMMARY_FILE = "summary.md"
SCALE_PREFIX = "plant.perturbation_scale."
STATUS_CODES = {"completed": 0, "fell": 1, "diverged": 2, "failed": 3}
MIXED = 4
"""Map code of a cell whose runs (over the axes the map does not show) partly completed."""
THEORY_POINTS = 41
"""Points per axis of the grid on which the linear theory's spectral radius is evaluated."""


def _fmt(v: float | None, spec: str = ".3g") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _median(values: Sequence[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return statistics.median(vals) if vals else None


def _number(v: Any) -> float | None:
    """v as a finite float when it is a real number (not a bool), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        f = float(v)
    except OverflowError:
        return None
    return f if math.isfinite(f) else None


def _figure(row: dict[str, Any], name: str, part: str) -> float | None:
    """A per-coordinate figure of a result line (final_error.x, …), None when absent or not a number."""
    figures = row.get(name)
    return _number(figures.get(part)) if isinstance(figures, dict) else None


def _values(row: dict[str, Any]) -> dict[str, Any]:
    v = row.get("values")
    return v if isinstance(v, dict) else {}


def _status(row: dict[str, Any]) -> str:
    s = row.get("status")
    return s if s in STATUS_CODES else "failed"


def _order(v: Any) -> tuple[int, Any]:
    """A sort key for axis values of mixed types: numbers, then booleans, strings, anything else."""
    if isinstance(v, bool):
        return (1, v)
    if isinstance(v, (int, float)):
        return (0, v)
    if isinstance(v, str):
        return (2, v)
    return (3, repr(v))


def _label(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _axis_table(rows: list[dict[str, Any]], key: str) -> list[str]:
    out = [f"### {key}", "", "| value | controller | runs | completed | median final \\|x\\| [m] | median final \\|ψ\\| [rad] |",
           "|---|---|---|---|---|---|"]
    values = sorted({repr(_values(r).get(key)): _values(r).get(key) for r in rows}.values(), key=_order)
    for v in values:
        for c in sorted({str(r.get("controller")) for r in rows}):
            sel = [r for r in rows if repr(_values(r).get(key)) == repr(v) and str(r.get("controller")) == c]
            if not sel:
                continue
            ok = sum(_status(r) == "completed" for r in sel)
            fx = _median([_figure(r, "final_error", "x") for r in sel if _status(r) == "completed"])
            fp = _median([_figure(r, "final_error", "psi") for r in sel if _status(r) == "completed"])
            shown = _fmt(v) if isinstance(v, float) else one_line(str(v), 60).replace("|", "\\|")
            out.append(f"| {shown} | {c} | {len(sel)} | {ok}/{len(sel)} ({100 * ok / len(sel):.0f} %) | {_fmt(fx)} | {_fmt(fp)} |")
    return out + [""]


def theory_map(base_plant: dict[str, Any], keys: tuple[str, str], ranges: tuple[tuple[float, float], tuple[float, float]],
               Ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X, Y, ρ) on a THEORY_POINTS² grid of two perturbation-scale axes (paper gain eq. 45, nominal design)."""
    from twir_mj.control import PAPER_K
    from twir_mj.params import PAPER
    from twir_mj.scenario import PlantSpec
    from twir_mj.stability import spectral_radius

    xs = np.linspace(*ranges[0], THEORY_POINTS)
    ys = np.linspace(*ranges[1], THEORY_POINTS)
    rho = np.zeros((len(ys), len(xs)))
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            scale = dict(base_plant.get("perturbation_scale", {}))
            scale[keys[0].removeprefix(SCALE_PREFIX)] = float(x)
            scale[keys[1].removeprefix(SCALE_PREFIX)] = float(y)
            plant = PlantSpec.model_validate({**base_plant, "perturbation_scale": scale})
            rho[i, j] = spectral_radius(plant.params(), PAPER, PAPER_K, Ts)
    return xs, ys, rho


def write_report(rows: list[dict[str, Any]], grid_keys: Sequence[str], out: Path, *, title: str,
                 base_plant: dict[str, Any] | None = None, control_period: float = 1e-3) -> list[Path]:
    """DIR/summary.md and DIR/map_<controller>.png (when the sweep has two grid axes)."""
    written: list[Path] = []
    n = len(rows)
    counts = {s: sum(_status(r) == s for r in rows) for s in STATUS_CODES}
    lines = [f"# {title}", "", f"{n} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v), ""]
    keys = list(dict.fromkeys(k for r in rows for k in _values(r)))
    for key in keys:
        if len({repr(_values(r).get(key)) for r in rows}) <= 12:
            lines += _axis_table(rows, key)
    failed = [r for r in rows if _status(r) == "failed"][:5]
    if failed:
        lines += ["## Failed runs (first 5)", ""] + [
            f"- `{one_line(str(r.get('id')), 20)}` {one_line(repr(_values(r)), 200)}: {one_line(str(r.get('reason', '')), 300)}"
            for r in failed] + [""]
    if len(grid_keys) >= 2:
        kx, ky = grid_keys[0], grid_keys[1]
        theory = None
        if kx.startswith(SCALE_PREFIX) and ky.startswith(SCALE_PREFIX) and base_plant is not None and rows:
            xs = [x for r in rows if (x := _number(_values(r).get(kx))) is not None]
            ys = [y for r in rows if (y := _number(_values(r).get(ky))) is not None]
            try:  # a scale the plant cannot take (beyond its bound, non-physical): no theory, said so
                theory = theory_map(base_plant, (kx, ky), ((min(xs), max(xs)), (min(ys), max(ys))), control_period)
            except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                lines += ["## The linear theory", "", f"Not computed over ({kx}, {ky}): "
                          f"{one_line(f'{type(exc).__name__}: {exc}', 200)}.", ""]
            else:
                unstable = theory[2] >= 1.0
                lines += ["## The linear theory", "",
                          f"Spectral radius of the sampled observer loop (eq. 16, 24, 31; gain eq. 45, nominal design) on "
                          f"{THEORY_POINTS}×{THEORY_POINTS} points of ({kx}, {ky}): {100 * unstable.mean():.0f} % predicted "
                          f"unstable (ρ ≥ 1); ρ from {theory[2].min():.5f} to {theory[2].max():.4f}. The maps draw ρ = 1.", ""]
        for c in sorted({str(r.get("controller")) for r in rows}):
            written.append(_map(rows, c, kx, ky, theory, out / f"map_{c}.png"))
        lines += ["## Maps", ""] + [f"![{p.stem}]({p.name})" for p in written] + [""]
    from twir_mj.outputs import write_atomic

    text = "\n".join(lines) + "\n"
    write_atomic(out / SUMMARY_FILE, lambda fh: fh.write(text.encode("utf-8")), ".md")
    return [out / SUMMARY_FILE, *written]


def map_cells(
    rows: list[dict[str, Any]], controller: str, kx: str, ky: str
) -> tuple[list[Any], list[Any], np.ndarray, dict[tuple[int, int], str], bool]:
    """The cells of `controller`'s map over grid axes kx, ky: (x values, y values, status code per
    cell (len(y), len(x)), label per cell, whether a cell holds several runs). A cell holds every
    run at its (kx, ky) values: with further axes, several; it is completed when all of them
    completed, MIXED when some did (labelled completed/runs and the median final |x| of those),
    else the status of most of them."""
    sel = [r for r in rows if str(r.get("controller")) == controller]
    xs = {repr(_values(r).get(kx)): _values(r).get(kx) for r in sel}  # by repr: 1 and 1.0 (or True) stay apart
    ys = {repr(_values(r).get(ky)): _values(r).get(ky) for r in sel}
    xkeys = sorted(xs, key=lambda k: _order(xs[k]))
    ykeys = sorted(ys, key=lambda k: _order(ys[k]))
    xv, yv = [xs[k] for k in xkeys], [ys[k] for k in ykeys]
    cells: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for r in sel:
        cells.setdefault((ykeys.index(repr(_values(r).get(ky))), xkeys.index(repr(_values(r).get(kx)))), []).append(r)
    several = any(len(runs) > 1 for runs in cells.values())
    status = np.full((len(yv), len(xv)), np.nan)
    labels: dict[tuple[int, int], str] = {}
    for (i, j), runs in cells.items():
        done = [r for r in runs if _status(r) == "completed"]
        finals = [fx for r in done if (fx := _figure(r, "final_error", "x")) is not None]
        med = f"{statistics.median(finals):.1e}" if finals else ""
        if len(done) == len(runs):
            status[i, j] = STATUS_CODES["completed"]
            labels[i, j] = med if len(runs) == 1 else f"{len(runs)}/{len(runs)}\n{med}"
        elif done:
            status[i, j] = MIXED
            labels[i, j] = f"{len(done)}/{len(runs)}\n{med}"
        else:
            worst = statistics.mode(_status(r) for r in runs)
            status[i, j] = STATUS_CODES[worst]
            labels[i, j] = worst if len(runs) == 1 else f"0/{len(runs)}\n{worst}"
    return xv, yv, status, labels, several


def _map(rows: list[dict[str, Any]], controller: str, kx: str, ky: str, theory: Any, path: Path) -> Path:
    """The robustness map of `controller` over grid axes kx, ky (`map_cells`), with the theory's
    boundary ρ = 1 when given."""
    from matplotlib.colors import ListedColormap

    xv, yv, status, labels, several = map_cells(rows, controller, kx, ky)
    fig, axes = new_figure(1, 1, (6.4, 5.0))
    ax = axes[0, 0]
    cmap = ListedColormap(["#4caf50", "#ff9800", "#e53935", "#9e9e9e", "#fdd835"])
    ax.pcolormesh(np.arange(len(xv) + 1) - 0.5, np.arange(len(yv) + 1) - 0.5, status, cmap=cmap, vmin=-0.5, vmax=MIXED + 0.5)
    for (i, j), text in labels.items():
        ax.text(j, i, text, ha="center", va="center", fontsize=7)
    numeric = all(_number(v) is not None for v in (*xv, *yv)) and len(xv) >= 2 and len(yv) >= 2
    if theory is not None and controller.endswith("dob") and numeric:
        txs, tys, rho = theory
        # theory grid in the index coordinates of the map (axes are evenly spaced in value)
        jx = np.interp(txs, xv, np.arange(len(xv)))
        iy = np.interp(tys, yv, np.arange(len(yv)))
        ax.contour(jx, iy, rho, levels=[1.0], colors="k", linewidths=1.5)
        ax.plot([], [], "k-", label="linear theory: ρ = 1" + (" (other axes as in the base)" if several else ""))
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xticks(range(len(xv)), [one_line(_label(v), 20) for v in xv])
    ax.set_yticks(range(len(yv)), [one_line(_label(v), 20) for v in yv])
    ax.set_xlabel(one_line(kx, 80))
    ax.set_ylabel(one_line(ky, 80))
    ax.set_title(
        f"{controller}: green completed, orange fell, red diverged"
        + ("; yellow some: completed/runs" if several else "")
        + "; final |x| error [m]" + (" (median)" if several else ""),
        fontsize=9,
    )
    return save_figure(fig, path)
