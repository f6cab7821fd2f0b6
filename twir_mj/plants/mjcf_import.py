"""A user's own MJCF of a two-wheeled robot: its parameters in the paper's frame, and a compiled model
that `MujocoPlant` runs exactly as it runs the project's own (models/twir.xml).

    robot = import_robot("my_robot.xml", chassis="base", left_wheel="wl", right_wheel="wr")
    robot.params      # Params(M, m, l, d, r, C, g, J=…, K=…, I1=…, I2=…, I3=…), inertias explicit
    robot.sources     # where each parameter came from
    plant = MujocoPlant(robot.params, robot.model(), friction=20.0)

The file is read with MjSpec (includes and assets relative to it) and never written. What is
worked out from the compiled model: `plants.mjcf_extract`; how the model is prepared (the parts
renamed to `mjcf.NAMES`, torque motors, the project's sensors, an `imu` site in the paper frame,
the floor, friction, perturbed parameters written in): `plants.mjcf_prepare`; the whole story:
docs/mjcf_import.md.

Cylinder wheel colliders (most public files): by default they touch the floor through a sphere of
the same radius at the wheel centre, with a warning; the cylinders keep their mass, inertia and
drawing. On MuJoCo a cylinder lying on a plane touches it at the two ends of its tread, 2h apart:
both must slide sideways when the robot turns (the paper's wheel rolls on one point), which (a)
resists the yaw input (b6 ≈ 100 instead of 862 on boxbot) and (b) MuJoCo's soft contact turns that
sliding into a normal force that lifts the wheels (docs/mjcf_import.md, "Cylinder wheels").
`import_robot(..., sphere_contact=False)` keeps the cylinders' own contact.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from twir_mj.errors import ScenarioError
from twir_mj.model.params import DEFAULT_FRICTION, Params
from twir_mj.plants.mjcf_extract import Extraction, ExtractionError, Parts, extract, label, subtree

__all__ = ["ImportedRobot", "import_robot", "DEFAULT_LEFT", "DEFAULT_RIGHT", "PARAMETER_ORDER", "cylinder_warning"]

DEFAULT_LEFT = "left_wheel"
"""The left wheel's hinge joint when the caller names none."""
DEFAULT_RIGHT = "right_wheel"
"""The right wheel's hinge joint when the caller names none."""
PARAMETER_ORDER = ("M", "m", "l", "d", "r", "C", "g", "J", "K", "I1", "I2", "I3")
"""The parameters an import reports, in the paper's order."""


@dataclass(frozen=True)
class ImportedRobot:
    """A user's MJCF robot, read (see the module docstring)."""

    path: Path
    """The MJCF file (absolute)."""
    params: Params
    """The extracted nominal parameters, inertias explicit."""
    sources: dict[str, str]
    """Each of M m l d r C g J K I1 I2 I3 → where it came from."""
    warnings: tuple[str, ...] = ()
    """What the extraction had to approximate (left ≠ right averaged, off-diagonal inertia, CoM offset)."""
    names: tuple[str | None, str, str] = (None, DEFAULT_LEFT, DEFAULT_RIGHT)
    """The caller's part names: chassis (None: the free body above the wheels), left and right wheel joints."""
    sphere_contact: bool = True
    """Cylinder wheel colliders touch the floor through a same-radius sphere (see the module docstring)."""
    _spec: mujoco.MjSpec | None = field(default=None, repr=False, compare=False)

    def model(self, params: Params | None = None, friction: float = DEFAULT_FRICTION) -> mujoco.MjModel:
        """The compiled model ready for MujocoPlant(params, model, friction=...), with `params` (a
        perturbed copy of self.params; default self.params) written in where they differ, and the
        wheel–floor sliding friction `friction` (geoms and explicit contact pairs)."""
        from twir_mj.plants.mjcf_prepare import PrepareError, prepare

        spec = self._loaded().copy()
        m0 = _compile(spec, str(self.path))
        parts = _parts(m0, str(self.path), *self.names)
        ex = extract(m0, parts)
        try:
            return prepare(spec, m0, parts, ex, self.params if params is None else params, friction,
                           sphere_contact=self.sphere_contact)
        except PrepareError as e:
            raise ScenarioError(str(self.path), e.key, e.expected) from None

    def _loaded(self) -> mujoco.MjSpec:
        return self._spec if self._spec is not None else _load(self.path, str(self.path))


