"""How well the tests catch a wrong simulator: mutation scores (mutmut) and planted bugs.

Both modes work on a scratch copy of the working tree (tracked and untracked, not ignored,
files; renders/ left out) in a temporary folder, never on the tree itself, so they can run while
others edit it. Run them niced: they keep both cores busy.

    nice -n 19 .venv/bin/python benchmarks/mutation_score.py mutmut --module output.metrics [--timeout-min 15]
    nice -n 19 .venv/bin/python benchmarks/mutation_score.py planted [--only P1,R2]

`mutmut`: for each module asked for, writes a [tool.mutmut] section (the one in docs/testing.md,
narrowed to that module and the tests that exercise it, MODULE_TESTS) into the copy's
pyproject.toml, runs `mutmut run` (mutmut 3.8.1) there and prints, per module, the counts of
killed / survived / no tests / timeout mutants and the score killed / (checked mutants), then the
surviving mutants' names (`mutmut show NAME` in the copy, kept with --keep, prints the diff).

`planted`: applies each planted bug of PLANTED (a hand-written edit of the library, one bug of a
class the tests must catch), runs the tests named for it, and prints "caught" when every one of
them fails, "k/n fail" when only some do, "MISSED" when none does, and "n/a" when the edit no
longer applies (the code changed); the unmodified copy is checked first (those tests must pass).
The table in docs/testing.md is this one.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from planted_bugs import PLANTED  # benchmarks/planted_bugs.py, beside this script

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable

# The modules mutation testing covers (dotted names under twir_mj, as in docs/architecture.md's
# wings), and the test files that exercise each (fast ones only: every surviving mutant reruns the
# tests that reach its function). The order is pyproject.toml's only_mutate order.
MODULE_TESTS: dict[str, list[str]] = {
    "model.equations": ["tests/test_model.py", "tests/test_control.py"],
    "controllers.paper": ["tests/test_control_units.py", "tests/test_control.py"],
    "controllers.baselines": ["tests/test_baselines_units.py", "tests/test_baselines.py"],
    "plants": ["tests/test_plant_units.py", "tests/test_plants.py"],
    "plants.analytic": ["tests/test_plant_units.py", "tests/test_plants.py", "tests/test_timing.py"],
    "plants.mujoco_plant": ["tests/test_mujoco_plant_units.py", "tests/test_plants.py"],
    "plants.sensing": ["tests/test_sensing.py", "tests/test_mujoco_model.py"],
    "signals.references": ["tests/test_references.py"],
    "signals.disturbances": ["tests/test_disturbances.py", "tests/test_timing.py"],
    "sim.loop": ["tests/test_sim_units.py", "tests/test_timing.py", "tests/test_plants.py"],
    "sim.environment": ["tests/test_timing.py"],
    "sim.conditions": ["tests/test_timing.py"],
    "output.metrics": ["tests/test_metrics.py"],
}

# The old flat module names (before the wings, twir_mj/_moved.py), still accepted by --module.
ALIASES: dict[str, str] = {
    "model": "model.equations",
    "control": "controllers.paper",
    "baselines": "controllers.baselines",
    "analytic_plant": "plants.analytic",
    "mujoco_plant": "plants.mujoco_plant",
    "sensing": "plants.sensing",
    "references": "signals.references",
    "disturbances": "signals.disturbances",
    "sim": "sim.loop",
    "env": "sim.environment",
    "conditions": "sim.conditions",
    "metrics": "output.metrics",
}


def module_path(module: str) -> str:
    """The source file of `module` (a dotted name under twir_mj): a package's __init__.py."""
    rel = "twir_mj/" + module.replace(".", "/")
    return rel + "/__init__.py" if (ROOT / rel).is_dir() else rel + ".py"


def mutant_module(name: str) -> str:
    """The module (dotted, under twir_mj) of a mutant named `twir_mj.<module>.<function>__mutmut_N`."""
    return name.replace(".__init__.", ".").removeprefix("twir_mj.").rsplit(".", 1)[0]


