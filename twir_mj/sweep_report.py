"""A sweep's results as a report: DIR/summary.md and PNG maps, with the linear theory beside them.

- per axis (and per controller): the share of runs that completed and the median final errors;
- for the first two grid axes: a robustness map per controller (completed / fell / diverged /
  failed, and the final |x| error), and, where both axes scale the plant's perturbation
  (plant.perturbation_scale.*), the boundary ρ(F) = 1 the linear theory predicts for the
  observer loop under the nominal design (twir_mj.stability), so simulation and prediction can be
  compared where they part.
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from twir_mj.plots import new_figure, save_figure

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


def _axis_table(rows: list[dict[str, Any]], key: str) -> list[str]:
    out = [f"### {key}", "", "| value | controller | runs | completed | median final \\|x\\| [m] | median final \\|ψ\\| [rad] |",
           "|---|---|---|---|---|---|"]
    values = sorted({r["values"].get(key) for r in rows}, key=lambda v: (str(type(v)), v))
    for v in values:
        for c in sorted({str(r["controller"]) for r in rows}):
            sel = [r for r in rows if r["values"].get(key) == v and str(r["controller"]) == c]
            if not sel:
                continue
            ok = sum(r["status"] == "completed" for r in sel)
            fx = _median([(r.get("final_error") or {}).get("x") for r in sel if r["status"] == "completed"])
            fp = _median([(r.get("final_error") or {}).get("psi") for r in sel if r["status"] == "completed"])
            out.append(f"| {_fmt(v) if isinstance(v, float) else v} | {c} | {len(sel)} | {ok}/{len(sel)} ({100 * ok / len(sel):.0f} %) | {_fmt(fx)} | {_fmt(fp)} |")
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
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUS_CODES}
    lines = [f"# {title}", "", f"{n} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v), ""]
    keys = list(dict.fromkeys(k for r in rows for k in r["values"]))
    for key in keys:
        if len({repr(r["values"].get(key)) for r in rows}) <= 12:
            lines += _axis_table(rows, key)
    failed = [r for r in rows if r["status"] == "failed"][:5]
    if failed:
        lines += ["## Failed runs (first 5)", ""] + [f"- `{r['id']}` {r['values']}: {r['reason']}" for r in failed] + [""]
    if len(grid_keys) >= 2:
        kx, ky = grid_keys[0], grid_keys[1]
        theory = None
        if kx.startswith(SCALE_PREFIX) and ky.startswith(SCALE_PREFIX) and base_plant is not None:
            xs = [float(r["values"][kx]) for r in rows]
            ys = [float(r["values"][ky]) for r in rows]
            theory = theory_map(base_plant, (kx, ky), ((min(xs), max(xs)), (min(ys), max(ys))), control_period)
            unstable = theory[2] >= 1.0
            lines += ["## The linear theory", "",
                      f"Spectral radius of the sampled observer loop (eq. 16, 24, 31; gain eq. 45, nominal design) on "
                      f"{THEORY_POINTS}×{THEORY_POINTS} points of ({kx}, {ky}): {100 * unstable.mean():.0f} % predicted "
                      f"unstable (ρ ≥ 1); ρ from {theory[2].min():.5f} to {theory[2].max():.4f}. The maps draw ρ = 1.", ""]
        for c in sorted({str(r["controller"]) for r in rows}):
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
    sel = [r for r in rows if str(r["controller"]) == controller]
    xv = sorted({r["values"][kx] for r in sel})
    yv = sorted({r["values"][ky] for r in sel})
    cells: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for r in sel:
        cells.setdefault((yv.index(r["values"][ky]), xv.index(r["values"][kx])), []).append(r)
    several = any(len(runs) > 1 for runs in cells.values())
    status = np.full((len(yv), len(xv)), np.nan)
    labels: dict[tuple[int, int], str] = {}
    for (i, j), runs in cells.items():
        done = [r for r in runs if r["status"] == "completed"]
        finals = [fx for r in done if (fx := (r.get("final_error") or {}).get("x")) is not None]
        med = f"{statistics.median(finals):.1e}" if finals else ""
        if len(done) == len(runs):
            status[i, j] = STATUS_CODES["completed"]
            labels[i, j] = med if len(runs) == 1 else f"{len(runs)}/{len(runs)}\n{med}"
        elif done:
            status[i, j] = MIXED
            labels[i, j] = f"{len(done)}/{len(runs)}\n{med}"
        else:
            worst = statistics.mode(r["status"] for r in runs)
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
    if theory is not None and controller.endswith("dob"):
        txs, tys, rho = theory
        # theory grid in the index coordinates of the map (axes are evenly spaced in value)
        jx = np.interp(txs, xv, np.arange(len(xv)))
        iy = np.interp(tys, yv, np.arange(len(yv)))
        ax.contour(jx, iy, rho, levels=[1.0], colors="k", linewidths=1.5)
        ax.plot([], [], "k-", label="linear theory: ρ = 1" + (" (other axes as in the base)" if several else ""))
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xticks(range(len(xv)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xv])
    ax.set_yticks(range(len(yv)), [f"{v:g}" if isinstance(v, float) else str(v) for v in yv])
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    ax.set_title(
        f"{controller}: green completed, orange fell, red diverged"
        + ("; yellow some: completed/runs" if several else "")
        + "; final |x| error [m]" + (" (median)" if several else ""),
        fontsize=9,
    )
    return save_figure(fig, path)
