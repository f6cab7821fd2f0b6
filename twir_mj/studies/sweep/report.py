"""A sweep's results as a report: DIR/summary.md and PNG maps, with the linear theory beside them.

- per axis (and per controller): the share of runs that completed and the median final errors;
- for the first two grid axes: a robustness map per controller (completed / fell / diverged /
  failed, and the final |x| error), and, where both axes scale the plant's perturbation
  (plant.perturbation_scale.*), the boundary ρ(F) = 1 the linear theory predicts for that
  controller's sampled loop under the nominal design (twir_mj.model.stability), so simulation and
  prediction can be compared where they part; with one grid axis, completion and the median
  final |x| against it (axis.png); with none, no figure, and summary.md says why.

The theory (`twir_mj.model.stability`) is the sampled loop of a static linear state feedback u = −K x,
with or without the paper's compound observer's compensation −d̂ (eq. 16, 24), on the true model
linearised at upright. It applies to a kind whose law near upright is exactly that
(`theory_loop`): lqr, tracking (its feedforward is an input, not a loop: the same F), pd_cascade
(its equivalent gain while the pitch setpoint is not limited), hinf_relin (its gain K0 at
upright: re-linearising changes K only to second order), each with `_dob` for the observer; not
to the *_dob_robust kinds, whose Q-filter on d̂ is a state the theory does not have (unless
q_bandwidth is null), nor to a law it does not know.

The report copes with any rows a results file can hold: failed runs without figures, an axis
whose values mix numbers and strings, a figure missing or not a number (shown as –), an axis
value for which the theory cannot be computed (the report says so and draws no boundary).
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from twir_mj.output.plots import new_figure, save_figure
from twir_mj.studies.sweep.folder import SUMMARY_FILE, map_name
from twir_mj.scenario.yaml_input import one_line

__all__ = ["write_report", "map_cells", "map_name", "theory_loop", "SUMMARY_FILE", "AXIS_FIGURE", "MIXED",
           "BASE_LABEL"]

AXIS_FIGURE = "axis.png"
"""The figure of a one-axis sweep: completion and the median final |x| against the axis."""
BASE_LABEL = "base"
"""The controller label of a row that names none (a report given rows without their kind)."""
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


def _controller(row: dict[str, Any]) -> str:
    """The controller kind a row ran (BASE_LABEL when the row names none)."""
    c = row.get("controller")
    return one_line(c, 60) if isinstance(c, str) and c else BASE_LABEL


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
        for c in sorted({_controller(r) for r in rows}):
            sel = [r for r in rows if repr(_values(r).get(key)) == repr(v) and _controller(r) == c]
            if not sel:
                continue
            ok = sum(_status(r) == "completed" for r in sel)
            fx = _median([_figure(r, "final_error", "x") for r in sel if _status(r) == "completed"])
            fp = _median([_figure(r, "final_error", "psi") for r in sel if _status(r) == "completed"])
            shown = _fmt(v) if isinstance(v, float) else one_line(str(v), 60).replace("|", "\\|")
            out.append(f"| {shown} | {c} | {len(sel)} | {ok}/{len(sel)} ({100 * ok / len(sel):.0f} %) | {_fmt(fx)} | {_fmt(fp)} |")
    return out + [""]


Loop = tuple[np.ndarray, bool]
"""(K, observer): the 2×6 gain of the law near upright, and whether the compound observer's −d̂ is added."""


def theory_loop(controller: Any) -> Loop | str:
    """The loop the linear theory models for a built controller (`control.WithObserver`,
    `WithRobustObserver` or `WithoutObserver` around a law), or why it does not apply (a
    sentence). See the module docstring for the principle."""
    from twir_mj.controllers import baselines
    from twir_mj.controllers import paper as control
    from twir_mj.controllers.python import CheckedLaw

    law = getattr(controller, "law", None)
    if isinstance(controller, control.WithRobustObserver) and controller.alpha is not None:
        return ("not applicable: its Q-filter (a low-pass on d̂, q_bandwidth) is a state of the loop the "
                "theory does not have")
    if isinstance(law, control.StateFeedbackLaw):  # lqr; tracking: the feedforward is an input, F is the same
        K = np.asarray(law.K, dtype=float)
    elif isinstance(law, baselines.PDCascade):
        K = law.equivalent_gain()  # while the pitch setpoint is not limited (near upright)
    elif isinstance(law, baselines.HinfRelin):
        K = np.asarray(law.K0, dtype=float)  # re-linearising moves K only to second order in x
    else:
        shown = law.law if isinstance(law, CheckedLaw) else law  # a user's law: its own class
        return f"not applicable: its law ({type(shown).__name__}) is not a static linear feedback the theory knows"
    if isinstance(controller, control.WithObserver):
        return K, True
    if isinstance(controller, control.WithoutObserver):
        return K, False
    return f"not applicable: {type(controller).__name__} is not a loop the theory knows"


