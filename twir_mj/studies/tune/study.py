"""The Optuna study in DIR/study.db: opening it (refusing another tune's), recovering what a kill
left, seeding the sampler, and the trial loop each worker runs.

- One study per folder, in SQLite (`sqlite:///DIR/study.db`): every trial is written as it is
  asked and told, so a kill loses only the trials in flight. The tune's fingerprint (the file's
  entries but `trials`, `test_draws` and `description`, the base scenario, the plant) is a user
  attribute of the study; a folder holding another tune's study is refused unless `force`.
- A trial still RUNNING when a tune starts was left by a kill (the folder's lock, DIR/tune.lock,
  keeps a second tune out while one runs): it is marked FAIL and its options enqueued, so they
  are asked again and the trial's number is not reused. Trials COMPLETE and PRUNED count toward
  `trials` and are never run again.
- TPE, seeded per trial: the sampler of the trial asked when the study holds n trials is seeded
  with (seed, n), so a study resumed after a kill asks what the uninterrupted one would have,
  and one run in a single worker is the same, trial for trial, every time.
- Pruning (`prune`): a trial is stopped at the first condition that violates the constraints
  (it can no longer be feasible) and, after `startup_trials`, when its running score is worse
  than the median of the completed trials' at the same condition (Optuna's MedianPruner).
"""

from __future__ import annotations

import hashlib
import json
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from twir_mj.errors import UsageError
from twir_mj.studies.tune.objective import Condition, evaluate, score, with_params
from twir_mj.studies.tune.spec import TuneSpec

__all__ = ["STUDY_FILE", "STUDY_NAME", "fingerprint", "open_study", "recover", "optimize", "suggest", "sampler",
           "best_trial", "finished"]

STUDY_FILE = "study.db"
STUDY_NAME = "twir_tune"
SQLITE_TIMEOUT_S = 120
"""How long a worker waits for another's write lock on study.db before giving up [s]."""


def _optuna() -> Any:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def fingerprint(spec: TuneSpec, base: Mapping[str, Any], plant: str) -> str:
    """What a study's trials depend on, as a digest: the tune file's entries but trials, test_draws
    and description (more trials or other held-out draws resume the same study), the base, the plant."""
    data = {"tune": spec.model_dump(mode="json", exclude={"trials", "test_draws", "description"}), "base": base,
            "plant": plant}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _storage(out: Path) -> Any:
    optuna = _optuna()
    url = f"sqlite:///{(out / STUDY_FILE).resolve()}"
    return optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": SQLITE_TIMEOUT_S}})


def open_study(out: Path, spec: TuneSpec, mine: str) -> Any:
    """The study of `out` (made when new) with its pruner; UsageError when it is another tune's."""
    optuna = _optuna()
    pruner = optuna.pruners.MedianPruner(n_startup_trials=spec.startup_trials) if spec.prune else optuna.pruners.NopPruner()
    study = optuna.create_study(storage=_storage(out), study_name=STUDY_NAME, direction=spec.objective.direction,
                                load_if_exists=True, pruner=pruner, sampler=sampler(spec, 0))
    theirs = study.user_attrs.get("fingerprint")
    if theirs is None:
        study.set_user_attr("fingerprint", mine)
    elif theirs != mine:
        raise UsageError(f"--out: {out}/{STUDY_FILE} holds another tune's study (the tune file's entries, its base "
                         "or the plant differ; only trials and test_draws may change on a resume); --force starts "
                         "it afresh")
    if study.direction.name.lower() != spec.objective.direction:  # pragma: no cover - the fingerprint holds it
        raise UsageError(f"--out: {out}/{STUDY_FILE} holds a study of the other direction")
    return study


def close(study: Any) -> None:
    """Let go of the study's database connections (before forking workers, and at the end)."""
    rdb = getattr(study._storage, "_backend", study._storage)  # Optuna wraps its RDBStorage in a cache
    rdb.engine.dispose()


