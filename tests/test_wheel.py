"""The built wheel is a complete package: installed (not editable) into a fresh virtual
environment, it runs a shipped scenario by its short name from outside the checkout, finding the
robot model, the shipped robots and the scenarios as package data."""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _run(cmd: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
    return done


def test_wheel_installs_in_a_fresh_venv_and_runs_a_shipped_scenario_by_name(tmp_path: Path) -> None:
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(ROOT)], tmp_path)
    (wheel,) = (tmp_path / "dist").glob("twir_mj-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"twir_mj/models/twir.xml", "twir_mj/models/scene.xml", "twir_mj/scenarios/paper_case3.yaml",
            "twir_mj/robots/boxbot.yaml", "twir_mj/robots/boxbot.xml", "twir_mj/robots/boxbot_scene.xml",
            "twir_mj/scenarios/robots/boxbot_setpoint.yaml"} <= names

    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    purelib = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path).stdout.strip())
    # The dependencies come from this interpreter's site-packages (read as a plain path: its .pth
    # files, the editable install's finder among them, are not processed there).
    (purelib / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)], tmp_path)

    outside = tmp_path / "elsewhere"
    outside.mkdir()
    where = _run([str(py), "-c", "import twir_mj.resources as r; print(r.models_dir())"], outside).stdout.strip()
    assert Path(where).is_relative_to(purelib), where  # the installed copy, not the checkout
    _run([str(env_dir / "bin" / "twir"), "run", "paper_case1", "--out", "run"], outside)
    summary = json.loads((outside / "run" / "summary.json").read_text())
    assert summary["scenario"] == "paper_case1" and summary["status"] == "completed"
    assert (outside / "run" / "log.npz").is_file()
    # a shipped MJCF robot (its robot file, the MJCF it names and the scene file that includes)
    # found as package data, imported and run by name
    _run([str(env_dir / "bin" / "twir"), "run", "robots/boxbot_setpoint", "--duration", "0.5", "--out", "box"], outside)
    summary = json.loads((outside / "box" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["robot"]["kind"] == "mjcf"
    assert Path(summary["robot"]["mjcf"]).is_relative_to(purelib)
