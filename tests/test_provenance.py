"""twir_mj.output.provenance: provenance.json's keys and types, git and MuJoCo handled without failing,
and scenario.yaml loading back as the same Scenario for every shipped scenario."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import pytest

from twir_mj.output import provenance
from twir_mj.scenario.schema import load_scenario, parse_scenario, with_changes

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted((ROOT / "scenarios" / "realistic").glob("*.yaml"))
HOSTILE = "</pre><script>alert('x')</script> & \"q\" 1e5 yes: no #c\nsecond line\t— ψ̇"


def test_collect_keys_and_types() -> None:
    before = datetime.now(timezone.utc).replace(microsecond=0)
    data = provenance.collect(["twir", "run", "paper_case1", "--out", "r"])
    after = datetime.now(timezone.utc)
    assert set(data) == {"command", "cwd", "started_utc", "versions", "platform", "cpu", "git"}
    assert data["command"] == ["twir", "run", "paper_case1", "--out", "r"]
    started = datetime.fromisoformat(data["started_utc"])
    assert started.utcoffset().total_seconds() == 0 and before <= started <= after
    versions = data["versions"]
    assert set(versions) == {"twir_mj", "mujoco", "numpy", "scipy", "python-control", "pydantic", "python"}
    import numpy, pydantic, scipy  # (python-control's import takes seconds: its version is checked by form)

    assert versions["numpy"] == numpy.__version__ and versions["scipy"] == scipy.__version__
    assert versions["pydantic"] == pydantic.VERSION and re.fullmatch(r"\d+\.\d+\.\d+.*", versions["python-control"])
    assert versions["python"] == ".".join(map(str, sys.version_info[:3]))
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", versions["mujoco"]) and versions["twir_mj"]
    assert isinstance(data["cpu"]["cores"], int) and data["cpu"]["cores"] >= 1
    assert data["cpu"]["model"] is None or (isinstance(data["cpu"]["model"], str) and data["cpu"]["model"])
    assert all(isinstance(v, str) for v in data["platform"].values())
    json.dumps(data)  # plain JSON-ready data


def test_command_defaults_to_sys_argv(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "argv", ["twir", "validate", "--out", "v"])
    assert provenance.collect()["command"] == ["twir", "validate", "--out", "v"]


def test_git_commit_of_this_checkout() -> None:
    if not (ROOT / ".git").exists():
        pytest.skip("not run from a git checkout")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
    state = provenance.git_state()
    assert state is not None and state["commit"] == head.stdout.strip()
    assert isinstance(state["dirty"], bool)


def test_git_missing_or_foreign_gives_null(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on PATH
    assert provenance.git_state() is None
    assert provenance.collect([])["git"] is None
    monkeypatch.undo()
    # an installed package inside somebody else's repository: that repository's commit is not ours
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    monkeypatch.setattr(provenance, "PACKAGE_ROOT", (tmp_path / "venv" / "site-packages").resolve())
    (tmp_path / "venv" / "site-packages").mkdir(parents=True)
    assert provenance.git_state() is None


def test_git_timeout_gives_null(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fake = tmp_path / "git"
    fake.write_text("#!/bin/sh\nsleep 5\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(provenance, "GIT_TIMEOUT", 0.2)
    assert provenance.git_state() is None


def test_collect_imports_no_mujoco() -> None:
    code = (
        "import sys; from twir_mj.output import provenance; d = provenance.collect();"
        "assert d['versions']['mujoco']; print('mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"


def test_write_provenance_json(tmp_path: Path) -> None:
    data = provenance.collect(["twir", "x"])
    path = provenance.write(tmp_path / "out", data)
    assert path == tmp_path / "out" / "provenance.json"
    assert json.loads(path.read_text(encoding="utf-8")) == data
    assert [p.name for p in path.parent.iterdir()] == ["provenance.json"]  # no temporary file left


@pytest.mark.parametrize("path", SHIPPED, ids=[p.relative_to(ROOT / "scenarios").as_posix() for p in SHIPPED])
def test_scenario_yaml_round_trip(path: Path, tmp_path: Path) -> None:
    original = load_scenario(path)
    written = provenance.write_scenario(tmp_path, original)
    assert written == tmp_path / "scenario.yaml"
    assert load_scenario(written) == original
    # the same from the model's dump (what a command holding the validated data passes)
    (tmp_path / "from_dump.yaml").write_text(provenance.scenario_yaml(original.model_dump()), encoding="utf-8")
    again = load_scenario(tmp_path / "from_dump.yaml")
    assert again == original and again.name == original.name


def test_round_trip_detects_a_difference(tmp_path: Path) -> None:
    """The equality the round trip relies on does see a changed value."""
    original = load_scenario(ROOT / "scenarios" / "paper_case3.yaml")
    changed = with_changes(original, seed=original.seed + 1)
    provenance.write_scenario(tmp_path, changed)
    assert load_scenario(tmp_path / "scenario.yaml") != original


def test_scenario_yaml_is_resolved_and_quotes_hostile_strings(tmp_path: Path) -> None:
    """Defaults are written out; strings the reader would take for numbers or booleans stay strings;
    a step's default t_off (∞, which no file may give) is left out and comes back as the default."""
    scenario = parse_scenario({
        "name": "1e5",
        "description": HOSTILE,
        "duration": 1.0,
        "reference": {"kind": "setpoint"},
        "controller": {"kind": "lqr"},
        "disturbances": [{"kind": "step", "value": [0.1, -0.1]}],
    })
    text = provenance.scenario_yaml(scenario)
    assert "control_period: 0.001" in text and "friction: 20.0" in text  # defaults, resolved
    assert "inf" not in text
    provenance.write_scenario(tmp_path, scenario)
    back = load_scenario(tmp_path / "scenario.yaml")
    assert back == scenario and back.name == "1e5" and back.description == HOSTILE
