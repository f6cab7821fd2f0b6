"""`twir compare SCENARIO.yaml --controllers a,b,c [--out DIR] [--plant mujoco|analytic]`.

Runs the same situation (plant, initial state, reference, disturbances, sensor, actuator,
environment, seed) once per controller and reports, per controller: RMS and final errors of x, θ,
ψ, the largest torque, the torque smoothness (RMS of the torque rate), the time of the fall if it
falls, and the controller's compute time per step. Prints one table and, with --out, writes
DIR/compare.json (controller name → its kind, options as applied, description and metrics) and
DIR/compare.png (overlaid errors, torques), beside DIR/scenario.yaml, provenance.json, index.html.

A controller named like the scenario's own keeps the scenario's options (gain, Q, γ …); the
others get their defaults, except that the lqr/tracking family inherits the scenario's `gain`.
An item that is a factory reference ("path/file.py:name", "pkg.module:name") is a `kind: python`
controller (observer: none, no options), or the scenario's own python controller where it names
the same factory; it is labelled by its name ("file:name", `controllers.python.default_name`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from twir_mj.controllers import python
from twir_mj.controllers.registry import controller_spec
from twir_mj.errors import ScenarioError, UsageError
from twir_mj.progress import ProgressFn
from twir_mj.scenario.schema import Scenario, with_changes
from twir_mj.sim.loop import SimResult, simulate
from twir_mj.sim.robot import scenario_controller
from twir_mj.model.state import S

__all__ = ["ENGINES", "compare", "controller_for", "label_of", "metrics_of", "plot_compare", "COMPARE_JSON", "COMPARE_PNG"]

COMPARE_JSON = "compare.json"
COMPARE_PNG = "compare.png"
_GAIN_KINDS = ("lqr", "lqr_dob", "tracking", "tracking_dob")


def label_of(scenario: Scenario, kind: str) -> str:
    """What the comparison calls `kind`: the kind, or a python controller's name."""
    own = scenario.controller
    if own.kind == "python" and kind in ("python", own.factory):
        return own.label
    return python.default_name(kind) if python.is_factory_reference(kind) else kind


def controller_for(scenario: Scenario, kind: str) -> Any:
    """The controller spec `kind` (a kind, or an absolute factory reference) gets in this
    comparison (see the module docstring)."""
    own = scenario.controller
    if python.is_factory_reference(kind):
        if own.kind == "python" and own.factory == kind:
            return own
        return {"kind": "python", "factory": kind}
    if kind == own.kind:
        return own
    if kind in _GAIN_KINDS and own.kind in _GAIN_KINDS and "gain" in own.model_fields_set:
        return controller_spec(kind=kind, gain=own.gain)
    return controller_spec(kind=kind)


def metrics_of(result: SimResult, description: str | None = None) -> dict[str, Any]:
    """One controller's entry of compare.json: the controller first (`controller` and `kind`: its
    kind; `description`: `description`, the kind's one line as `twir list controllers` prints it;
    `options`: its spec as applied, `model_dump`), then summary.json's figures (without the
    scenario's description, which is scenario.yaml's), time_to_fall [s] (None unless it fell) and
    the compute time per step [s]."""
    from twir_mj.output.metrics import summarize

    spec = result.scenario.controller
    figures = summarize(result)
    figures.pop("description", None)  # the scenario's words, not this controller's
    out: dict[str, Any] = {
        "controller": figures.pop("controller"), "kind": spec.kind, "description": description,
        "options": spec.model_dump(mode="json"), **figures,
    }
    out["time_to_fall"] = result.t_end if result.fell else None
    out["compute_per_step_mean_s"] = result.extras.get("compute_per_step_mean_s")
    out["compute_per_step_max_s"] = result.extras.get("compute_per_step_max_s")
    return out


ENGINES = ("single", "batch")
"""How compare steps its runs: one run after another (`simulate`, the default) or all controllers
in lockstep (`twir_mj.batch.simulate_batch`); the same results bit for bit, apart from the timing
fields."""


