"""Tuning a controller over a scenario distribution: `twir tune TUNE.yaml --out DIR`.

A tune file is a sweep file (base, set, grid, random: the conditions) with the controller's
options to search, an objective (a figure of summary.json, its mean or worst case over the
conditions), constraints, and held-out draws. Optuna's TPE (seeded) asks for options; each trial
runs the training conditions one after another (a hopeless trial is pruned); the study lives in
DIR/study.db (SQLite), so a killed tune resumes without repeating a finished trial and several
workers share it. At the end the defaults and the best options are scored on the training and
the held-out conditions, and DIR/best.yaml, DIR/index.md and DIR/index.html are written.

The modules, in the order a tune uses them:

- `spec`: the tune file's schema (`TuneSpec`), `load_tune`;
- `objective`: the conditions, a trial's options applied, one condition run and scored, `check_tune`;
- `study`: the Optuna study (storage, fingerprint, recovery after a kill, seeded TPE, the trial loop);
- `run`: `run_tune`, the whole tune into DIR;
- `report`: best.yaml, evaluation.json, history and importance figures, index.md, index.html.
"""

from twir_mj.studies.tune.run import TuneResult, run_tune
from twir_mj.studies.tune.spec import TuneSpec, load_tune

__all__ = ["TuneSpec", "TuneResult", "load_tune", "run_tune"]
