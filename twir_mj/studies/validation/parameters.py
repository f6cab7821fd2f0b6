"""Section 1: the compiled MjModel's physical parameters against the Params object.

Also the model's solver and contact settings (ModelFacts) that the report states beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import mujoco
import numpy as np

from twir_mj.plants.mjcf import NAMES, build_model
from twir_mj.plants.mujoco_plant import rest_height
from twir_mj.model.params import Params
from twir_mj.studies.validation.checks import CAUSES, PARAM_ABS_TOL, PARAM_REL_TOL, Check, Matrix

__all__ = ["model_parameters", "check_parameters", "rest_penetration", "ModelFacts", "model_facts"]

_SIDES: tuple[tuple[str, str], ...] = (("L", NAMES.left_wheel), ("R", NAMES.right_wheel))
"""(suffix, wheel body/joint name) of each wheel."""


def _rot(quat: Sequence[float]) -> Matrix:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _inertia_tensor(model: mujoco.MjModel, body_id: int) -> Matrix:
    """Inertia tensor of a body about its CoM, in the body frame [kg·m²], shape (3, 3)."""
    R = _rot(model.body_iquat[body_id])
    return R @ np.diag(model.body_inertia[body_id]) @ R.T


def model_parameters(model: mujoco.MjModel) -> dict[str, float]:
    """The physical parameters a compiled MjModel of the robot actually carries [SI], by name.

    Measured about the points and axes the paper uses: the body's CoM offset from the axle
    midpoint (wheel joint anchors) in the chassis frame, its inertia tensor about that CoM in the
    chassis frame (x forward, y axle, z up), each wheel's inertia about its joint axis (J) and about
    two axes perpendicular to it (K), the wheel CoM offset from the axle, the track width between
    the joint anchors, the collider radius, the joint damping, armature, frictionloss and gravity.
    Per-wheel names end in _L / _R.
    """
    chassis = model.body(NAMES.chassis).id
    out: dict[str, float] = {"M": float(model.body_mass[chassis])}
    anchors = {}
    axes = {}
    for side, name in _SIDES:
        bid = model.body(name).id
        j = model.joint(name)
        if model.body_parentid[bid] != chassis:
            raise ValueError(f"wheel body {model.body(bid).name!r} is not a child of the chassis")
        Rw = _rot(model.body_quat[bid])
        anchors[side] = model.body_pos[bid] + Rw @ model.jnt_pos[j.id]
        axis_w = np.asarray(model.jnt_axis[j.id], dtype=float)
        axes[side] = Rw @ axis_w
        Iw = _inertia_tensor(model, bid)
        a = axis_w / np.linalg.norm(axis_w)
        # Two unit vectors perpendicular to the axis.
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        e1 = np.cross(a, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        out[f"m_{side}"] = float(model.body_mass[bid])
        out[f"J_{side}"] = float(a @ Iw @ a)
        out[f"K1_{side}"] = float(e1 @ Iw @ e1)
        out[f"K2_{side}"] = float(e2 @ Iw @ e2)
        out[f"Ioff_{side}"] = float(max(abs(a @ Iw @ e1), abs(a @ Iw @ e2), abs(e1 @ Iw @ e2)))
        out[f"wheel_com_offset_{side}"] = float(np.linalg.norm(model.body_ipos[bid] - model.jnt_pos[j.id]))
        geom = model.geom(NAMES.wheel_collision(model.body(bid).name))
        dof = j.dofadr[0]
        out[f"r_{side}"] = float(geom.size[0])
        out[f"C_{side}"] = float(model.dof_damping[dof])
        out[f"armature_{side}"] = float(model.dof_armature[dof])
        out[f"frictionloss_{side}"] = float(model.dof_frictionloss[dof])
    mid = 0.5 * (anchors["L"] + anchors["R"])
    span = anchors["L"] - anchors["R"]
    y_axis = [0.0, 1.0, 0.0]
    out["d"] = float(np.linalg.norm(span))
    # Both axles along the chassis y axis, and the track along it too (left wheel at +y).
    out["axis_misalignment"] = float(max(np.linalg.norm(np.cross(axes[s], y_axis)) for s in axes))
    out["track_misalignment"] = float(np.linalg.norm(np.cross(span / out["d"], y_axis)) + (span[1] < 0))
    com = model.body_ipos[chassis] - mid
    out["l"] = float(com[2])
    out["com_horizontal_offset"] = float(math.hypot(com[0], com[1]))
    Ib = _inertia_tensor(model, chassis)
    out["I1"], out["I2"], out["I3"] = (float(Ib[i, i]) for i in range(3))
    out["Ioff_body"] = float(max(abs(Ib[0, 1]), abs(Ib[0, 2]), abs(Ib[1, 2])))
    gravity = model.opt.gravity
    out["g"] = float(-gravity[2])
    out["gravity_horizontal"] = float(math.hypot(gravity[0], gravity[1]))
    for side, name in _SIDES:
        out[f"gear_{side}"] = float(model.actuator_gear[model.actuator(name).id][0])
    return out


def check_parameters(model: mujoco.MjModel, p: Params, case: str = "") -> list[Check]:
    """Every physical quantity of `model` against `p` (see model_parameters); tolerances PARAM_*."""
    got = model_parameters(model)
    cause = CAUSES["parameters"]
    checks: list[Check] = []

    def rel(name: str, key: str, expected: float, unit: str) -> None:
        checks.append(Check("parameters", name, expected, got[key], PARAM_REL_TOL, "rel", unit, cause, case))

    def zero(name: str, key: str, unit: str) -> None:
        checks.append(Check("parameters", name, 0.0, got[key], PARAM_ABS_TOL, "abs", unit, cause, case))

    rel("M (body mass)", "M", p.M, "kg")
    rel("l (CoM above axle)", "l", p.l, "m")
    zero("CoM horizontal offset", "com_horizontal_offset", "m")
    rel("I1 (body roll, about CoM)", "I1", p.I1, "kg·m²")
    rel("I2 (body pitch, about CoM)", "I2", p.I2, "kg·m²")
    rel("I3 (body yaw, about CoM)", "I3", p.I3, "kg·m²")
    zero("body products of inertia", "Ioff_body", "kg·m²")
    rel("d (track width)", "d", p.d, "m")
    zero("track not along chassis y", "track_misalignment", "")
    zero("wheel axes not along y", "axis_misalignment", "")
    for side, _ in _SIDES:
        rel(f"m_{side} (wheel mass)", f"m_{side}", p.m, "kg")
        rel(f"J_{side} (wheel, about axle)", f"J_{side}", p.J, "kg·m²")
        rel(f"K_{side} (wheel, about x)", f"K1_{side}", p.K, "kg·m²")
        rel(f"K_{side} (wheel, about z)", f"K2_{side}", p.K, "kg·m²")
        zero(f"wheel {side} products of inertia", f"Ioff_{side}", "kg·m²")
        zero(f"wheel {side} CoM off the axle", f"wheel_com_offset_{side}", "m")
        rel(f"r_{side} (collider radius)", f"r_{side}", p.r, "m")
        rel(f"C_{side} (axle damping)", f"C_{side}", p.C, "N·m·s/rad")
        zero(f"armature_{side}", f"armature_{side}", "kg·m²")
        zero(f"frictionloss_{side}", f"frictionloss_{side}", "N·m")
        rel(f"gear_{side}", f"gear_{side}", 1.0, "")
    rel("g (gravity)", "g", p.g, "m/s²")
    zero("gravity horizontal", "gravity_horizontal", "m/s²")
    return checks


def rest_penetration(model: mujoco.MjModel, p: Params) -> float:
    """δ [m]: how far the soft wheel contacts sink under the robot's weight at rest."""
    return float(p.r - rest_height(model, p))