def _load(path: Path, source: str) -> mujoco.MjSpec:
    """The file's spec (never written back), with the free body's frame kept as written."""
    if not path.is_file():
        raise ScenarioError(source, "mjcf", f"no such file {str(path)!r} (expected an MJCF file of the robot)")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as e:  # MuJoCo's parser: ValueError with its message
        raise ScenarioError(source, "mjcf", f"MuJoCo cannot read it: {_one_line(e)}") from None
    spec.compiler.alignfree = False  # the chassis frame as written: the paper frame is placed in it
    return spec


def _compile(spec: mujoco.MjSpec, source: str) -> mujoco.MjModel:
    try:
        return spec.compile()
    except Exception as e:
        raise ScenarioError(source, "mjcf", f"MuJoCo cannot compile it: {_one_line(e)}") from None


def _one_line(e: BaseException) -> str:
    return " ".join(line.strip() for line in str(e).splitlines() if line.strip())


def _names(model: mujoco.MjModel, kind: mujoco.mjtObj, n: int, keep: object = None) -> str:
    names = [mujoco.mj_id2name(model, kind, i) for i in range(n)]
    shown = [repr(x) for i, x in enumerate(names) if x and (keep is None or keep(i))]
    return ", ".join(shown) if shown else "none named"


def _parts(model: mujoco.MjModel, source: str, chassis: str | None, left: str, right: str) -> Parts:
    """The chassis body and the two wheel hinges, named by the caller (see import_robot)."""
    J, B = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY
    free, hinge = mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_HINGE
    hinges = _names(model, J, model.njnt, lambda i: model.jnt_type[i] == hinge)
    wheels = []
    for key, name in (("left_wheel", left), ("right_wheel", right)):
        j = mujoco.mj_name2id(model, J, name)
        if j < 0:
            raise ScenarioError(source, key, f"no joint named {name!r} (expected the wheel's hinge joint; hinges: {hinges})")
        if model.jnt_type[j] != hinge:
            kind = mujoco.mjtJoint(int(model.jnt_type[j])).name.removeprefix("mjJNT_").lower()
            raise ScenarioError(source, key, f"joint {name!r} is a {kind} joint (expected a hinge)")
        wheels.append(j)
    if wheels[0] == wheels[1]:
        raise ScenarioError(source, "right_wheel", f"the same joint {right!r} as left_wheel (expected two wheels)")
    free_bodies = [int(model.jnt_bodyid[j]) for j in range(model.njnt) if model.jnt_type[j] == free]
    wheel_bodies = [int(model.jnt_bodyid[j]) for j in wheels]
    if chassis is not None:
        b = mujoco.mj_name2id(model, B, chassis)
        if b < 0:
            j = mujoco.mj_name2id(model, J, chassis)
            b = int(model.jnt_bodyid[j]) if j >= 0 and model.jnt_type[j] == free else -1
        if b < 0:
            raise ScenarioError(source, "chassis", f"no body or free joint named {chassis!r} (free bodies: "
                                f"{', '.join(label(model, B, x) for x in free_bodies) or 'none'})")
        if b not in free_bodies:
            raise ScenarioError(source, "chassis", f"body {chassis!r} has no free joint (expected the chassis "
                                "with a <freejoint/>, the robot's only way to move)")
    else:
        above = [x for x in free_bodies if all(w in subtree(model, x) for w in wheel_bodies)]
        if not free_bodies:
            raise ScenarioError(source, "chassis", "no free-jointed body (expected the chassis with a <freejoint/>)")
        if not above:
            raise ScenarioError(source, "chassis", f"no free-jointed body above both wheel joints {left!r}, {right!r}")
        b = above[0]
    body_set = subtree(model, b)
    for key, w, name in (("left_wheel", wheel_bodies[0], left), ("right_wheel", wheel_bodies[1], right)):
        if w not in body_set:
            raise ScenarioError(source, key, f"joint {name!r} is not below the chassis {label(model, B, b)}")
    if wheel_bodies[0] in subtree(model, wheel_bodies[1]) or wheel_bodies[1] in subtree(model, wheel_bodies[0]):
        raise ScenarioError(source, "right_wheel", "one wheel is mounted on the other (expected two wheels on the chassis)")
    for j in range(model.njnt):
        if int(model.jnt_bodyid[j]) in body_set and j not in wheels and model.jnt_type[j] != free:
            raise ScenarioError(source, "chassis", f"joint {label(model, J, j)} below the chassis besides the wheels "
                                "(expected a rigid chassis: only the two wheel hinges may move)")
    return Parts(chassis=b, left=wheels[0], right=wheels[1])


