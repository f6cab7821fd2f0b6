"""The package's data: the robot model (models/*.xml), the shipped robots (robots/*.yaml) and the
shipped scenarios (scenarios/*.yaml).

All are package data (`importlib.resources`), so an installed wheel finds them wherever it is;
in a checkout, twir_mj/models, twir_mj/robots and twir_mj/scenarios link to the top-level folders.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from twir_mj.errors import ScenarioError, close_names

__all__ = ["models_dir", "robots_dir", "shipped_robots", "scenarios_dir", "shipped_scenarios", "shipped_sweeps", "resolve_scenario", "SWEEPS_FOLDER"]


def _data_dir(name: str) -> Path:
    path = Path(str(files("twir_mj") / name))
    if not path.is_dir():  # pragma: no cover - a broken install
        raise FileNotFoundError(f"twir_mj's package data {name}/ is missing (reinstall twir_mj)")
    return path


def models_dir() -> Path:
    """The folder of scene.xml and twir.xml."""
    return _data_dir("models")


def robots_dir() -> Path:
    """The folder of the shipped robots (paper.yaml, …) and the MJCF files they name."""
    return _data_dir("robots")


def shipped_robots() -> dict[str, Path]:
    """Shipped robots by name (the file's stem: `paper`), `paper` first, then sorted: each a robot
    YAML of robots/ (`scenario.robot_spec`), named by a scenario's `robot:`."""
    found = {p.stem: p for p in sorted(robots_dir().glob("*.yaml"))}
    return {k: found[k] for k in sorted(found, key=lambda k: (k != "paper", k))}


def scenarios_dir() -> Path:
    """The folder of the shipped scenarios (paper_case1.yaml, …)."""
    return _data_dir("scenarios")


def shipped_scenarios() -> dict[str, Path]:
    """Shipped scenarios by name, sorted: the path under scenarios/ without .yaml (`paper_case3`,
    `realistic/case1`). The sweep files of scenarios/sweeps/ are not scenarios and are left out."""
    root = scenarios_dir()
    found = {}
    for p in sorted(root.rglob("*.yaml")):
        rel = p.relative_to(root).with_suffix("")
        if rel.parts[0] != SWEEPS_FOLDER:
            found[rel.as_posix()] = p
    return found


SWEEPS_FOLDER = "sweeps"
"""The folder of scenarios/ that holds sweep files (`twir sweep`), not scenarios."""


def shipped_sweeps() -> dict[str, Path]:
    """Shipped sweep files by name (`sweeps/case3_uncertainty`), sorted."""
    root = scenarios_dir()
    return {p.relative_to(root).with_suffix("").as_posix(): p for p in sorted((root / SWEEPS_FOLDER).glob("*.yaml"))}


def resolve_scenario(arg: str | Path, *, shipped: dict[str, Path] | None = None, what: str = "scenario") -> Path:
    """A scenario given on the command line: an existing file, a path, or a shipped scenario's name.

    An argument that is not an existing file and has no .yaml/.yml suffix names a shipped
    scenario (`paper_case3`, `realistic/case1`); an unknown name is an error with the closest
    names ("did you mean"); anything else is returned as a path (so a missing file gets
    load_scenario's usual error). `shipped`: the names to look in (default: the scenarios).
    """
    path = Path(arg)
    if path.exists() or path.suffix.lower() in (".yaml", ".yml"):
        return path
    names = shipped_scenarios() if shipped is None else shipped
    text = str(arg).removesuffix("/")
    if text in names:
        return names[text]
    close = close_names(text, names)
    hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
    raise ScenarioError(str(arg), "(file)", f"expected a {what} file or a shipped {what}'s name ({hint}`twir list` names them)")