def _default_loop(kind: str, Ts: float) -> Loop | str:
    """`theory_loop` of a kind with its default options (for rows given without their scenarios)."""
    from twir_mj.controllers.registry import CONTROLLER_KINDS, build_controller, controller_spec

    if kind not in CONTROLLER_KINDS:
        return f"not applicable: {one_line(kind, 40)} is not a controller kind"
    return theory_loop(build_controller(controller_spec(kind=kind), Ts))


def theory_params(base_plant: dict[str, Any], keys: tuple[str, str],
                  ranges: tuple[tuple[float, float], tuple[float, float]],
                  nominal: Any = None) -> tuple[np.ndarray, np.ndarray, list[list[Any]]]:
    """(xs, ys, the true Params at each (y, x)) on a THEORY_POINTS² grid of two perturbation-scale axes,
    the perturbation added to `nominal` (the scenario's robot, `sim.robot.nominal_params`; default the paper's)."""
    from twir_mj.scenario.schema import PlantSpec

    xs = np.linspace(*ranges[0], THEORY_POINTS)
    ys = np.linspace(*ranges[1], THEORY_POINTS)
    grid = []
    for y in ys:
        row = []
        for x in xs:
            scale = dict(base_plant.get("perturbation_scale", {}))
            scale[keys[0].removeprefix(SCALE_PREFIX)] = float(x)
            scale[keys[1].removeprefix(SCALE_PREFIX)] = float(y)
            spec = PlantSpec.model_validate({**base_plant, "perturbation_scale": scale})
            row.append(spec.params() if nominal is None else spec.params(nominal))
        grid.append(row)
    return xs, ys, grid