@dataclass(frozen=True)
class ModelFacts:
    """The solver and wheel-contact settings of a compiled model, as the report states them."""

    timestep: float  # [s]
    integrator: str
    cone: str
    impratio: float
    noslip_iterations: int
    wheel_collider: str
    condim: int
    priority: int
    friction: tuple[float, ...]  # sliding, torsional, rolling
    solref: tuple[float, ...]  # [s], damping ratio
    solimp: tuple[float, ...]
    rest_penetration: float  # δ [m]
    rolling_radius_rel_deficit: float  # δ/(2r)


def model_facts(p: Params, model: mujoco.MjModel | None = None) -> ModelFacts:
    """ModelFacts of `model` (default build_model(p)) (the left wheel's collider stands for both)."""
    model = build_model(p) if model is None else model
    geom = model.geom(NAMES.wheel_collision(NAMES.left_wheel))
    pen = rest_penetration(model, p)
    return ModelFacts(
        timestep=float(model.opt.timestep),
        integrator=mujoco.mjtIntegrator(model.opt.integrator).name,
        cone=mujoco.mjtCone(model.opt.cone).name,
        impratio=float(model.opt.impratio),
        noslip_iterations=int(model.opt.noslip_iterations),
        wheel_collider=mujoco.mjtGeom(geom.type[0]).name,
        condim=int(geom.condim[0]),
        priority=int(geom.priority[0]),
        friction=tuple(float(v) for v in geom.friction),
        solref=tuple(float(v) for v in geom.solref),
        solimp=tuple(float(v) for v in geom.solimp),
        rest_penetration=pen,
        rolling_radius_rel_deficit=pen / (2 * p.r),
    )