def cylinder_warning(model: mujoco.MjModel, colliders: tuple[int, int], sphere_contact: bool) -> str | None:
    """What the import says about cylinder wheel colliders (None: the wheels collide through spheres)."""
    cylinders = [g for g in colliders if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER]
    if not cylinders:
        return None
    names = ", ".join(label(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in cylinders)
    width = 2e3 * max(float(model.geom_size[g, 1]) for g in cylinders)
    if sphere_contact:
        return (f"r: the wheel colliders {names} are cylinders ({width:.3g} mm wide): each touches the floor through a "
                "sphere of its radius at its centre (its mass, inertia and drawing stay), because a cylinder's two rim "
                "contacts scrub when the robot turns, which the paper's rolling wheel does not, and MuJoCo's soft "
                "contact lifts a scrubbing wheel off the floor (docs/mjcf_import.md); sphere_contact=False (twir robot --cylinder-contact) keeps them")
    return (f"r: the wheel colliders {names} are cylinders ({width:.3g} mm wide) and touch the floor as such "
            "(sphere_contact=False): their rim contacts scrub when the robot turns and can lift the wheels; "
            "expect the MuJoCo plant's yaw and contact to differ from the paper's model (docs/mjcf_import.md)")


@functools.lru_cache(maxsize=32)
def _import_cached(path: Path, mtime_ns: tuple[int, int], chassis: str | None, left: str, right: str,
                   sphere_contact: bool = True) -> ImportedRobot:
    source = str(path)
    spec = _load(path, source)
    model = _compile(spec, source)
    parts = _parts(model, source, chassis, left, right)
    try:
        ex: Extraction = extract(model, parts)
    except ExtractionError as e:
        raise ScenarioError(source, e.key, e.expected) from None
    del mtime_ns  # part of the cache key only
    warnings = ex.warnings
    sources = dict(ex.sources)
    cylinders = cylinder_warning(model, ex.colliders, sphere_contact)
    if cylinders is not None:
        warnings += (cylinders,)
        if sphere_contact:
            sources["r"] += " (touching the floor through same-radius spheres)"
    if model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL:
        warnings += ("option cone is pyramidal: with a large plant.friction (the default 20) MuJoCo's pyramid cannot "
                     "carry the robot's weight on the wheels; write cone=\"elliptic\" or set a realistic plant.friction",)
    return ImportedRobot(path, ex.params, sources, warnings, (chassis, left, right), sphere_contact, spec)


def import_robot(
    path: str | Path, *, chassis: str | None = None, left_wheel: str | None = None,
    right_wheel: str | None = None, source: str | None = None, sphere_contact: bool = True,
) -> ImportedRobot:
    """Read the robot of the MJCF file `path` (see the module docstring).

    chassis: the chassis body or its free joint (default: the free-jointed body above both
    wheels); left_wheel, right_wheel: the wheels' hinge joints (default "left_wheel",
    "right_wheel"); the left wheel is the one on the robot's left, which sets forward = left × up.
    source: the name that error messages give (default the file). sphere_contact: cylinder wheel
    colliders touch the floor through a sphere of their radius (default; a warning says so), or
    as cylinders (False; see the module docstring for why that is not the paper's wheel). Cached per (path, mtime, size, names); an included file's change is not seen.

    Raises ScenarioError(source, key, expected) for anything it cannot use (a missing file or part,
    a joint that is not a hinge, a wheel without a round collision geom, wheels not on a common
    axis, a file MuJoCo cannot compile: MuJoCo's message quoted).
    """
    p = Path(path).expanduser().resolve()
    left, right = left_wheel or DEFAULT_LEFT, right_wheel or DEFAULT_RIGHT
    try:
        stat = p.stat()
        mtime = (stat.st_mtime_ns, stat.st_size)
    except OSError:
        mtime = (-1, -1)
    try:
        return _import_cached(p, mtime, chassis, left, right, sphere_contact)
    except ScenarioError as e:
        if source is None or source == e.source:
            raise
        raise ScenarioError(source, e.key, e.expected) from None
