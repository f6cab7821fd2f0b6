"""A tune's report: DIR/best.yaml (a scenario `controller:` block ready to paste), evaluation.json
(the defaults and the best options on the training and held-out conditions, condition by
condition), history.png (the optimisation history), importances.png (Optuna's PED-ANOVA parameter
importances), index.md and index.html (`twir_mj.output.report_html`), provenance.json."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import yaml

from twir_mj.output.files import write_atomic, write_json
from twir_mj.output.plots import new_figure, save_figure
from twir_mj.scenario.yaml_input import one_line

if TYPE_CHECKING:
    from twir_mj.studies.tune.run import Evaluation, TuneResult

__all__ = ["write_report", "importances", "best_yaml"]


def _fmt(v: Any, spec: str = ".4g") -> str:
    if isinstance(v, bool) or v is None or not isinstance(v, (int, float)):
        return str(v)
    return format(v, spec) if math.isfinite(v) else str(v)


IMPORTANCE_QUANTILE = 0.25
"""PED-ANOVA's top quantile: an option matters as far as the best quarter of the trials' values of it
differ from all trials' (a tenth, Optuna's default, is 2–4 trials in a study of 20–40)."""


def importances(result: "TuneResult") -> dict[str, float]:
    """Optuna's PED-ANOVA importance of each searched option over the completed trials (deterministic;
    fANOVA, Optuna's default, needs scikit-learn); {} when fewer than two completed or nothing varied."""
    import optuna

    states = optuna.trial.TrialState
    done = result.study.get_trials(deepcopy=False, states=(states.COMPLETE,))
    if len(done) < 2 or len(result.spec.search) < 1:
        return {}
    try:
        evaluator = optuna.importance.PedAnovaImportanceEvaluator(target_quantile=IMPORTANCE_QUANTILE)
        return {k: float(v) for k, v in optuna.importance.get_param_importances(result.study, evaluator=evaluator).items()}
    except (RuntimeError, ValueError, ZeroDivisionError, AssertionError):  # all values equal, too few trials
        return {}


def _counts(result: "TuneResult") -> dict[str, int]:
    trials = result.study.get_trials(deepcopy=False)
    out = {s: sum(t.state.name == s for t in trials) for s in ("COMPLETE", "PRUNED", "FAIL", "RUNNING")}
    out["feasible"] = sum(t.state.name == "COMPLETE" and bool(t.user_attrs.get("feasible")) for t in trials)
    return out


def best_yaml(result: "TuneResult", source: Path) -> str:
    """best.yaml's text: a comment saying where it comes from and what it scored, then `controller:`."""
    best, spec = result.best, result.spec
    assert best is not None and result.best_controller is not None
    sc = result.scores
    lines = [f"# twir tune {source.name}: trial {best.number} of {len(result.study.trials)}, "
             f"{spec.objective.aggregate} {spec.objective.metric} ({spec.objective.direction})",
             f"# training conditions: {_fmt(sc['train']['best'].score.value)} (defaults "
             f"{_fmt(sc['train']['default'].score.value)}); held-out: {_fmt(sc['test']['best'].score.value)} "
             f"(defaults {_fmt(sc['test']['default'].score.value)})"]
    if not sc["train"]["best"].score.feasible:
        lines.append("# infeasible: no trial held the constraints in every training condition")
    body = yaml.safe_dump({"controller": _plain(result.best_controller)}, sort_keys=False, default_flow_style=False,
                          width=100)
    return "\n".join(lines) + "\n" + body


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _history(result: "TuneResult", path: Path) -> Path:
    """Each trial's score (feasible, infeasible, pruned at its last reported condition) and the best so far."""
    trials = result.study.get_trials(deepcopy=False)
    sign = 1.0 if result.spec.objective.direction == "minimize" else -1.0
    fig, axes = new_figure(1, 1, (6.4, 4.0))
    ax = axes[0, 0]
    groups: dict[str, tuple[list[int], list[float]]] = {"feasible": ([], []), "infeasible": ([], []), "pruned": ([], [])}
    best, best_x, best_y = math.inf, [], []
    for t in trials:
        if t.state.name == "COMPLETE":
            group = "feasible" if t.user_attrs.get("feasible") else "infeasible"
            value = float(t.value)
        elif t.state.name == "PRUNED" and t.intermediate_values:
            group, value = "pruned", float(t.intermediate_values[max(t.intermediate_values)])
        else:
            continue
        groups[group][0].append(t.number)
        groups[group][1].append(value)
        if group == "feasible" and sign * value < best:
            best = sign * value
        if math.isfinite(best):
            best_x.append(t.number)
            best_y.append(sign * best)
    for (name, (xs, ys)), style in zip(groups.items(), ("o", "x", "v")):
        if xs:
            ax.plot(xs, ys, style, label=f"{name} ({len(xs)})", fillstyle="none" if name != "feasible" else "full")
    if best_x:
        ax.step(best_x, best_y, "-", where="post", label="best feasible so far")
    values = [y for _, ys in groups.values() for y in ys]
    if values and min(values) > 0 and max(values) / min(values) > 50:
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"{result.spec.objective.aggregate} {one_line(result.spec.objective.metric, 40)}")
    ax.set_title(f"{len(trials)} trials (penalty {result.spec.penalty:g} × (1 + violating share))", fontsize=9)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def _importance_figure(imp: Mapping[str, float], path: Path) -> Path:
    fig, axes = new_figure(1, 1, (6.4, 0.6 + 0.4 * max(2, len(imp))))
    ax = axes[0, 0]
    names = list(imp)[::-1]
    ax.barh(range(len(names)), [imp[n] for n in names])
    ax.set_yticks(range(len(names)), [one_line(n, 40) for n in names], fontsize=8)
    ax.set_xlabel(f"importance (PED-ANOVA, best {IMPORTANCE_QUANTILE:.0%} of the trials against all)")
    return save_figure(fig, path)


