"""What an output folder needs to describe itself: `provenance.json` (versions, machine, command,
start time, git commit) and `scenario.yaml` (the resolved scenario, loadable again as the same
`Scenario`), so a result can be rerun and cited from its folder alone.

    data = provenance.collect()               # at the start of a command
    ...                                       # the work
    provenance.write(folder, data)            # → folder/provenance.json
    provenance.write_scenario(folder, scenario)  # → folder/scenario.yaml

Nothing here imports MuJoCo (versions come from the installed distributions' metadata), and
nothing fails for want of git: the commit is null outside a checkout, without git, or when git
takes longer than GIT_TIMEOUT.
"""

from __future__ import annotations

import math
import os
import platform
import subprocess
import sys
from collections.abc import Mapping, Sequence
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from twir_mj.output.files import write_atomic, write_json
from twir_mj.scenario.yaml_input import YAML12_FLOAT

if TYPE_CHECKING:
    from twir_mj.scenario.schema import Scenario

__all__ = [
    "collect", "write", "scenario_yaml", "write_scenario", "PROVENANCE_JSON", "SCENARIO_YAML",
    "DISTRIBUTIONS", "GIT_TIMEOUT",
]

PROVENANCE_JSON = "provenance.json"
SCENARIO_YAML = "scenario.yaml"
DISTRIBUTIONS = {
    "twir_mj": "twir_mj",
    "mujoco": "mujoco",
    "numpy": "numpy",
    "scipy": "scipy",
    "python-control": "control",
    "pydantic": "pydantic",
}
"""The versions recorded: name in provenance.json → distribution name for importlib.metadata."""
GIT_TIMEOUT = 5.0
"""Longest wait for one git command [s]; past it the commit is recorded as null."""
PACKAGE_ROOT = Path(__file__).resolve().parents[2]
"""The folder holding the twir_mj package: a checkout's root when run from one."""


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def cpu_model() -> str | None:
    """The CPU's model name: /proc/cpuinfo's on Linux, platform.processor() elsewhere (None if unknown)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key.strip() in ("model name", "Model", "cpu model") and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or None


def _git(*args: str) -> str | None:
    """git's stdout (stripped) for `args` in PACKAGE_ROOT, or None (no git, an error, a timeout)."""
    env = dict(os.environ, GIT_OPTIONAL_LOCKS="0", LC_ALL="C")  # a status refresh takes no index.lock
    try:
        done = subprocess.run(
            ["git", "-C", str(PACKAGE_ROOT), *args], capture_output=True, text=True, timeout=GIT_TIMEOUT,
            env=env, stdin=subprocess.DEVNULL, check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_state() -> dict[str, Any] | None:
    """{"commit": sha, "dirty": bool} of the checkout the package runs from; None when it runs from
    no checkout of its own (an installed wheel, even inside someone else's repository) or git fails.
    `dirty`: tracked files differ from the commit (untracked files do not count)."""
    top = _git("rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != PACKAGE_ROOT:
        return None
    commit = _git("rev-parse", "HEAD")
    if commit is None:
        return None
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


_COMMAND: list[list[str]] = []


def set_command(argv: Sequence[str] | None) -> None:
    """The command line `collect()` records by default while a command runs (`cli.main(argv)`
    called from Python passes its own argv: sys.argv is then the caller's); None: sys.argv again."""
    _COMMAND[:] = [] if argv is None else [[str(a) for a in argv]]


def collect(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Provenance of the command now starting: its command line (`argv`, sys.argv by default), the
    working directory, the start time (UTC, ISO 8601), the versions of twir_mj, MuJoCo, numpy,
    scipy, python-control, pydantic and Python, the platform, the CPU and its cores, and the git
    commit of the package's checkout (None outside one). Plain JSON-ready data."""
    return {
        "command": [str(a) for a in (argv if argv is not None else _COMMAND[0] if _COMMAND else sys.argv)],
        "cwd": os.getcwd(),
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": {name: _version(dist) for name, dist in DISTRIBUTIONS.items()}
        | {"python": platform.python_version()},
        "platform": {
            "system": platform.system(),
            "release": platform.release(),
            "machine": platform.machine(),
            "platform": platform.platform(),
            "python_implementation": platform.python_implementation(),
        },
        "cpu": {"model": cpu_model(), "cores": os.cpu_count()},
        "git": git_state(),
    }


def write(folder: Path, data: Mapping[str, Any]) -> Path:
    """Write `data` (from `collect`) as folder/provenance.json, atomically; return its path."""
    path = Path(folder) / PROVENANCE_JSON
    write_json(path, dict(data))
    return path


class _Dumper(yaml.SafeDumper):
    """PyYAML's safe dumper that also quotes strings the scenario reader would take for a number
    (it reads YAML 1.2 floats such as `1e-3`: twir_mj.scenario.yaml_input.YAML12_FLOAT)."""

    def ignore_aliases(self, data: Any) -> bool:
        return True  # a shared tuple is written out again, never as an anchor and alias


_Dumper.add_implicit_resolver("tag:yaml.org,2002:float", YAML12_FLOAT, list("-+0123456789."))


def _plain(value: Any) -> Any:
    """`value` as YAML-ready data: tuples as lists; non-finite floats (only ever a default, such as
    a step's t_off = ∞: a file cannot give one) left out of their mapping."""
    if isinstance(value, Mapping):
        return {
            str(k): _plain(v) for k, v in value.items() if not (isinstance(v, float) and not math.isfinite(v))
        }
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def scenario_yaml(data: Scenario | Mapping[str, Any]) -> str:
    """The resolved scenario as YAML text: every key, defaults included (so a later change of a
    default does not change the rerun), in the schema's order. `data` is a Scenario or its
    `model_dump()`. Loading the text (`scenario.load_scenario`) gives an equal Scenario."""
    if not isinstance(data, Mapping):
        data = data.model_dump(mode="python", round_trip=True)
    return yaml.dump(_plain(data), Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100,
                     default_flow_style=None)


def write_scenario(folder: Path, scenario: Scenario | Mapping[str, Any]) -> Path:
    """Write the resolved scenario as folder/scenario.yaml, atomically; return its path."""
    path = Path(folder) / SCENARIO_YAML
    text = "# The resolved scenario (every key, defaults included), as twir_mj ran it: a scenario file again.\n"
    text += scenario_yaml(scenario)
    write_atomic(path, lambda fh: fh.write(text.encode("utf-8")), ".yaml")
    return path