def recover(study: Any) -> list[int]:
    """Mark each RUNNING trial (left by a kill) FAIL and enqueue its options again; their numbers."""
    optuna = _optuna()
    storage = study._storage
    study_id = storage.get_study_id_from_name(STUDY_NAME)
    left = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for t in left:
        trial_id = storage.get_trial_id_from_study_id_trial_number(study_id, t.number)
        storage.set_trial_state_values(trial_id, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})
    return [t.number for t in left]


def sampler(spec: TuneSpec, n: int) -> Any:
    """The TPE sampler for the trial asked when the study holds `n` trials, seeded with (seed, n)."""
    optuna = _optuna()
    seed = int(np.random.SeedSequence([spec.seed, n]).generate_state(1)[0])
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=spec.startup_trials, multivariate=True,
                                      constant_liar=True)


def suggest(trial: Any, spec: TuneSpec) -> dict[str, Any]:
    """The trial's value of every searched option."""
    params: dict[str, Any] = {}
    for key, r in spec.search.items():
        if r.choices is not None:
            params[key] = trial.suggest_categorical(key, list(r.choices))
        elif r.int_ is not None:
            params[key] = trial.suggest_int(key, *r.int_)
        else:
            params[key] = trial.suggest_float(key, *(r.log or r.float_), log=r.log is not None)  # type: ignore[misc]
    return params


def finished(study: Any) -> int:
    """Trials that count toward `trials`: COMPLETE and PRUNED."""
    states = _optuna().trial.TrialState
    return len(study.get_trials(deepcopy=False, states=(states.COMPLETE, states.PRUNED)))


def _compact(row: Mapping[str, Any]) -> dict[str, Any]:
    return {"status": row["status"], "value": row["value"], "violations": row["violations"][:3]}


def run_trial(study: Any, spec: TuneSpec, train: Sequence[Condition], lists: Mapping[str, list[Any]], plant: str,
              source: str) -> Any:
    """Ask one trial, run its conditions in order (pruning as the module docstring says), tell it."""
    optuna = _optuna()
    trial = study.ask()
    params = suggest(trial, spec)
    started = time.perf_counter()
    rows: list[dict[str, Any]] = []
    state = optuna.trial.TrialState.COMPLETE
    for k, c in enumerate(train):
        data = with_params(c.data, params, lists, source)
        rows.append(evaluate(data, f"{source} [trial {trial.number}, condition {k}]", plant, spec))
        if spec.prune and k < len(train) - 1:
            s = score(rows, spec)
            trial.report(s.value, k)
            if not s.feasible or trial.should_prune():
                state = optuna.trial.TrialState.PRUNED
                break
    s = score(rows, spec)
    trial.set_user_attr("feasible", s.feasible and len(rows) == len(train))
    trial.set_user_attr("violating", s.violating)
    trial.set_user_attr("conditions_run", len(rows))
    trial.set_user_attr("wall_s", time.perf_counter() - started)
    trial.set_user_attr("rows", [_compact(r) for r in rows])
    if state == optuna.trial.TrialState.PRUNED:
        return study.tell(trial, state=state)
    return study.tell(trial, s.value)


def optimize(study: Any, spec: TuneSpec, train: Sequence[Condition], lists: Mapping[str, list[Any]], plant: str,
             source: str, progress: Callable[[int], None] | None = None) -> None:
    """Ask and run trials until the study holds `spec.trials` COMPLETE or PRUNED ones (counting those
    other workers run now); `progress(finished)` after each of this worker's."""
    states = _optuna().trial.TrialState
    while True:
        trials = study.get_trials(deepcopy=False)
        counted = sum(t.state in (states.COMPLETE, states.PRUNED, states.RUNNING) for t in trials)
        if counted >= spec.trials:
            return
        study.sampler = sampler(spec, len(trials))
        run_trial(study, spec, train, lists, plant, source)
        if progress is not None:
            progress(finished(study))


def best_trial(study: Any, direction: str) -> Any | None:
    """The best COMPLETE trial, feasible ones first (then by value); None when none completed."""
    states = _optuna().trial.TrialState
    done = study.get_trials(deepcopy=False, states=(states.COMPLETE,))
    if not done:
        return None
    sign = 1.0 if direction == "minimize" else -1.0
    return min(done, key=lambda t: (not t.user_attrs.get("feasible", False), sign * float(t.value), t.number))
