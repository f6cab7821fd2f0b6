"""A sweep's run ids follow the contents of the user's files its runs read (a robot file, its
MJCF, a controller factory's .py), so a resume after an edit runs again instead of reusing the
results of the old file; a sweep that reads no user file keeps the ids it had."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from twir_mj.studies.sweep.expansion import context_digest, expand
from twir_mj.studies.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parent.parent


def _ids(sweep: Path) -> list[str]:
    spec, base, _ = load_sweep(sweep)
    return [run.id for run in expand(spec, context_digest(base, spec, "analytic"), str(sweep))]


def _write(folder: Path, robot_text: str, extra_grid: str = "") -> Path:
    (folder / "bot.yaml").write_text(robot_text)
    (folder / "base.yaml").write_text(
        "duration: 0.1\nrobot: bot.yaml\nreference: {kind: setpoint}\ncontroller: {kind: lqr}\n"
    )
    sweep = folder / "sweep.yaml"
    sweep.write_text(f"base: base.yaml\ngrid:\n  initial_state.theta: [0.0, 0.05]\n{extra_grid}")
    return sweep


def test_editing_the_robot_file_changes_every_run_id(tmp_path: Path) -> None:
    bot = "name: bot\nM: 1.0\nm: 0.05\nl: 0.1\nd: 0.2\nr: 0.04\nC: 0.01\n"
    sweep = _write(tmp_path, bot)
    before = _ids(sweep)
    assert before == _ids(sweep)  # stable while nothing changes
    (tmp_path / "bot.yaml").write_text(bot.replace("M: 1.0", "M: 1.2"))
    after = _ids(sweep)
    assert len(after) == len(before) == 2
    assert not set(before) & set(after)


def test_editing_a_controller_factory_file_changes_the_ids(tmp_path: Path) -> None:
    src = ROOT / "examples" / "controllers" / "pole_placement.py"
    shutil.copy(src, tmp_path / "mine.py")
    (tmp_path / "base.yaml").write_text(
        "duration: 0.1\nreference: {kind: setpoint}\ncontroller: {kind: python, factory: mine.py:make}\n"
    )
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text("base: base.yaml\ngrid:\n  initial_state.theta: [0.0, 0.05]\n")
    before = _ids(sweep)
    (tmp_path / "mine.py").write_text(src.read_text() + "\n# edited\n")
    assert not set(before) & set(_ids(sweep))


def test_a_sweep_reading_no_user_file_keeps_its_ids() -> None:
    """Its context digest is the one of the base, `set` and plant alone (as before files counted)."""
    sweep = ROOT / "scenarios" / "sweeps" / "case3_uncertainty.yaml"
    spec, base, _ = load_sweep(sweep)
    text = json.dumps({"base": base, "set": spec.set, "plant": "mujoco"}, sort_keys=True, default=str)
    assert context_digest(base, spec, "mujoco") == hashlib.sha256(text.encode()).hexdigest()[:16]


def test_paths_in_a_sweep_file_are_relative_to_its_folder(tmp_path: Path, monkeypatch) -> None:
    """A robot file named in the grid and a factory in `set:` are found from the sweep file's
    folder, whatever the working directory."""
    sweep_dir = tmp_path / "study"
    sweep_dir.mkdir()
    bot = "name: bot\nM: 1.0\nm: 0.05\nl: 0.1\nd: 0.2\nr: 0.04\nC: 0.01\n"
    (sweep_dir / "bot.yaml").write_text(bot)
    (sweep_dir / "tall.yaml").write_text(bot.replace("l: 0.1", "l: 0.15"))
    shutil.copy(ROOT / "examples" / "controllers" / "pole_placement.py", sweep_dir / "mine.py")
    (sweep_dir / "base.yaml").write_text("duration: 0.1\nreference: {kind: setpoint}\ncontroller: {kind: lqr}\n")
    sweep = sweep_dir / "sweep.yaml"
    sweep.write_text("base: base.yaml\nset:\n  controller: {kind: python, factory: mine.py:make}\n"
                     "grid:\n  robot: [bot.yaml, tall.yaml]\n")
    monkeypatch.chdir(tmp_path)  # not the sweep's folder
    spec, base, _ = load_sweep(sweep)
    assert list(spec.grid["robot"]) == [str(sweep_dir / "bot.yaml"), str(sweep_dir / "tall.yaml")]
    assert spec.set["controller"]["factory"] == f"{sweep_dir / 'mine.py'}:make"
