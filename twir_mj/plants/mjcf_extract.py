"""The paper's parameters (§4: M, m, l, d, r, C, g, J, K, I1, I2, I3) read off a compiled MuJoCo model
of a two-wheeled robot, in the paper's frame, whatever frame the file was written in.

The parts are given (the free-jointed chassis body and the two wheel hinges, `Parts`); everything
else is worked out from the model at qpos0 (the file's own pose, `mj_kinematics`):
- the paper frame (`PaperFrame`): y along the axle towards the named left wheel, z up (against
  gravity), x = y × z forward; the origin at the axle midpoint, between the wheels' round colliders;
- each wheel's sign: +1 where its joint axis points along +y, −1 where the file mirrors it;
- r: the wheels' collision geom (a sphere, or a cylinder whose axis is the joint axis);
- d: the distance between the two wheel centres;
- M, l, I1..I3: the chassis subtree without the wheels' subtrees (battery, head, … included), its
  mass, CoM height above the axle and inertia about its CoM rotated into the paper frame (the
  diagonal; the off-diagonal terms are reported in the warnings);
- m, J, K: each wheel subtree's mass and inertia about the axle (J, with the joint's armature) and
  about the vertical through the wheel centre (K); C: the joint damping. Left and right differing
  are averaged, with a warning.
Imports MuJoCo only through the model it is given (no compile here).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.model.params import Params

__all__ = ["Parts", "PaperFrame", "Extraction", "ExtractionError", "extract", "inertia_about", "round_collider", "subtree"]

Vector = NDArray[np.float64]

AXIS_TOL = 1e-6
"""Largest sine of the angle [-] between the wheel axes and the line through the wheel centres,
and largest relative offset of a wheel centre from its axis, for 'a common axis'."""
SAME_TOL = 1e-9
"""Relative difference [-] below which left and right values count as equal (no warning)."""
OFFSET_WARN = 1e-6
"""CoM offsets [m] and relative off-diagonal inertias [-] above which a warning is given."""


class ExtractionError(ValueError):
    """Why a model cannot be read as a two-wheeled robot: (key, expected), for ScenarioError."""

    def __init__(self, key: str, expected: str) -> None:
        self.key, self.expected = key, expected
        super().__init__(f"{key}: {expected}")


@dataclass(frozen=True)
class Parts:
    """Ids in the compiled model of the robot's parts."""

    chassis: int
    """The free-jointed chassis body."""
    left: int
    """The left wheel's hinge joint."""
    right: int
    """The right wheel's hinge joint."""


@dataclass(frozen=True)
class PaperFrame:
    """The paper's frame in the world at qpos0: origin at the axle midpoint, columns x, y, z."""

    origin: Vector
    """Axle midpoint, world [m], shape (3,)."""
    axes: Vector
    """Columns x (forward), y (left, along the axle), z (up), world, shape (3, 3)."""


@dataclass(frozen=True)
class Extraction:
    """What `extract` found: the parameters, where each came from, and the geometry behind them."""

    params: Params
    sources: dict[str, str]
    warnings: tuple[str, ...]
    frame: PaperFrame
    signs: tuple[float, float]
    """Left and right joint axis along +y (+1) or −y (−1)."""
    colliders: tuple[int, int]
    """Left and right wheels' round collision geom ids."""
    chassis_bodies: tuple[int, ...]
    """Bodies of the chassis subtree without the wheels' subtrees (the mass M)."""
    wheel_bodies: tuple[tuple[int, ...], tuple[int, ...]]
    """Bodies of the left and right wheel subtrees (the mass m each)."""


def subtree(model: mujoco.MjModel, root: int) -> tuple[int, ...]:
    """Ids of body `root` and all bodies below it."""
    out = [root]
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.append(b)
    return tuple(out)


