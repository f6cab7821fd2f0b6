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

__all__ = ["write_report", "SUMMARY_FILE"]

SUMMARY_FILE = "summary.md"
SCALE_PREFIX = "plant.perturbation_scale."
STATUS_CODES = {"completed": 0, "fell": 1, "diverged": 2, "failed": 3}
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


def _map(rows: list[dict[str, Any]], controller: str, kx: str, ky: str, theory: Any, path: Path) -> Path:
    from matplotlib.colors import ListedColormap

    sel = [r for r in rows if str(r["controller"]) == controller]
    xv = sorted({r["values"][kx] for r in sel})
    yv = sorted({r["values"][ky] for r in sel})
    status = np.full((len(yv), len(xv)), np.nan)
    final = np.full((len(yv), len(xv)), np.nan)
    for r in sel:
        i, j = yv.index(r["values"][ky]), xv.index(r["values"][kx])
        status[i, j] = STATUS_CODES[r["status"]]
        fx = (r.get("final_error") or {}).get("x")
        final[i, j] = fx if fx is not None and r["status"] == "completed" else np.nan
    fig, axes = new_figure(1, 1, (6.4, 5.0))
    ax = axes[0, 0]
    cmap = ListedColormap(["#4caf50", "#ff9800", "#e53935", "#9e9e9e"])
    ax.pcolormesh(np.arange(len(xv) + 1) - 0.5, np.arange(len(yv) + 1) - 0.5, status, cmap=cmap, vmin=-0.5, vmax=3.5)
    for i in range(len(yv)):
        for j in range(len(xv)):
            if math.isfinite(final[i, j]):
                ax.text(j, i, f"{final[i, j]:.1e}", ha="center", va="center", fontsize=7)
            elif math.isfinite(status[i, j]):
                ax.text(j, i, next(k for k, v in STATUS_CODES.items() if v == status[i, j]), ha="center", va="center", fontsize=7)
    if theory is not None and controller.endswith("dob"):
        txs, tys, rho = theory
        # theory grid in the index coordinates of the map (axes are evenly spaced in value)
        jx = np.interp(txs, xv, np.arange(len(xv)))
        iy = np.interp(tys, yv, np.arange(len(yv)))
        ax.contour(jx, iy, rho, levels=[1.0], colors="k", linewidths=1.5)
        ax.plot([], [], "k-", label="linear theory: ρ = 1")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xticks(range(len(xv)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xv])
    ax.set_yticks(range(len(yv)), [f"{v:g}" if isinstance(v, float) else str(v) for v in yv])
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    ax.set_title(f"{controller}: green completed, orange fell, red diverged; final |x| error [m]", fontsize=9)
    return save_figure(fig, path)
