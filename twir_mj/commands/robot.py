"""`twir robot FILE [--chassis NAME] [--left-wheel JOINT] [--right-wheel JOINT] [--json]`.

What the importer reads from a user's MJCF (`twir_mj.plants.mjcf_import`): every parameter of the
paper's model (M, m, l, d, r, C, g, J, K, I1, I2, I3) with its unit and where it came from, and
what it had to approximate (cylinder wheel colliders: touching the floor through same-radius
spheres unless --cylinder-contact). FILE is the MJCF itself (paths relative to the working directory) or
a robot file (.yaml) with `mjcf:` (relative to that file's folder) and optional `chassis:`,
`left_wheel:`, `right_wheel:`; the flags override the robot file's part names. The MJCF is
checked as `twir run` would use it: the prepared model is compiled too.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from twir_mj.errors import EXIT_OK, ScenarioError

__all__ = ["add_parser", "UNITS", "robot_target", "format_table"]

UNITS = {"M": "kg", "m": "kg", "l": "m", "d": "m", "r": "m", "C": "N·m·s/rad", "g": "m/s²",
         "J": "kg·m²", "K": "kg·m²", "I1": "kg·m²", "I2": "kg·m²", "I3": "kg·m²"}
"""Each parameter's unit, as printed."""
_PART_KEYS = ("chassis", "left_wheel", "right_wheel")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robot", help="print the parameters read from a robot's MJCF, with where each came from")
    p.add_argument("file", help="an MJCF file (.xml) or a robot file (.yaml) with mjcf: and optional part names")
    p.add_argument("--chassis", help="the chassis body or its free joint (default: the free body above the wheels)")
    p.add_argument("--left-wheel", dest="left_wheel", help="the left wheel's hinge joint (default: left_wheel)")
    p.add_argument("--right-wheel", dest="right_wheel", help="the right wheel's hinge joint (default: right_wheel)")
    p.add_argument("--cylinder-contact", dest="cylinder_contact", action="store_true",
                   help="cylinder wheel colliders touch the floor as cylinders (default: through a same-radius sphere, "
                        "with a warning; docs/mjcf_import.md says why)")
    p.add_argument("--json", action="store_true", help="print {file, parameters: {name: {value, unit, source}}, warnings}")
    p.set_defaults(func=_run)


def robot_target(file: str) -> tuple[Path, dict[str, str | None], str]:
    """(the MJCF path, the part names a robot file gives, the source to name in errors) of FILE."""
    path = Path(file)
    if path.suffix.lower() not in (".yaml", ".yml"):
        return path, {}, file
    from twir_mj.scenario.yaml_input import read_yaml

    data: Any = read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(file, "(top level)", "expected a mapping of a robot's keys (name, mjcf, chassis, ...)")
    mjcf = data.get("mjcf")
    if not isinstance(mjcf, str) or not mjcf:
        raise ScenarioError(file, "mjcf", "expected the path of the robot's MJCF file (relative to this file's folder)")
    parts: dict[str, str | None] = {}
    for key in _PART_KEYS:
        value = data.get(key)
        if value is not None and not isinstance(value, str):
            raise ScenarioError(file, key, f"expected the name of an element of the MJCF, got {value!r}")
        parts[key] = value
    mjcf_path = Path(mjcf) if Path(mjcf).is_absolute() else path.parent / mjcf
    return mjcf_path, parts, file


def format_table(robot: Any) -> str:
    """The parameters of an ImportedRobot as an aligned table (name, value, unit, source)."""
    from twir_mj.plants.mjcf_import import PARAMETER_ORDER

    rows = [(name, f"{getattr(robot.params, name):.6g}", UNITS[name], robot.sources[name]) for name in PARAMETER_ORDER]
    widths = [max(len(r[i]) for r in rows + [("param", "value", "unit", "source")]) for i in range(3)]
    lines = [f"{'param':<{widths[0]}}  {'value':>{widths[1]}}  {'unit':<{widths[2]}}  source"]
    lines += [f"{n:<{widths[0]}}  {v:>{widths[1]}}  {u:<{widths[2]}}  {s}" for n, v, u, s in rows]
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from twir_mj.plants.mjcf_import import PARAMETER_ORDER, import_robot

    path, parts, source = robot_target(args.file)
    for key in _PART_KEYS:
        if getattr(args, key) is not None:
            parts[key] = getattr(args, key)
    robot = import_robot(path, chassis=parts.get("chassis"), left_wheel=parts.get("left_wheel"),
                         right_wheel=parts.get("right_wheel"), source=source, sphere_contact=not args.cylinder_contact)
    robot.model()  # what a run would use: the prepared model compiles
    if args.json:
        params = {n: {"value": getattr(robot.params, n), "unit": UNITS[n], "source": robot.sources[n]} for n in PARAMETER_ORDER}
        print(json.dumps({"file": str(robot.path), "parameters": params, "warnings": list(robot.warnings)}, indent=2))
        return EXIT_OK
    print(f"{robot.path}")
    print(format_table(robot))
    for w in robot.warnings:
        print(f"warning: {w}")
    return EXIT_OK