def label(model: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    """'name' of an element, or #id (unnamed)."""
    name = mujoco.mj_id2name(model, kind, i)
    return repr(name) if name else f"#{i} (unnamed)"


def _collidable(model: mujoco.MjModel, g: int) -> bool:
    in_pair = any(int(model.pair_geom1[k]) == g or int(model.pair_geom2[k]) == g for k in range(model.npair))
    return in_pair or bool(model.geom_contype[g] or model.geom_conaffinity[g])


def round_collider(model: mujoco.MjModel, data: mujoco.MjData, joint: int, bodies: tuple[int, ...]) -> int | None:
    """The largest collidable sphere, or cylinder whose axis is the joint's axis, among `bodies`."""
    axis = data.xaxis[joint]
    best, radius = None, 0.0
    for g in range(model.ngeom):
        if int(model.geom_bodyid[g]) not in bodies or not _collidable(model, g):
            continue
        gtype = int(model.geom_type[g])
        if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            along = data.geom_xmat[g].reshape(3, 3)[:, 2]
            if np.linalg.norm(np.cross(along, axis)) > AXIS_TOL:
                continue
        elif gtype != mujoco.mjtGeom.mjGEOM_SPHERE:
            continue
        if model.geom_size[g, 0] > radius:
            best, radius = g, float(model.geom_size[g, 0])
    return best


def inertia_about(model: mujoco.MjModel, data: mujoco.MjData, bodies: tuple[int, ...], point: Vector) -> Vector:
    """World-frame inertia tensor [kg·m²] of `bodies` about `point` (parallel-axis theorem), (3, 3)."""
    total = np.zeros((3, 3))
    for b in bodies:
        R = data.ximat[b].reshape(3, 3)
        total += R @ np.diag(model.body_inertia[b]) @ R.T
        r = data.xipos[b] - point
        total += model.body_mass[b] * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return total


def _mean(name: str, left: float, right: float, what: str, warnings: list[str]) -> float:
    if abs(left - right) > SAME_TOL * max(abs(left), abs(right)):
        warnings.append(f"{name}: left {left:.6g} and right {right:.6g} differ ({what}); their mean is used")
        return 0.5 * (left + right)
    return left


def _frame(model: mujoco.MjModel, data: mujoco.MjData, parts: Parts) -> tuple[PaperFrame, tuple[int, int], tuple[float, float]]:
    """The paper frame from the wheels' joints and round colliders; the colliders; the wheel signs."""
    colliders = []
    for key, j in (("left_wheel", parts.left), ("right_wheel", parts.right)):
        body = int(model.jnt_bodyid[j])
        g = round_collider(model, data, j, subtree(model, body))
        if g is None:
            raise ExtractionError(key, f"no round collision geom (a sphere, or a cylinder along the joint axis) in body "
                                  f"{label(model, mujoco.mjtObj.mjOBJ_BODY, body)} or below it")
        centre, anchor, axis = data.geom_xpos[g], data.xanchor[j], data.xaxis[j]
        if np.linalg.norm(np.cross(centre - anchor, axis)) > AXIS_TOL * model.geom_size[g, 0]:
            raise ExtractionError(key, f"the wheel geom {label(model, mujoco.mjtObj.mjOBJ_GEOM, g)} is not centred on "
                                  "its joint's axis (wheels must turn about their own centre)")
        colliders.append(g)
    c_l, c_r = data.geom_xpos[colliders[0]], data.geom_xpos[colliders[1]]
    span = c_l - c_r
    if np.linalg.norm(span) == 0.0:
        raise ExtractionError("left_wheel", "the two wheels are at the same place (expected two wheels on one axle)")
    y = span / np.linalg.norm(span)
    for key, j in (("left_wheel", parts.left), ("right_wheel", parts.right)):
        if np.linalg.norm(np.cross(data.xaxis[j], y)) > AXIS_TOL:
            raise ExtractionError(key, "wheels not on a common axis: the joint axis is not along the line through "
                                  "the two wheel centres")
    gravity = np.asarray(model.opt.gravity, dtype=float)
    if np.linalg.norm(gravity[:2]) > AXIS_TOL * np.linalg.norm(gravity) or gravity[2] >= 0:
        raise ExtractionError("option.gravity", f"expected gravity along -z (the floor's normal), got {gravity.tolist()}")
    z = np.array([0.0, 0.0, 1.0])
    if abs(float(y @ z)) > AXIS_TOL:
        raise ExtractionError("right_wheel", f"the axle is not horizontal in the file's pose (the wheel centres' "
                              f"heights differ by {abs(span[2]):.3g} m): expected the robot written upright")
    x = np.cross(y, z)
    signs = tuple(1.0 if float(data.xaxis[j] @ y) > 0 else -1.0 for j in (parts.left, parts.right))
    frame = PaperFrame(0.5 * (c_l + c_r), np.column_stack([x, y, z]))
    return frame, (colliders[0], colliders[1]), (signs[0], signs[1])


def extract(model: mujoco.MjModel, parts: Parts) -> Extraction:
    """The paper's parameters of the robot `parts` names in `model` (see the module docstring).

    Raises ExtractionError naming the part and what was expected."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    frame, colliders, signs = _frame(model, data, parts)
    P, a = frame.axes, frame.origin
    warnings: list[str] = []
    wheel_roots = [int(model.jnt_bodyid[j]) for j in (parts.left, parts.right)]
    wheel_sets = tuple(subtree(model, b) for b in wheel_roots)
    chassis = tuple(b for b in subtree(model, parts.chassis) if b not in wheel_sets[0] + wheel_sets[1])
    M = float(sum(model.body_mass[b] for b in chassis))
    if M <= 0:
        raise ExtractionError("chassis", "the chassis has no mass (expected a body with mass above the wheels)")
    com = sum(model.body_mass[b] * data.xipos[b] for b in chassis) / M
    offset = P.T @ (com - a)
    if np.hypot(offset[0], offset[1]) > OFFSET_WARN:
        warnings.append(f"l: the chassis CoM is {offset[0]:+.3g} m forward and {offset[1]:+.3g} m left of the axle "
                        "midpoint's vertical (the paper's model has it above the axle)")
    Ic = P.T @ inertia_about(model, data, chassis, com) @ P
    n_extra = len(chassis) - 1
    chassis_name = label(model, mujoco.mjtObj.mjOBJ_BODY, parts.chassis)
    parts_text = f"body {chassis_name}" + (f" + {n_extra} subtree bod{'y' if n_extra == 1 else 'ies'}" if n_extra else "")
    off = max(abs(Ic[0, 1]), abs(Ic[0, 2]), abs(Ic[1, 2])) / max(np.max(np.diag(Ic)), 1e-300)
    if off > OFFSET_WARN:
        warnings.append(f"I1 I2 I3: the chassis inertia has off-diagonal terms up to {off:.2%} of the largest "
                        "diagonal one in the paper frame; the diagonal is used")
    wheel = []
    for j, bodies, g in zip((parts.left, parts.right), wheel_sets, colliders):
        mass = float(sum(model.body_mass[b] for b in bodies))
        Iw = P.T @ inertia_about(model, data, bodies, data.geom_xpos[g]) @ P
        armature = float(model.dof_armature[model.jnt_dofadr[j]])
        wheel.append((mass, Iw[1, 1] + armature, Iw[2, 2], float(model.geom_size[g, 0]),
                      float(model.dof_damping[model.jnt_dofadr[j]]), armature, float(model.dof_frictionloss[model.jnt_dofadr[j]])))
    (mL, JL, KL, rL, CL, aL, fL), (mR, JR, KR, rR, CR, aR, fR) = wheel
    m = _mean("m", mL, mR, "wheel subtree masses", warnings)
    J = _mean("J", JL, JR, "wheel inertias about the axle", warnings)
    K = _mean("K", KL, KR, "wheel inertias about the vertical", warnings)
    r = _mean("r", rL, rR, "wheel radii", warnings)
    C = _mean("C", CL, CR, "joint damping", warnings)
    if fL or fR:
        warnings.append(f"C: the wheel joints' frictionloss ({fL:.3g}, {fR:.3g} N·m) is Coulomb friction the paper's "
                        "model lacks; it stays in the MuJoCo model")
    d = float(np.linalg.norm(data.geom_xpos[colliders[0]] - data.geom_xpos[colliders[1]]))
    l = float(offset[2])
    if l <= 0:
        raise ExtractionError("chassis", f"the chassis CoM is {-l:.3g} m below the axle (expected an inverted "
                              "pendulum: the CoM above the axle)")
    g_acc = float(np.linalg.norm(model.opt.gravity))
    params = Params(M=M, m=m, l=l, d=d, r=r, C=C, g=g_acc, J=J, K=K, I1=float(Ic[0, 0]), I2=float(Ic[1, 1]), I3=float(Ic[2, 2]))
    jl = label(model, mujoco.mjtObj.mjOBJ_JOINT, parts.left)
    jr = label(model, mujoco.mjtObj.mjOBJ_JOINT, parts.right)
    gl = label(model, mujoco.mjtObj.mjOBJ_GEOM, colliders[0])
    gr = label(model, mujoco.mjtObj.mjOBJ_GEOM, colliders[1])
    kinds = {int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder"}
    shape = kinds[int(model.geom_type[colliders[0]])]
    wheels_text = f"subtrees of joints {jl}, {jr}"
    sources = {
        "M": f"{parts_text} (inertial)",
        "m": f"{wheels_text} (inertial)",
        "l": f"CoM of M above the axle midpoint (offset forward {offset[0]:+.2g} m, left {offset[1]:+.2g} m)",
        "d": f"distance between the centres of geoms {gl} and {gr}",
        "r": f"radius of {shape} geoms {gl}, {gr}",
        "C": f"damping of joints {jl}, {jr}",
        "g": "option gravity",
        "J": f"{wheels_text} about the axle" + (f" + armature {aL:.3g}" if aL or aR else ""),
        "K": f"{wheels_text} about the vertical through the wheel centre",
    }
    for i, name in enumerate(("I1", "I2", "I3")):
        sources[name] = (f"{parts_text} about its CoM, paper-frame {'xyz'[i]}{'xyz'[i]} (off-diagonal terms "
                         f"up to {off:.1e} of the largest diagonal one)")
    return Extraction(params, sources, tuple(warnings), frame, signs, colliders, chassis, wheel_sets)
