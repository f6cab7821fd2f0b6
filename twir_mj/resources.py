"""The package's data: the robot model (models/*.xml) and the shipped scenarios (scenarios/*.yaml).

Both are package data (`importlib.resources`), so an installed wheel finds them wherever it is;
in a checkout, twir_mj/models and twir_mj/scenarios link to the top-level folders.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from twir_mj.errors import ScenarioError

__all__ = ["models_dir", "scenarios_dir", "shipped_scenarios", "resolve_scenario"]


def _data_dir(name: str) -> Path:
    path = Path(str(files("twir_mj") / name))
    if not path.is_dir():  # pragma: no cover - a broken install
        raise FileNotFoundError(f"twir_mj's package data {name}/ is missing (reinstall twir_mj)")
    return path


def models_dir() -> Path:
    """The folder of scene.xml and twir.xml."""
    return _data_dir("models")


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios (paper_case1.yaml, …)."""
    return _data_dir("scenarios")


def shipped_scenarios() -> dict[str, Path]:
    """Shipped scenarios by short name (the file name without .yaml), sorted."""
    return {p.stem: p for p in sorted(scenarios_dir().glob("*.yaml"))}


def resolve_scenario(arg: str | Path) -> Path:
    """A scenario given on the command line: an existing file, a path, or a shipped scenario's name.

    A bare name (no folder, no suffix) that is not a file names a shipped scenario; anything
    else is returned as a path (so a missing file gets load_scenario's usual error).
    """
    path = Path(arg)
    if path.exists() or path.suffix or len(path.parts) != 1:
        return path
    shipped = shipped_scenarios()
    if str(arg) in shipped:
        return shipped[str(arg)]
    raise ScenarioError(str(arg), "(file)", f"expected a scenario file or a shipped scenario's name ({', '.join(shipped)})")
