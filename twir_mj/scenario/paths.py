"""Paths written in a scenario file, made absolute against the file's folder as the file is read.

A scenario names files of the user's: its robot (`robot: my_robot.yaml`) and a Python controller's
factory (`controller.factory: controllers/mine.py:make`). Written relative, they mean relative to
the scenario file's folder; given on the command line (`--set robot=…`) or in a Python mapping,
relative to the working directory. `absolute_paths` rewrites them once, right after a file is
read, so every later copy of the data (overrides, sweep runs, `with_changes`) carries the
absolute path and means the same file wherever it is parsed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["ROBOT_SUFFIXES", "absolute_paths", "absolute_value", "is_robot_path", "resolve", "split_factory"]

ROBOT_SUFFIXES = (".yaml", ".yml", ".xml")
"""Endings of a robot file: a robot YAML (parameters or an `mjcf:`), or an MJCF itself."""


def is_robot_path(value: str) -> bool:
    """Whether a `robot:` string names a file (a path or a file name with a robot ending) rather
    than a shipped robot's name."""
    return "/" in value or "\\" in value or value.lower().endswith(ROBOT_SUFFIXES)


def split_factory(value: str) -> tuple[str, str, bool]:
    """A factory reference "pkg.module:name" or "path/file.py:name" as (module or file, name,
    is_file). The name is everything after the last colon (so Windows drive letters survive)."""
    where, sep, name = value.rpartition(":")
    if not sep:
        return value, "", value.endswith(".py")
    return where, name, where.endswith(".py")


def resolve(value: str, base_dir: Path | None) -> str:
    """`value` as an absolute path: relative to `base_dir` (a file's folder), or to the working
    directory when None. `~` is expanded; the file need not exist (its reader says so)."""
    path = Path(value).expanduser()
    if not path.is_absolute():
        path = (base_dir if base_dir is not None else Path.cwd()) / path
    return str(path.absolute())


def absolute_paths(data: Any, base_dir: Path | None) -> Any:
    """`data` (a parsed scenario mapping) with its relative file paths made absolute against
    `base_dir`; anything that is not a mapping, and every other key, is returned as it is."""
    if not isinstance(data, dict):
        return data
    out = dict(data)
    robot = out.get("robot")
    if isinstance(robot, str) and is_robot_path(robot):
        out["robot"] = resolve(robot, base_dir)
    elif isinstance(robot, dict) and isinstance(robot.get("mjcf"), str):  # an inline robot's MJCF
        out["robot"] = dict(robot) | {"mjcf": resolve(robot["mjcf"], base_dir)}
    controller = out.get("controller")
    if isinstance(controller, dict) and isinstance(controller.get("factory"), str):
        where, name, is_file = split_factory(controller["factory"])
        if is_file:
            out["controller"] = dict(controller) | {"factory": f"{resolve(where, base_dir)}:{name}" if name else resolve(where, base_dir)}
    return out


def absolute_value(key: str, value: Any, base_dir: Path | None) -> Any:
    """`value` set at dotted scenario `key` (a sweep's grid value or `set:` entry, written in the
    sweep file) with its relative file paths made absolute against `base_dir`, as
    `absolute_paths` does for a whole scenario; other keys and values are returned as they are."""
    if key == "robot.mjcf" and isinstance(value, str):
        return resolve(value, base_dir)
    if key == "controller.factory" and isinstance(value, str):
        where, name, is_file = split_factory(value)
        return (f"{resolve(where, base_dir)}:{name}" if name else resolve(where, base_dir)) if is_file else value
    if key in ("robot", "controller"):
        return absolute_paths({key: value}, base_dir)[key]
    return value