def compare(scenario: Scenario, kinds: Sequence[str], plant: str = "mujoco", *,
            descriptions: Mapping[str, str] | None = None,
            progress: ProgressFn | None = None,
            engine: str = "single") -> tuple[dict[str, dict], dict[str, SimResult]]:
    """Run `scenario` with each controller kind; (name → metrics_of, name → result).

    `descriptions`: kind → its one-line description (compare.json's `description`; None without);
    `progress`: called as progress(done, total) in control periods over all the runs (every run
    counted as the first one's length, so a fall only makes the count jump). `engine` "single" (the
    default): one `simulate` after another (each controller's own compute time); "batch": the runs
    in one lockstep batch, each result `simulate`'s bit for bit, its wall time the batch's per run
    and its compute time per step the controller's as the batch steps it. A comparison is a few
    robots, each controller a group of its own, where the batch is slower than simulate
    (docs/sweeps.md, "Engines"): hence the default."""
    if engine not in ENGINES:
        raise UsageError(f"--engine: expected one of {', '.join(ENGINES)} (got {engine!r})")
    metrics: dict[str, dict] = {}
    results: dict[str, SimResult] = {}
    per_run = [0]  # control periods of one run, known from the first progress call
    labels = [label_of(scenario, kind) for kind in kinds]
    if len(set(labels)) != len(labels):
        raise ScenarioError("--controllers", "(value)", f"expected controllers of distinct names (got {', '.join(labels)})")
    if "python" in kinds and scenario.controller.kind != "python":
        raise ScenarioError("--controllers", "python", "expected a factory (path/file.py:name or pkg.module:name): "
                            "the scenario's controller is not a python one")
    scenarios = [with_changes(scenario, "--controllers" if python.is_factory_reference(kind) else
                              f"{scenario.name} with controller {kind}", controller=controller_for(scenario, kind))
                 for kind in kinds]
    for sc in scenarios:  # a python controller's factory called once before any run (its errors: exit 2)
        if sc.controller.kind == "python":
            scenario_controller(sc)
    if engine == "batch":
        from twir_mj.batch.engine import simulate_batch

        n = len(scenarios)
        tick_all = None if progress is None else (lambda done, total: progress(done * n, total * n))
        for kind, sc, result in zip(labels, scenarios, simulate_batch(scenarios, plant, threads=1, progress=tick_all)):
            results[kind] = result
            own = descriptions.get(kind, descriptions.get(sc.controller.kind)) if descriptions is not None else None
            metrics[kind] = metrics_of(result, own)
        return metrics, results
    for i, (kind, sc) in enumerate(zip(labels, scenarios)):
        tick = None
        if progress is not None:
            def tick(done: int, total: int, i: int = i) -> None:
                per_run[0] = per_run[0] or total
                progress(i * per_run[0] + min(done, per_run[0]), len(kinds) * per_run[0])
        results[kind] = simulate(sc, plant, progress=tick)
        if progress is not None and per_run[0]:
            progress((i + 1) * per_run[0], len(kinds) * per_run[0])
        own = descriptions.get(kind, descriptions.get(sc.controller.kind)) if descriptions is not None else None
        metrics[kind] = metrics_of(results[kind], own)
    return metrics, results


def _fmt(v: Any, spec: str = ".4f") -> str:
    """A table cell: — for null, and 3 significant digits for values too large for `spec`'s width."""
    if v is None:
        return "—"
    return format(v, ".3g") if abs(v) >= 1e4 else format(v, spec)


def table(metrics: dict[str, dict]) -> str:
    """The comparison as a plain-text table."""
    w = max([16] + [len(name) + 1 for name in metrics])
    head = (
        f"{'controller':{w}s}{'status':>10s}{'rms x':>9s}{'rms θ':>9s}{'rms ψ':>9s}{'fin x':>9s}{'fin θ':>9s}"
        f"{'fin ψ':>9s}{'max|u|':>9s}{'rms du/dt':>11s}{'t_fall':>8s}{'µs/step':>9s}"
    )
    lines = [head]
    for name, m in metrics.items():
        rms, fin = m["rms_error"], m["final_error"]
        us = m["compute_per_step_mean_s"]
        lines.append(
            f"{name:{w}s}{m['status']:>10s}{_fmt(rms['x']):>9s}{_fmt(rms['theta']):>9s}{_fmt(rms['psi']):>9s}"
            f"{_fmt(fin['x']):>9s}{_fmt(fin['theta']):>9s}{_fmt(fin['psi']):>9s}{_fmt(m['max_abs_torque'], '.3f'):>9s}"
            f"{_fmt(m['rms_torque_rate'], '.2f'):>11s}{_fmt(m['time_to_fall'], '.3f'):>8s}"
            f"{_fmt(None if us is None else us * 1e6, '.1f'):>9s}"
        )
    return "\n".join(lines)


def plot_compare(results: dict[str, SimResult], path: Path) -> None:
    """Overlay of the errors x − x_d, θ − θ_d, ψ − ψ_d and the left/right torques (PNG, Agg)."""
    from matplotlib.figure import Figure

    from twir_mj.output.files import write_atomic

    fig = Figure(figsize=(9.0, 9.0), dpi=100, layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    labels = {S.X: "x − x_d [m]", S.THETA: "θ − θ_d [rad]", S.PSI: "ψ − ψ_d [rad]"}
    for name, r in results.items():
        e = r.x - r.x_ref
        for ax, (i, lab) in zip(axes[:3], labels.items()):
            ax.plot(r.t, e[:, i], label=name, lw=1)
            ax.set_ylabel(lab)
        axes[3].plot(r.t, r.u[:, 0], lw=0.8, label=name)
        axes[4].plot(r.t, r.u[:, 1], lw=0.8, label=name)
    axes[3].set_ylabel(r"$\tau_L$ [N·m]")
    axes[4].set_ylabel(r"$\tau_R$ [N·m]")
    axes[4].set_xlabel("t [s]")
    axes[0].legend(loc="best", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    write_atomic(path, lambda fh: fig.savefig(fh, format="png"), ".png")
