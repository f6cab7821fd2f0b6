"""A robot description, as a scenario's `robot:` key or a robot YAML file gives it.

Three ways to name a robot (`Scenario.robot`):
- a shipped robot's name (`paper`, the default; `twir list robots`): robots/<name>.yaml;
- a path to a robot file: a robot YAML (the mapping below) or an MJCF itself (`.xml`, its parts
  found by their default names);
- an inline mapping, the same as a robot YAML's.

The mapping is either the paper's physical parameters — `M, m, l, d, r, C` [kg, kg, m, m, m,
N·m·s/rad], optional `g` [m/s²] and `I1, I2, I3, J, K` [kg·m²] (default: the paper's formulas, §2) —
or `mjcf: PATH` with optional `chassis:`, `left_wheel:`, `right_wheel:` (the parts of the user's
MJCF: a body or its free joint, the two hinge joints). Parameters of an MJCF robot are extracted
from the compiled model (`twir_mj.plants.mjcf_import`, loaded by `twir_mj.sim.robot`: this wing
loads no MuJoCo). A path in a robot file is relative to that file's folder.

Errors: a robot file's own errors name that file and its key (`robots/x.yaml: M: …`); a robot
named by a scenario that does not exist, and an inline robot's errors, name the scenario and
`robot` / `robot.M`.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Mapping, Optional

from pydantic import Field, PrivateAttr, Strict, ValidationError, model_serializer, model_validator

from twir_mj.controllers.spec_base import StrictModel, StrictStr
from twir_mj.errors import ScenarioError, close_names
from twir_mj.model.params import BASE_NAMES, INERTIAS, Params
from twir_mj.scenario.messages import describe, first_error
from twir_mj.scenario.paths import ROBOT_SUFFIXES, is_robot_path, resolve
from twir_mj.scenario.yaml_input import display_source, one_line, read_yaml

__all__ = [
    "RobotSpec",
    "RobotFileError",
    "MAX_MASS",
    "MAX_LENGTH",
    "MAX_INERTIA",
    "MAX_DAMPING",
    "PARAMETER_UNITS",
    "MJCF_PARTS",
    "read_robot_file",
    "resolve_robot",
    "rigid_body_problem",
    "shipped_robot",
    "paper_robot",
    "robot_value_problem",
]

MAX_MASS = 1e3
"""Largest mass of the body or a wheel [kg]: a Segway with its rider is 150 kg; beyond 1000 kg
(and below it for lengths, MAX_LENGTH) the numbers are a typo, not a two-wheeled robot."""
MAX_LENGTH = 10.0
"""Largest l, d, r [m]."""
MAX_INERTIA = MAX_MASS * MAX_LENGTH**2
"""Largest explicit inertia [kg·m²]: MAX_MASS at MAX_LENGTH."""
MAX_DAMPING = 1e3
"""Largest axle friction C [N·m·s/rad] (the paper's is 0.005)."""
MAX_GRAVITY = 100.0
"""Largest g [m/s²] (10 g)."""

Mass = Annotated[float, Strict(), Field(gt=0, le=MAX_MASS, allow_inf_nan=False)]
Length = Annotated[float, Strict(), Field(gt=0, le=MAX_LENGTH, allow_inf_nan=False)]
Damping = Annotated[float, Strict(), Field(ge=0, le=MAX_DAMPING, allow_inf_nan=False)]
Gravity = Annotated[float, Strict(), Field(gt=0, le=MAX_GRAVITY, allow_inf_nan=False)]
Inertia = Annotated[float, Strict(), Field(gt=0, le=MAX_INERTIA, allow_inf_nan=False)]

PARAMETER_UNITS: Mapping[str, str] = {
    "M": "body mass [kg]",
    "m": "mass of one wheel [kg]",
    "l": "axle to the body's centre of mass [m]",
    "d": "track width [m]",
    "r": "wheel radius [m]",
    "C": "viscous friction of each axle [N·m·s/rad]",
}
"""The parameters a described robot must give, with what each is."""
MJCF_PARTS = ("chassis", "left_wheel", "right_wheel")
"""The keys naming the parts of a user's MJCF (only with `mjcf:`)."""
_REQUIRED = tuple(PARAMETER_UNITS)


class RobotFileError(Exception):
    """A robot file's own error (a ScenarioError naming that file), carried out of pydantic's
    validation of the scenario unchanged (pydantic would rewrap a ValueError); `parse_scenario`
    raises `error`."""

    def __init__(self, error: ScenarioError) -> None:
        super().__init__(str(error))
        self.error = error


class RobotSpec(StrictModel):
    """A robot: its physical parameters (paper §4) or a user's MJCF with its parts named.

    `source` (not a key: where it was read) is the robot file's path, or None for an inline one;
    a robot named by a string is written back as that string (the scenario's own words)."""

    name: Optional[StrictStr] = None
    description: StrictStr = ""
    M: Optional[Mass] = None
    m: Optional[Mass] = None
    l: Optional[Length] = None
    d: Optional[Length] = None
    r: Optional[Length] = None
    C: Optional[Damping] = None
    g: Optional[Gravity] = None
    I1: Optional[Inertia] = None
    I2: Optional[Inertia] = None
    I3: Optional[Inertia] = None
    J: Optional[Inertia] = None
    K: Optional[Inertia] = None
    mjcf: Optional[StrictStr] = None
    chassis: Optional[StrictStr] = None
    left_wheel: Optional[StrictStr] = None
    right_wheel: Optional[StrictStr] = None
    _given: Optional[str] = PrivateAttr(default=None)
    _source: Optional[str] = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _complete(self) -> "RobotSpec":
        given = [k for k in (*BASE_NAMES, *INERTIAS) if getattr(self, k) is not None]
        if self.mjcf is not None:
            if given:  # "M: …" — describe() turns a leading "key: " into the key of the error
                raise ValueError(f"{given[0]}: not with mjcf (an MJCF robot's parameters come from its model)")
            return self
        parts = [k for k in MJCF_PARTS if getattr(self, k) is not None]
        if parts:
            raise ValueError(f"{parts[0]}: only with mjcf (it names a part of the MJCF)")
        for key in _REQUIRED:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: required ({PARAMETER_UNITS[key]}; or mjcf: a model file)")
        problem = rigid_body_problem(self.params())
        if problem:
            raise ValueError(problem)
        return self

    @model_serializer(mode="wrap")
    def _written(self, handler: Any) -> Any:
        """A robot named by a string dumps as that string; an inline one as its mapping."""
        return self._given if self._given is not None else handler(self)

    @property
    def kind(self) -> str:
        """"mjcf" (a user's model file) or "parameters" (described by its numbers)."""
        return "mjcf" if self.mjcf is not None else "parameters"

    @property
    def label(self) -> str:
        """The robot's name: its own, else its file's stem, else "custom"."""
        if self.name:
            return self.name
        if self._source:
            return Path(self._source).stem
        return Path(self.mjcf).stem if self.mjcf else "custom"

    @property
    def source(self) -> str | None:
        """The robot file it was read from (absolute), or None (inline)."""
        return self._source

    def params(self) -> Params:
        """The robot's nominal Params (a described robot only; an MJCF's come from
        `twir_mj.sim.robot.nominal_params`)."""
        if self.mjcf is not None:
            raise TypeError("an MJCF robot's parameters are extracted from its model (twir_mj.sim.robot)")
        values = {k: getattr(self, k) for k in (*BASE_NAMES, *INERTIAS) if getattr(self, k) is not None}
        return Params(**values)


def rigid_body_problem(p: Params) -> str | None:
    """Why `p`'s inertias are not those of rigid bodies ("key: why", the key to change), or None.

    A rigid body's principal inertias obey the triangle inequalities A + B ≥ C (MuJoCo refuses
    a model that breaks them): the body's I1, I2, I3, and each wheel's K, K, J (2K ≥ J). The
    paper's formulas break them for a tall robot: I1 + I3 = M d² < I2 = M l²/2 when l > √2 d."""
    tol = 1e-12
    body = {"I1": p.I1, "I2": p.I2, "I3": p.I3}
    for key, value in body.items():
        a, b = (k for k in body if k != key)
        if value > (body[a] + body[b]) * (1 + tol):
            how = "; the paper's formulas give that when l > √2 d: give I1, I2, I3" if key in p.derived else ""
            return f"{key}: expected a rigid body's inertias ({key} = {value:.4g} > {a} + {b} = {body[a] + body[b]:.4g} kg·m²{how})"
    if p.J > 2 * p.K * (1 + tol):
        return f"J: expected a rigid wheel's inertias (J = {p.J:.4g} > 2 K = {2 * p.K:.4g} kg·m²)"
    return None


def _validated(data: Any, source: str, *, given: str | None, path: Path | None) -> RobotSpec:
    """`data` (a robot file's mapping) validated into a RobotSpec; ScenarioError naming `source`."""
    if not isinstance(data, dict):
        raise ScenarioError(source, "(top level)", "expected a mapping of a robot's parameters, or mjcf: a model file")
    data = dict(data)
    if path is not None and isinstance(data.get("mjcf"), str):
        data["mjcf"] = resolve(data["mjcf"], path.parent)  # relative to the robot file's folder
    try:
        spec = RobotSpec.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        key, msg = describe(first_error(errors), errors, RobotSpec)
        raise ScenarioError(source, one_line(key, 80), one_line(msg)) from None
    spec._given = given
    spec._source = None if path is None else str(path)
    return spec


def _stat_key(path: Path) -> tuple[int, int]:
    try:
        st = path.stat()
    except OSError:
        return (-1, -1)
    return (st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=64)
def _read_cached(path: str, given: str, stamp: tuple[int, int]) -> RobotSpec:
    p = Path(path)
    if p.suffix.lower() == ".xml":  # an MJCF itself, its parts by their default names
        return _validated({"mjcf": str(p)}, display_source(p), given=given, path=p)
    return _validated(read_yaml(p), display_source(p), given=given, path=p)


def read_robot_file(path: str | Path, given: str | None = None) -> RobotSpec:
    """The robot of a robot YAML (or an MJCF file); ScenarioError naming the file and its key.
    `given`: the scenario's own words for it (written back on a dump; default: the path)."""
    p = Path(path).absolute()
    return _read_cached(str(p), str(p) if given is None else given, _stat_key(p))


def _shipped() -> dict[str, Path]:
    from twir_mj.resources import shipped_robots

    return shipped_robots()


def shipped_robot(name: str) -> RobotSpec:
    """A shipped robot by name (robots/<name>.yaml), written back as `name`."""
    return read_robot_file(_shipped()[name], given=name)


def _no_file(value: str, path: Path, names: Mapping[str, Path]) -> str:
    folder = path.parent
    try:
        here = [p.name for p in folder.iterdir() if p.suffix.lower() in ROBOT_SUFFIXES] if folder.is_dir() else []
    except OSError:
        here = []
    close = close_names(path.name, here, n=2)
    hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
    where = "" if folder.is_dir() else f" (no folder {one_line(str(folder), 60)!r})"
    return (f"no file {one_line(Path(value).name, 60)!r}{where}{hint}; expected a shipped robot "
            f"({', '.join(names)}) or a robot file")


def resolve_robot(value: Any) -> Any:
    """A scenario's `robot:` value made a RobotSpec: a shipped name or a file path (absolute, or
    relative to the working directory) is read; a mapping is left to pydantic (an inline robot).

    Raises ValueError (the scenario's `robot` key: an unknown name, a missing file) or
    RobotFileError (the robot file's own error, naming that file)."""
    if not isinstance(value, str):
        return value
    names = _shipped()
    if not is_robot_path(value):
        if value in names:
            return shipped_robot(value)
        close = close_names(value, names, n=2)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ValueError(f"expected a shipped robot ({', '.join(names)}) or a robot file{hint}")
    path = Path(resolve(value, None))
    if not path.is_file():
        raise ValueError(_no_file(value, path, names))
    try:
        return read_robot_file(path, given=value)
    except ScenarioError as exc:
        raise RobotFileError(exc) from None


@lru_cache(maxsize=1)
def paper_robot() -> RobotSpec:
    """The default robot: the shipped `paper` (robots/paper.yaml, whose parameters are exactly
    `PAPER`: tests/test_robots.py)."""
    return shipped_robot("paper")


def robot_value_problem(value: Any) -> str | None:
    """Why `value` cannot be a `robot:` at all (not a string nor a mapping), or None."""
    if isinstance(value, (str, dict, RobotSpec)):
        return None
    return "expected a shipped robot's name, a robot file or a mapping of its parameters"
