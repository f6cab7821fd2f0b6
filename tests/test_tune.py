"""twir tune: a tiny tune on the analytic plant writes its study, best.yaml (a controller block the
scenario schema takes) and index.md; a study resumes without repeating a trial (also after a kill
left one running) and asks what the uninterrupted study would (seeded); two workers share one
study; a trial violating a constraint is pruned; bad tune files are one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import optuna
import pytest
import yaml

from twir_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from twir_mj.scenario.schema import parse_scenario
from twir_mj.studies.tune.objective import value_at
from twir_mj.studies.tune.spec import METRICS
from twir_mj.studies.tune.study import STUDY_FILE, STUDY_NAME

BASE = {
    "duration": 0.1,
    "plant": {"perturbation": "none"},
    "initial_state": {"theta": 0.1},
    "reference": {"kind": "setpoint", "x": 0.0},
    "controller": {"kind": "lqr_dob_robust"},
}


def tune_file(tmp_path: Path, name: str = "tune.yaml", **over: object) -> Path:
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(BASE))
    data = {
        "base": "base.yaml",
        "random": {"n": 2, "seed": 0, "ranges": {"initial_state.x": [-0.1, 0.1], "initial_state.theta": [0.1, 0.2]}},
        "test_draws": {"n": 2, "seed": 1},
        "search": {"controller.q_bandwidth": {"log": [20.0, 400.0]},
                   "controller.estimate_limit": {"choices": [0.5, 1.0, None]}},
        "objective": {"metric": "rms_error.theta", "aggregate": "worst"},
        "trials": 3,
        "startup_trials": 2,
    } | over
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def tune(path: Path, out: Path, *extra: str) -> int:
    return main(["tune", str(path), "--out", str(out), "--plant", "analytic", "--quiet", *extra])


def trials(out: Path) -> list[optuna.trial.FrozenTrial]:
    study = optuna.load_study(study_name=STUDY_NAME, storage=f"sqlite:///{out / STUDY_FILE}")
    return study.get_trials()


def test_a_tiny_tune_writes_its_study_a_pasteable_best_yaml_and_its_report(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert tune(tune_file(tmp_path), out) == EXIT_OK
    done = trials(out)
    assert [t.number for t in done] == [0, 1, 2] and all(t.state.name == "COMPLETE" for t in done)
    best = yaml.safe_load((out / "best.yaml").read_text())
    assert set(best) == {"controller"} and best["controller"]["kind"] == "lqr_dob_robust"
    scenario = parse_scenario(BASE | best, "best.yaml")  # the block pasted into the base validates
    assert 20.0 <= scenario.controller.q_bandwidth <= 400.0
    evaluation = json.loads((out / "evaluation.json").read_text())
    best_trial = min(done, key=lambda t: t.value)
    assert evaluation["best_trial"] == best_trial.number and evaluation["best_params"] == best_trial.params
    assert evaluation["train"]["best"]["score"] == pytest.approx(best_trial.value, rel=0, abs=0)  # the same runs again
    assert len(evaluation["test"]["best"]["conditions"]) == 2 and evaluation["test"]["best"]["feasible"]
    index = (out / "index.md").read_text()
    assert "held-out" in index and "![history.png](history.png)" in index and "controller.q_bandwidth" in index
    assert (out / "history.png").stat().st_size > 0 and (out / "index.html").is_file()


def test_a_resumed_study_keeps_its_trials_and_the_same_seed_asks_what_an_uninterrupted_one_would(tmp_path: Path) -> None:
    two = tmp_path / "two"
    assert tune(tune_file(tmp_path, trials=2), two) == EXIT_OK
    first = [(t.number, t.params) for t in trials(two)]
    assert tune(tune_file(tmp_path, trials=4), two) == EXIT_OK  # more trials: the same study, resumed
    resumed = [(t.number, t.params) for t in trials(two)]
    assert resumed[:2] == first and [n for n, _ in resumed] == [0, 1, 2, 3]
    assert len({json.dumps(p, sort_keys=True) for _, p in resumed}) == 4  # no trial asked twice
    straight = tmp_path / "straight"
    assert tune(tune_file(tmp_path, "other.yaml", trials=4), straight) == EXIT_OK
    assert [(t.number, t.params) for t in trials(straight)] == resumed  # seeded per trial: resume-invariant
    seeded = tmp_path / "seeded"
    assert tune(tune_file(tmp_path, "seeded.yaml", trials=2, seed=7), seeded) == EXIT_OK
    assert [t.params for t in trials(seeded)] != [p for _, p in first]  # another seed, other options


def test_a_trial_left_running_by_a_kill_is_marked_failed_and_asked_again(tmp_path: Path) -> None:
    out = tmp_path / "out"
    path = tune_file(tmp_path, trials=2, prune=False)  # the retried trial runs whole, whatever it scores
    assert tune(path, out) == EXIT_OK
    study = optuna.load_study(study_name=STUDY_NAME, storage=f"sqlite:///{out / STUDY_FILE}",
                              sampler=optuna.samplers.RandomSampler(seed=0))
    killed = study.ask({"controller.q_bandwidth": optuna.distributions.FloatDistribution(20.0, 400.0, log=True),
                        "controller.estimate_limit": optuna.distributions.CategoricalDistribution([0.5, 1.0, None])})
    left = dict(killed.params)  # trial 2 RUNNING, as a kill mid-trial leaves it
    assert tune(tune_file(tmp_path, trials=3, prune=False), out) == EXIT_OK
    after = trials(out)
    assert after[2].state.name == "FAIL" and after[2].params == left
    assert after[3].state.name == "COMPLETE" and after[3].params == left and after[3].user_attrs["retry_of"] == 2
    assert sum(t.state.name == "COMPLETE" for t in after) == 3


def test_a_trial_violating_a_constraint_is_pruned_at_its_first_condition(tmp_path: Path) -> None:
    out = tmp_path / "out"
    path = tune_file(tmp_path, constraints={"below": {"max_abs_torque": 1e-9}})
    assert tune(path, out) == EXIT_OK
    done = trials(out)
    assert all(t.state.name == "PRUNED" and t.user_attrs["conditions_run"] == 1 for t in done)
    assert not (out / "best.yaml").exists() and "no best.yaml" in (out / "index.md").read_text()


def test_two_workers_share_one_study(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert tune(tune_file(tmp_path, trials=4), out, "--workers", "2") == EXIT_OK
    done = trials(out)
    # trials count as COMPLETE or PRUNED (study.counted): which of the two a trial ends depends on
    # what the other worker finished first (the median pruner), so only their sum is fixed
    assert sum(t.state.name in ("COMPLETE", "PRUNED") for t in done) >= 4 and len({t.number for t in done}) == len(done)
    assert not any(t.state.name == "FAIL" for t in done)


def test_another_tune_into_the_folder_is_refused_unless_forced(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert tune(tune_file(tmp_path, trials=1), out) == EXIT_OK
    other = tune_file(tmp_path, "other.yaml", trials=1, objective={"metric": "rms_error.x"})
    capsys.readouterr()
    assert tune(other, out) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "another tune's study" in err and err.count("\n") == 1
    assert tune(other, out, "--force") == EXIT_OK and len(trials(out)) == 1


@pytest.mark.parametrize("over, key", [
    ({"serch": {}}, "serch: unknown key"),
    ({"objective": {"metric": "rms_eror.theta"}}, "objective.metric: expected a figure of summary.json"),
    ({"search": {"plant.friction": {"float": [0.5, 1.0]}}}, "search.plant.friction: expected a controller option"),
    ({"search": {"controller.q_bandwidth": {"log": [0.0, 10.0]}}}, "log: expected 0 < low"),
    ({"search": {"controller.q_bandwidth": {"float": [5.0, 1.0]}}}, "expected low < high"),
    ({"search": {"controller.q_bandwidth": {"float": [1.0, 5.0], "log": [1.0, 5.0]}}}, "expected exactly one of"),
    ({"search": {"controller.q_bandwith": {"float": [1.0, 5.0]}}}, "search.controller.q_bandwith: 1.0 makes the first"),
    ({"search": {"controller.gain.lqr.Q[1]": {"log": [1.0, 5.0]}}}, "expected controller.gain.lqr.Q to hold a list"),
    ({"test_draws": {"n": 2, "seed": 0}}, "test_draws.seed: expected a seed other than random.seed"),
    ({"constraints": {"below": {"max_traction_ratio_after_50ms": "plant.friction"}}}, "expected --plant mujoco"),
    ({"trials": 0}, "trials: Input should be greater than or equal to 1"),
])
def test_a_bad_tune_file_is_one_line_naming_the_key_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], over: dict, key: str) -> None:
    out = tmp_path / "out"
    assert tune(tune_file(tmp_path, **over), out) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_a_list_entry_is_searched_inside_the_list_the_base_or_set_gives(tmp_path: Path) -> None:
    out = tmp_path / "out"
    weights = {"lqr": {"Q": [1.0, 10.0, 1.0, 1.0, 1.0, 1.0], "R": [1.0, 1.0]}}
    path = tune_file(tmp_path, trials=2, set={"controller.gain": weights},
                     search={"controller.gain.lqr.Q[1]": {"log": [1.0, 100.0]}})
    assert tune(path, out) == EXIT_OK
    best = yaml.safe_load((out / "best.yaml").read_text())["controller"]
    q = best["gain"]["lqr"]["Q"]
    assert q[:1] + q[2:] == [1.0] * 5 and 1.0 <= q[1] <= 100.0 and q[1] != 10.0


def test_every_metric_a_tune_may_name_is_a_figure_of_summary_json() -> None:
    from twir_mj.output.metrics import summarize
    from twir_mj.sim.loop import simulate

    summary = summarize(simulate(parse_scenario(BASE, "base"), "analytic"))
    for name in METRICS:
        head, _, tail = name.partition(".")
        assert head in summary and (not tail or tail in summary[head]), name
    assert value_at(summary, "rms_error.theta") == summary["rms_error"]["theta"]