def mutmut_section(modules: list[str]) -> str:
    """The [tool.mutmut] text for `modules` (all of MODULE_TESTS: the one for pyproject.toml)."""
    files = ", ".join(f'"{module_path(m)}"' for m in modules)
    tests = sorted({t for m in modules for t in MODULE_TESTS[m]})
    return (
        "[tool.mutmut]\n"
        'source_paths = ["twir_mj"]\n'
        f"only_mutate = [{files}]\n"
        # mutmut copies files, not the links twir_mj/models, twir_mj/scenarios (package data)
        'also_copy = ["models", "scenarios", "twir_mj/models", "twir_mj/scenarios"]\n'
        'pytest_add_cli_args = ["-p", "no:xdist", "-p", "no:cacheprovider", "-q"]\n'
        f"pytest_add_cli_args_test_selection = [{', '.join(repr(t).replace(chr(39), chr(34)) for t in tests)}]\n"
        "timeout_multiplier = 5.0\n"
    )


def scratch_copy(dest: Path) -> Path:
    """Copy the working tree's tracked and untracked-not-ignored files (not renders/) to dest."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout.split(b"\0")
    for raw in files:
        rel = raw.decode()
        if not rel or rel.startswith("renders/"):
            continue
        src = ROOT / rel
        if not src.exists() and not src.is_symlink():
            continue  # deleted in the tree, not yet in git
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            target.symlink_to(src.readlink())
        elif src.is_file():
            shutil.copy2(src, target)
    return dest


def with_section(pyproject: str, section: str) -> str:
    """pyproject text with its [tool.mutmut] section (if any) replaced by `section`."""
    text = re.sub(r"(?ms)^\[tool\.mutmut\]\n.*?(?=^\[|\Z)", "", pyproject)
    return text.rstrip("\n") + "\n\n" + section


# mutmut ------------------------------------------------------------------------------------------
STATUS = re.compile(r"^\s+(twir_mj\.\S+): (.+)$")


def run_mutmut(module: str, timeout_min: float, children: int, keep: bool) -> dict:
    work = Path(tempfile.mkdtemp(prefix=f"twir-mutmut-{module}-"))
    scratch_copy(work)
    pyproject = work / "pyproject.toml"
    pyproject.write_text(with_section(pyproject.read_text(), mutmut_section([module])))
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            [PYTHON, "-m", "mutmut", "run", "--max-children", str(children)],
            cwd=work,
            capture_output=True,
            text=True,
            timeout=timeout_min * 60,
        )
        finished = proc.returncode == 0
        tail = (proc.stdout + proc.stderr)[-2000:]
    except subprocess.TimeoutExpired as exc:
        finished = False
        tail = f"(stopped after {timeout_min} min)\n" + str(exc.stdout or "")[-1000:]
    elapsed = time.perf_counter() - start
    results = subprocess.run(
        [PYTHON, "-m", "mutmut", "results", "--all", "true"], cwd=work, capture_output=True, text=True
    )
    counts: dict[str, int] = {}
    survivors = []
    for line in results.stdout.splitlines():
        m = STATUS.match(line)
        if not m or mutant_module(m[1]) != module:
            continue
        counts[m[2]] = counts.get(m[2], 0) + 1
        if m[2] == "survived":
            survivors.append(m[1])
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    killed = counts.get("killed", 0) + counts.get("timeout", 0) + counts.get("caught by type check", 0)
    checked = sum(v for k, v in counts.items() if k not in ("not checked", "skipped"))
    return {
        "module": module,
        "counts": counts,
        "score": killed / checked if checked else float("nan"),
        "survivors": survivors,
        "finished": finished,
        "seconds": elapsed,
        "tail": tail,
        "dir": str(work) if keep else None,
    }


def pytest_failures(work: Path, tests: tuple[str, ...], timeout: float = 900) -> tuple[int, list[str]]:
    """pytest's exit code on `tests` in `work`, and the node ids that failed."""
    proc = subprocess.run(
        [PYTHON, "-m", "pytest", "-n", "0", "-q", "-rf", "-p", "no:cacheprovider", *tests],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    failed = [line.split()[1] for line in proc.stdout.splitlines() if line.startswith("FAILED ")]
    return proc.returncode, failed


def run_planted(only: set[str] | None) -> int:
    bugs = [b for b in PLANTED if only is None or b.key in only]
    work = scratch_copy(Path(tempfile.mkdtemp(prefix="twir-planted-")))
    try:
        all_tests = tuple(sorted({t for b in bugs for t in b.tests}))
        if pytest_failures(work, all_tests)[0] != 0:
            print("the named tests fail on the unmodified tree: fix that first", file=sys.stderr)
            return 1
        missed = 0
        print(f"{'bug':5} {'result':9} planted edit")
        for bug in bugs:
            saved = {}
            ok = True
            for rel, old, new in bug.edits:
                path = work / rel
                text = saved.get(rel) or path.read_text()
                saved.setdefault(rel, text)
                current = path.read_text()
                if current.count(old) != 1:
                    ok = False
                    break
                path.write_text(current.replace(old, new))
            if not ok:
                result = "n/a"  # the code changed: the edit no longer applies (update PLANTED)
                missed += 1
            else:
                rc, failed = pytest_failures(work, bug.tests)
                hit = sum(any(f == t or f.startswith(t + "[") for f in failed) for t in bug.tests)
                if rc == 0 or hit == 0:
                    result = "MISSED"
                elif hit < len(bug.tests):
                    result = f"{hit}/{len(bug.tests)} fail"
                else:
                    result = "caught" if rc == 1 else f"rc={rc}"
                missed += result != "caught"
            for rel, text in saved.items():
                (work / rel).write_text(text)
            print(f"{bug.key:5} {result:9} {bug.what}", flush=True)
        return 1 if missed else 0
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="mode", required=True)
    mm = sub.add_parser("mutmut", help="mutation score per module")
    mm.add_argument(
        "--module",
        action="append",
        choices=sorted(MODULE_TESTS) + sorted(ALIASES),
        metavar="MODULE",
        help="dotted name under twir_mj (sim.loop, output.metrics, …; the old flat names sim, metrics, … "
        "also work); repeatable; default: all",
    )
    mm.add_argument("--timeout-min", type=float, default=15.0, help="per module [min]")
    mm.add_argument("--children", type=int, default=2, help="mutmut --max-children")
    mm.add_argument("--keep", action="store_true", help="keep the scratch copy (to run `mutmut show` there)")
    pl = sub.add_parser("planted", help="planted bugs → which tests catch them")
    pl.add_argument("--only", help="comma-separated keys (P1,R2,…)")
    sub.add_parser("config", help="print the [tool.mutmut] section for pyproject.toml")
    args = ap.parse_args()
    if args.mode == "config":
        print(mutmut_section(list(MODULE_TESTS)), end="")
        return 0
    if args.mode == "planted":
        return run_planted(set(args.only.split(",")) if args.only else None)
    print(f"{'module':22} {'killed':>6} {'survived':>8} {'no tests':>8} {'timeout':>7} {'score':>6}  time")
    for module in [ALIASES.get(m, m) for m in args.module or list(MODULE_TESTS)]:
        r = run_mutmut(module, args.timeout_min, args.children, args.keep)
        c = r["counts"]
        flag = "" if r["finished"] else "  (unfinished)"
        print(
            f"{module:22} {c.get('killed', 0):6d} {c.get('survived', 0):8d} {c.get('no tests', 0):8d} "
            f"{c.get('timeout', 0):7d} {r['score']:6.1%}  {r['seconds'] / 60:.1f} min{flag}",
            flush=True,
        )
        for name in r["survivors"]:
            print(f"    survived: {name}")
        if not r["finished"]:
            print("    " + r["tail"].replace("\n", "\n    "))
        if r["dir"]:
            print(f"    scratch copy: {r['dir']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