def theory_map(base_plant: dict[str, Any], keys: tuple[str, str], ranges: tuple[tuple[float, float], tuple[float, float]],
               Ts: float, loop: Loop | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X, Y, ρ) on a THEORY_POINTS² grid of two perturbation-scale axes for `loop` (default: the
    paper's gain eq. 45 with the observer), nominal design."""
    from twir_mj.controllers.paper import PAPER_K

    xs, ys, grid = theory_params(base_plant, keys, ranges)
    return xs, ys, _rho(grid, loop or (PAPER_K, True), Ts)


def _rho(grid: list[list[Any]], loop: Loop, Ts: float, nominal: Any = None) -> np.ndarray:
    from twir_mj.model.params import PAPER
    from twir_mj.model.stability import spectral_radius

    K, observer = loop
    nominal = PAPER if nominal is None else nominal
    return np.array([[spectral_radius(p, nominal, K, Ts, observer) for p in row] for row in grid])


def _loop_text(loop: Loop) -> str:
    return ("with the compound observer (eq. 16, 24, 31)" if loop[1] else "without observer (Φ − ΓK)") + \
        ", its gain near upright"


def _theory(rows: list[dict[str, Any]], kx: str, ky: str, controllers: list[str], base_plant: dict[str, Any] | None,
            Ts: float, loops: Mapping[str, Loop | str], nominal: Any = None) -> tuple[list[str], dict[str, Any]]:
    """The summary's theory section and each controller's (xs, ys, ρ) to draw."""
    lines = ["## The linear theory", ""]
    drawn: dict[str, Any] = {}
    if not (kx.startswith(SCALE_PREFIX) and ky.startswith(SCALE_PREFIX)) or base_plant is None or not rows:
        return lines + [f"Not drawn: the linear theory's boundary needs both map axes to scale the plant's "
                        f"perturbation ({SCALE_PREFIX}*).", ""], drawn
    xs = [x for r in rows if (x := _number(_values(r).get(kx))) is not None]
    ys = [y for r in rows if (y := _number(_values(r).get(ky))) is not None]
    try:  # a scale the plant cannot take (beyond its bound, non-physical): no theory, said so
        txs, tys, grid = theory_params(base_plant, (kx, ky), ((min(xs), max(xs)), (min(ys), max(ys))), nominal)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        return lines + [f"Not computed over ({kx}, {ky}): {one_line(f'{type(exc).__name__}: {exc}', 200)}.", ""], drawn
    lines += [f"Spectral radius ρ of the sampled loop (nominal design, true model linearised at upright) on "
              f"{THEORY_POINTS}×{THEORY_POINTS} points of ({kx}, {ky}); the map draws ρ = 1 where the theory applies:", ""]
    for c in controllers:
        loop = loops[c]
        if isinstance(loop, str):
            lines.append(f"- {c}: {loop}.")
            continue
        try:
            rho = _rho(grid, loop, Ts, nominal)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            lines.append(f"- {c}: not computed ({one_line(f'{type(exc).__name__}: {exc}', 200)}).")
            continue
        drawn[c] = (txs, tys, rho)
        lines.append(f"- {c} ({_loop_text(loop)}): {100 * (rho >= 1.0).mean():.0f} % predicted unstable (ρ ≥ 1); "
                     f"ρ from {rho.min():.5f} to {rho.max():.4f}.")
    return lines + [""], drawn


def write_report(rows: list[dict[str, Any]], grid_keys: Sequence[str], out: Path, *, title: str,
                 base_plant: dict[str, Any] | None = None, control_period: float = 1e-3, plant: str | None = None,
                 controllers: Mapping[str, Any] | None = None, about: Sequence[str] = (),
                 nominal: Any = None) -> list[Path]:
    """DIR/summary.md, DIR/map_<controller>.png (two grid axes or more) or DIR/axis.png (one).

    plant: the plant the runs ran on (stated); controllers: each kind's built controller (the
    theory's loop, `theory_loop`; default: the kind with its default options); about: lines
    stated under the title (the base scenario, overrides); nominal: the robot's nominal Params the
    controllers were designed on and the perturbation is added to (default the paper's)."""
    written: list[Path] = []
    n = len(rows)
    counts = {s: sum(_status(r) == s for r in rows) for s in STATUS_CODES}
    lines = [f"# {title}", ""]
    if plant is not None:
        lines += [f"Plant: {one_line(plant, 40)}.", ""]
    lines += [one_line(a, 300) for a in about] + ([""] if about else [])
    lines += [f"{n} runs: " + ", ".join(f"{v} {k}" for k, v in counts.items() if v), ""]
    keys = list(dict.fromkeys(k for r in rows for k in _values(r)))
    for key in keys:
        if len({repr(_values(r).get(key)) for r in rows}) <= 12:
            lines += _axis_table(rows, key)
    failed = [r for r in rows if _status(r) == "failed"][:5]
    if failed:
        lines += ["## Failed runs (first 5)", ""] + [
            f"- `{one_line(str(r.get('id')), 20)}` {one_line(repr(_values(r)), 200)}: {one_line(str(r.get('reason', '')), 300)}"
            for r in failed] + [""]
    kinds = sorted({_controller(r) for r in rows})
    if len(grid_keys) >= 2:
        kx, ky = grid_keys[0], grid_keys[1]
        loops = {c: theory_loop(controllers[c]) if controllers and c in controllers else _default_loop(c, control_period)
                 for c in kinds}
        theory_lines, drawn = _theory(rows, kx, ky, kinds, base_plant, control_period, loops, nominal)
        lines += theory_lines
        for c in kinds:
            written.append(_map(rows, c, kx, ky, drawn.get(c), out / map_name(c)))
        lines += ["## Maps", ""] + [f"![{p.stem}]({p.name})" for p in written] + [""]
    elif len(grid_keys) == 1 and rows:
        written.append(_axis_figure(rows, grid_keys[0], kinds, out / AXIS_FIGURE))
        lines += ["## Against the axis", "", f"![{written[-1].stem}]({written[-1].name})", "",
                  "No map: a map needs two grid axes (this sweep has one).", ""]
    else:
        lines += ["## Figures", "", "None: a map needs two grid axes and the axis figure one; this sweep has no grid "
                  "axis (its random draws are each a line of results.jsonl).", ""]
    from twir_mj.output.files import write_atomic

    text = "\n".join(lines) + "\n"
    write_atomic(out / SUMMARY_FILE, lambda fh: fh.write(text.encode("utf-8")), ".md")
    return [out / SUMMARY_FILE, *written]


def _axis_figure(rows: list[dict[str, Any]], key: str, controllers: list[str], path: Path) -> Path:
    """Completion [%] and the median final |x| [m] of the completed runs against the one grid axis,
    a line per controller (categorical positions when the axis is not all numbers)."""
    values = sorted({repr(_values(r).get(key)): _values(r).get(key) for r in rows}.values(), key=_order)
    numeric = all(_number(v) is not None for v in values)
    pos = [float(v) if numeric else float(i) for i, v in enumerate(values)]
    fig, axes = new_figure(2, 1, (6.4, 5.6))
    share_ax, err_ax = axes[0, 0], axes[1, 0]
    styles = ("o-", "s--", "^:", "D-.")  # lines that coincide stay visible
    for n, c in enumerate(controllers):
        share, err = [], []
        for v in values:
            sel = [r for r in rows if _controller(r) == c and repr(_values(r).get(key)) == repr(v)]
            done = [r for r in sel if _status(r) == "completed"]
            share.append(100 * len(done) / len(sel) if sel else np.nan)
            med = _median([_figure(r, "final_error", "x") for r in done])
            err.append(np.nan if med is None else med)
        style = styles[n % len(styles)]
        share_ax.plot(pos, share, style, label=c, fillstyle="none" if n % 2 else "full")
        err_ax.plot(pos, err, style, label=c, fillstyle="none" if n % 2 else "full")
    share_ax.set_ylabel("completed [%]")
    share_ax.set_ylim(-5, 105)
    share_ax.legend(fontsize=8)
    err_ax.set_ylabel("median final |x| [m]\n(completed runs)")
    err_ax.set_xlabel(one_line(key, 80))
    if not numeric:
        for ax in (share_ax, err_ax):
            ax.set_xticks(pos, [one_line(_label(v), 20) for v in values])
    share_ax.set_title(f"{len(rows)} runs against {one_line(key, 60)}", fontsize=9)
    return save_figure(fig, path)


def map_cells(
    rows: list[dict[str, Any]], controller: str, kx: str, ky: str
) -> tuple[list[Any], list[Any], np.ndarray, dict[tuple[int, int], str], bool]:
    """The cells of `controller`'s map over grid axes kx, ky: (x values, y values, status code per
    cell (len(y), len(x)), label per cell, whether a cell holds several runs). A cell holds every
    run at its (kx, ky) values: with further axes, several; it is completed when all of them
    completed, MIXED when some did (labelled completed/runs and the median final |x| of those),
    else the status of most of them."""
    sel = [r for r in rows if _controller(r) == controller]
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
    boundary ρ = 1 when given (`theory`: its xs, ys, ρ for this controller's loop)."""
    from matplotlib.colors import ListedColormap

    xv, yv, status, labels, several = map_cells(rows, controller, kx, ky)
    fig, axes = new_figure(1, 1, (6.4, 5.0))
    ax = axes[0, 0]
    cmap = ListedColormap(["#4caf50", "#ff9800", "#e53935", "#9e9e9e", "#fdd835"])
    ax.pcolormesh(np.arange(len(xv) + 1) - 0.5, np.arange(len(yv) + 1) - 0.5, status, cmap=cmap, vmin=-0.5, vmax=MIXED + 0.5)
    for (i, j), text in labels.items():
        ax.text(j, i, text, ha="center", va="center", fontsize=7)
    numeric = all(_number(v) is not None for v in (*xv, *yv)) and len(xv) >= 2 and len(yv) >= 2
    if theory is not None and numeric:
        txs, tys, rho = theory
        other = " (other axes as in the base)" if several else ""
        if rho.min() < 1.0 < rho.max():
            # theory grid in the index coordinates of the map (axes are evenly spaced in value)
            jx = np.interp(txs, xv, np.arange(len(xv)))
            iy = np.interp(tys, yv, np.arange(len(yv)))
            ax.contour(jx, iy, rho, levels=[1.0], colors="k", linewidths=1.5)
            ax.plot([], [], "k-", label="linear theory: ρ = 1" + other)
        else:  # no boundary inside the map: said in the legend instead of a contour of nothing
            ax.plot([], [], " ", label=f"linear theory: ρ {'<' if rho.max() < 1.0 else '≥'} 1 over the whole map" + other)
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
