"""Robustness sweeps: one base scenario, axes over any scenario key, many runs, resumable results.

Every run is the base scenario (with the command line's `--set` overrides) with its controller
kind, then the sweep's `set`, then its values applied, and every run is validated like a file
before any runs: a key or value that makes every run holding it invalid is bad input (one line,
nothing written); a value invalid only in some combinations is that run's result, recorded as
failed. Each finished run appends one JSON line to DIR/results.jsonl at once; rerunning the same
sweep into DIR skips the ids already there, so a killed sweep loses only the runs in flight. DIR
holds the sweep's fingerprint (DIR/sweep.json): another sweep into it is refused unless `force`,
which removes the files it wrote first. What a sweep may expand to is bounded, and so is what is
read back.

The modules, in the order a sweep uses them:

- `spec`: the sweep file's schema (`SweepSpec`), its bounds (MAX_*), `load_sweep`;
- `expansion`: its runs (`Run`, `expand`), each run's scenario, the digests that tell runs apart;
- `validate`: `validate_runs`, every run validated up front (bounds, plant conditions, same runs);
- `results`: DIR/results.jsonl read back, bounded (`read_results`);
- `folder`: DIR's fingerprint (sweep.json), whether DIR may take the sweep, its other files;
- `run`: `run_sweep`, the whole sweep into DIR;
- `executors`: where the runs execute (this process, a local pool, Ray);
- `report`: the summary and the maps.

The package's face holds the public names of the old `twir_mj.sweep` (each from its module here).
"""

from twir_mj._moved import package_face

__all__ = ["SweepSpec", "Run", "load_sweep", "expand", "validate_runs", "run_sweep", "read_results", "execute",
           "parse_overrides", "run_kinds", "first_valid_scenarios", "record_files", "RESULTS_FILE", "FINGERPRINT_FILE",
           "SWEEP_COPY"]
_SPEC = "twir_mj.studies.sweep.spec"
_EXPANSION = "twir_mj.studies.sweep.expansion"
_FOLDER = "twir_mj.studies.sweep.folder"
_FACE = {
    **dict.fromkeys(["SweepSpec", "RandomSpec", "Value", "FiniteValue", "load_sweep", "parse_overrides", "count_runs",
                     "MAX_RUNS", "MAX_AXIS_CHARS", "MAX_VALUES_CHARS", "MAX_SCENARIO_CHARS", "LINE_OVERHEAD",
                     "MAX_RESULTS_BYTES"], _SPEC),
    **dict.fromkeys(["Run", "context_digest", "expand", "scenario_data", "draws_random_numbers", "simulation_digest",
                     "first_valid_scenario", "first_valid_scenarios", "run_kinds"], _EXPANSION),
    **dict.fromkeys(["validate_runs", "VALIDATION_CACHE_SIZE"], "twir_mj.studies.sweep.validate"),
    **dict.fromkeys(["read_results", "RESULTS_FILE", "MAX_LINE_BYTES"], "twir_mj.studies.sweep.results"),
    **dict.fromkeys(["fingerprint", "check_folder", "record_files", "map_name", "FINGERPRINT_FILE", "SUMMARY_FILE",
                     "SWEEP_COPY", "MAX_FINGERPRINT_BYTES"], _FOLDER),
    "run_sweep": "twir_mj.studies.sweep.run",
    "execute": "twir_mj.studies.sweep.executors",
}
"""Each public name of the old `twir_mj.sweep` → the module that holds it now."""
__getattr__, __dir__ = package_face(__name__, _FACE, forward=None)