def _score_row(name: str, ev: "Evaluation | None", n_label: str) -> str:
    if ev is None:
        return f"| {name} | — | — | {n_label} |"
    s = ev.score
    state = "feasible" if s.feasible else f"infeasible ({s.violating} of {s.n} conditions violate)"
    done = sum(r["status"] == "completed" for r in ev.rows)
    return f"| {name} | {_fmt(s.value)} | {state} | {done} of {s.n} completed |"


def _range_text(r: Any) -> str:
    if r.choices is not None:
        return "choices " + ", ".join(_fmt(c) for c in r.choices)
    kind, (lo, hi) = ("log", r.log) if r.log else ("int", r.int_) if r.int_ else ("float", r.float_)
    return f"{kind} [{_fmt(lo)}, {_fmt(hi)}]"


def _markdown(result: "TuneResult", source: Path, imp: Mapping[str, float], figures: list[str]) -> str:
    spec, sc, best = result.spec, result.scores, result.best
    counts = _counts(result)
    o = spec.objective
    c = spec.constraints
    bounds = ", ".join(f"{k} < {v}" for k, v in c.below.items())
    grid = "the grid × " if spec.grid else ""
    text = [f"# Tune: {spec.description or source.stem}", "",
            f"Tune file {source.name} (copy: tune.yaml); base scenario {spec.base}. Objective: the {o.aggregate} of "
            f"{o.metric} over the conditions, {o.direction}d. Constraints in every condition: "
            f"{'completed' if c.completed else 'none on completion'}{'; ' + bounds if bounds else ''}; a trial "
            f"violating them in k of n conditions scores {spec.penalty:g} × (1 + k/n).", "",
            f"Trials: {len(result.study.trials)} ({counts['COMPLETE']} complete, {counts['feasible']} of them "
            f"feasible; {counts['PRUNED']} pruned; {counts['FAIL']} failed), TPE seeded {spec.seed}, "
            f"{spec.startup_trials} random start-up trials; {result.trials_before} were done before this run"
            + (f", trials {', '.join(map(str, result.recovered))} left running by a kill were marked failed and "
               "asked again" if result.recovered else "") + f". This run's wall time: {result.wall_s:.1f} s.", "",
            "## Scores", "",
            f"Training: {len(sc['train']['default'].rows)} conditions ({grid}{spec.random.n} draws, seed "
            f"{spec.random.seed}); held out: {len(sc['test']['default'].rows)} ({grid}{spec.test_draws.n} draws, "
            f"seed {spec.test_draws.seed}), never seen by the search.", "",
            "| options on conditions | score | constraints | runs |", "|---|---|---|---|"]
    for split, label in (("train", "training"), ("test", "held-out")):
        text.append(_score_row(f"defaults, {label}", sc[split]["default"], ""))
        text.append(_score_row(f"best (trial {best.number if best else '—'}), {label}", sc[split].get("best"), "no trial completed"))
    text += ["", "## Options", "", "| option | searched | default | best | importance |", "|---|---|---|---|---|"]
    defaults = result.defaults
    for key, r in spec.search.items():
        b = best.params.get(key) if best is not None else None
        text.append(f"| {key} | {_range_text(r)} | {_fmt(defaults.get(key))} | {_fmt(b)} | {_fmt(imp.get(key), '.2f') if imp else '—'} |")
    if best is not None:
        text += ["", "## best.yaml", "", "```yaml", best_yaml(result, source).rstrip(), "```"]
    else:
        text += ["", "No trial completed every training condition: no best.yaml."]
    text += [""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(text) + "\n"


def write_report(result: "TuneResult", out: Path, source: Path, provenance: Mapping[str, Any]) -> list[Path]:
    """Write the report files into `out` (each atomically); return their paths."""
    from twir_mj.output import provenance as prov
    from twir_mj.output.report_html import write_index

    paths: list[Path] = []
    sc = result.scores

    def evaluation(ev: "Evaluation | None") -> Any:
        return None if ev is None else {"score": ev.score.value, "feasible": ev.score.feasible,
                                        "violating": ev.score.violating, "conditions": ev.rows}

    data = {"best_trial": None if result.best is None else result.best.number,
            "best_params": None if result.best is None else result.best.params,
            "controller": result.best_controller, "wall_s": result.wall_s,
            **{split: {k: evaluation(sc[split].get(k)) for k in ("default", "best")} for split in ("train", "test")}}
    write_json(out / "evaluation.json", data)
    paths.append(out / "evaluation.json")
    if result.best is not None:
        text = best_yaml(result, source)
        write_atomic(out / "best.yaml", lambda fh: fh.write(text.encode("utf-8")), ".yaml")
        paths.append(out / "best.yaml")
    figures = [_history(result, out / "history.png").name]
    imp = importances(result)
    if imp:
        figures.append(_importance_figure(imp, out / "importances.png").name)
    elif (out / "importances.png").exists():
        (out / "importances.png").unlink()
    md = _markdown(result, source, imp, figures)
    write_atomic(out / "index.md", lambda fh: fh.write(md.encode("utf-8")), ".md")
    paths += [out / f for f in figures] + [out / "index.md", prov.write(out, provenance)]
    paths.append(write_index(out, kind="tune", title=f"Tune: {result.spec.description or source.stem}"))
    return paths
