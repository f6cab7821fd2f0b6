"""A user's MJCF spec made to look like the project's own model (models/twir.xml) to all code, in memory.

`prepare(spec, …)` edits the user's MjSpec (never the file) and compiles it:
- the parts are renamed to `mjcf.NAMES` (chassis body, its free joint "root", the wheel joints and
  bodies, their round colliders, the floor); an element already carrying one of those names is
  renamed `<name>_user`; pairs, excludes, equalities and camera/light targets follow the renames;
- a mirrored wheel joint's axis is negated, so both hinges turn about the paper's +y (left) and a
  positive torque drives forward; the wheels' actuator-force limits are lifted;
- the file's actuators, sensors and keyframes are removed; two torque motors on the wheel joints
  (the paper's inputs) and the project's sensors (models/twir.xml) are added, with an `imu` site
  at the axle midpoint oriented in the paper frame (x forward, y left, z up) and the `track` and
  `side` cameras placed as in models/twir.xml;
- the chassis frame's origin is moved to the axle midpoint (nothing moves: `_recentre`);
- the floor: the file's own upward plane below the axle (the world is shifted so that it lies at
  z = 0, where the project's conditions and drawings expect it), else the project's floor;
- a cylinder wheel collider (the file's tyre) touches the floor through a sphere of its radius at
  its centre (`_sphere_contact`, unless `sphere_contact=False`): the sphere takes the cylinder's
  collision attributes and pairs, the cylinder stays (mass, inertia, drawing) without colliding;
- the wheel–floor sliding friction: wheel colliders, floor and the explicit pairs between them;
- the parameters `params` differing from the extracted ones are written in (`_apply_params`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.model.params import Params
from twir_mj.plants.mjcf import NAMES, ROBOT_XML
from twir_mj.plants.mjcf_extract import Extraction, Parts, extract, inertia_about

__all__ = ["PrepareError", "prepare", "FLOOR_NORMAL_TOL", "CAMERAS", "CONTACT_ATTRIBUTES"]

Vector = NDArray[np.float64]

FLOOR_NORMAL_TOL = 1e-9
"""1 − cos of the largest angle [-] between a plane's normal and +z for it to count as the floor."""
INERTIA_RTOL = 1e-12
"""Relative difference [-] below which a written-in inertia already equals the wanted one."""
CAMERAS = {  # name → (position [m], rotation matrix columns x, y of the image) in the paper frame
    NAMES.track_camera: ((0.9, -1.6, 0.7), (0.87, 0.49, 0.0), (-0.2, 0.36, 0.91)),
    "side": ((0.0, -1.2, 0.25), (1.0, 0.0, 0.0), (0.0, 0.2, 1.0)),
}
"""The cameras of models/twir.xml (mode trackcom), added where the file has none of that name."""
CONTACT_ATTRIBUTES = ("contype", "conaffinity", "condim", "priority", "friction", "solmix", "solref", "solimp",
                      "margin", "gap")
"""What a cylinder wheel collider hands to the sphere that touches the floor for it (`_sphere_contact`)."""


@dataclass
class PrepareError(ValueError):
    """What cannot be written into the model: (key, expected), for ScenarioError."""

    key: str
    expected: str


def _quat(R: Vector) -> Vector:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _rename(spec: mujoco.MjSpec, kind: str, element: object, new: str) -> None:
    """Name `element` (a body, joint, geom, site or camera of `spec`) `new`, references following."""
    old = element.name  # type: ignore[attr-defined]
    if old == new:
        return
    clash = {"body": spec.body, "joint": spec.joint, "geom": spec.geom, "site": spec.site, "camera": spec.camera}[kind](new)
    if clash is not None:
        _rename(spec, kind, clash, f"{new}_user")
    element.name = new  # type: ignore[attr-defined]
    if not old:
        return
    if kind == "geom":
        for p in spec.pairs:
            p.geomname1 = new if p.geomname1 == old else p.geomname1
            p.geomname2 = new if p.geomname2 == old else p.geomname2
    if kind == "body":
        for e in spec.excludes:
            e.bodyname1 = new if e.bodyname1 == old else e.bodyname1
            e.bodyname2 = new if e.bodyname2 == old else e.bodyname2
        for c in list(spec.cameras) + list(spec.lights):
            if c.targetbody == old:
                c.targetbody = new
    objtype = {"body": mujoco.mjtObj.mjOBJ_BODY, "joint": mujoco.mjtObj.mjOBJ_JOINT, "geom": mujoco.mjtObj.mjOBJ_GEOM,
               "site": mujoco.mjtObj.mjOBJ_SITE}.get(kind)
    for eq in spec.equalities:
        if eq.objtype == objtype:
            eq.name1 = new if eq.name1 == old else eq.name1
            eq.name2 = new if eq.name2 == old else eq.name2


def _materialize(spec: mujoco.MjSpec, m0: mujoco.MjModel, bodies: dict[int, object]) -> None:
    """Every body's compiled mass and inertia written into the spec as its explicit inertial, so that
    edits scale what the file's compiler options (inertiafromgeom, settotalmass, …) produced."""
    for b, sb in bodies.items():
        if b == 0:
            continue
        sb.explicitinertial = True  # type: ignore[attr-defined]
        sb.mass = float(m0.body_mass[b])  # type: ignore[attr-defined]
        sb.ipos = m0.body_ipos[b].copy()  # type: ignore[attr-defined]
        sb.iquat = m0.body_iquat[b].copy()  # type: ignore[attr-defined]
        sb.ialt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT  # type: ignore[attr-defined]
        sb.inertia = m0.body_inertia[b].copy()  # type: ignore[attr-defined]
        sb.fullinertia = [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]  # type: ignore[attr-defined]
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO
    spec.compiler.settotalmass = -1.0


def _floor(m0: mujoco.MjModel, data: mujoco.MjData, ex: Extraction) -> int | None:
    """The highest static upward plane below the axle (the file's floor), or None."""
    best, height = None, -np.inf
    for g in range(m0.ngeom):
        if m0.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE or m0.body_weldid[m0.geom_bodyid[g]] != 0:
            continue
        normal = data.geom_xmat[g].reshape(3, 3)[:, 2]
        z = float(data.geom_xpos[g, 2])
        if normal[2] >= 1 - FLOOR_NORMAL_TOL and z < ex.frame.origin[2] and z > height:
            best, height = g, z
    return best


def _shift_world(spec: mujoco.MjSpec, dz: float) -> None:
    """Move everything attached to the world (not inside a frame: the frame moves) by dz [m] in z."""
    w = spec.worldbody
    for group in (w.geoms, w.sites, w.bodies, w.frames, w.cameras, w.lights):
        for el in group:
            if el.frame is None and el.parent.name == w.name:
                el.pos = [el.pos[0], el.pos[1], el.pos[2] + dz]


def _add_floor(spec: mujoco.MjSpec, wheel: object, friction: float) -> object:
    """The project's floor (models/scene.xml): a checker plane at z = 0 and a light, colliding with the wheels."""
    name = "groundplane" if spec.texture("groundplane") is None and spec.material("groundplane") is None else "twir_groundplane"
    tex = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                           mark=mujoco.mjtMark.mjMARK_EDGE, rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3],
                           markrgb=[0.8, 0.8, 0.8], width=300, height=300)
    mat = spec.add_material(name=name, texrepeat=[5, 5], texuniform=True, reflectance=0.1)
    textures = list(mat.textures)
    textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    mat.textures = textures
    floor = spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], material=name,
                                    friction=[friction, 0.005, 0.0001])
    floor.contype = int(wheel.conaffinity) or 1  # type: ignore[attr-defined]
    floor.conaffinity = int(wheel.contype) or 1  # type: ignore[attr-defined]
    if not list(spec.lights):
        spec.worldbody.add_light(name="sun", pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    return floor


def _sphere_contact(spec: mujoco.MjSpec, m0: mujoco.MjModel, g: int, cylinder: object, name: str) -> object:
    """A sphere of the cylinder geom `g`'s radius at its centre, in its body, that touches the floor
    instead of it, named `name`: it takes the cylinder's CONTACT_ATTRIBUTES and its explicit pairs;
    the cylinder stops colliding and keeps everything else (its mass and inertia are already the
    body's explicit inertial, `_materialize`; the sphere adds none). Hidden (group 3), as
    models/twir.xml's wheel colliders are. Why: docs/mjcf_import.md (a cylinder's rim contacts)."""
    body = cylinder.parent  # type: ignore[attr-defined]
    sphere = body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[float(m0.geom_size[g, 0]), 0.0, 0.0],
                           pos=m0.geom_pos[g].copy(), group=3, rgba=[0.5, 0.5, 0.5, 0.3])
    sphere.mass, sphere.density = 0.0, 0.0
    for attribute in CONTACT_ATTRIBUTES:
        value = getattr(cylinder, attribute)
        setattr(sphere, attribute, value.copy() if hasattr(value, "copy") else value)
    _rename(spec, "geom", sphere, name)  # a clash (the cylinder itself, say) becomes <name>_user, pairs following
    for p in spec.pairs:
        p.geomname1 = name if p.geomname1 == cylinder.name else p.geomname1  # type: ignore[attr-defined]
        p.geomname2 = name if p.geomname2 == cylinder.name else p.geomname2  # type: ignore[attr-defined]
    cylinder.contype = cylinder.conaffinity = 0  # type: ignore[attr-defined]
    return sphere


def _add_motors_and_sensors(spec: mujoco.MjSpec) -> None:
    for el in list(spec.actuators) + list(spec.sensors) + list(spec.keys):
        spec.delete(el)
    for wheel in (NAMES.left_wheel, NAMES.right_wheel):
        act = spec.add_actuator(name=wheel, target=wheel, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        act.gear = [1.0, 0, 0, 0, 0, 0]
        act.ctrllimited = act.forcelimited = act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for s in mujoco.MjSpec.from_file(str(ROBOT_XML)).sensors:  # the project's, as models/twir.xml has them
        spec.add_sensor(name=s.name, type=s.type, objtype=s.objtype, objname=s.objname, reftype=s.reftype,
                        refname=s.refname, intprm=list(s.intprm))


def _recentre(chassis: object, offset: Vector, R_b: Vector) -> None:
    """Move the chassis frame's origin by `offset` [m] (chassis frame) without moving anything: the
    body by R_b·offset, its children and inertial by −offset. With the origin at the axle midpoint
    the free joint integrates the paper's point, as models/twir.xml's does (an origin elsewhere
    changes the discretisation error of the position, O(h) over a run)."""
    body = chassis  # an MjsBody whose parent is the world, not inside a frame (its pos is world)
    for group in (body.geoms, body.sites, body.bodies, body.frames, body.cameras, body.lights):  # type: ignore[attr-defined]
        for el in group:
            if el.frame is not None:
                continue  # its frame moves
            el.pos = np.asarray(el.pos) - offset
            fromto = getattr(el, "fromto", None)
            if fromto is not None and not np.isnan(fromto[0]):
                el.fromto = np.asarray(fromto) - np.concatenate([offset, offset])
    body.ipos = np.asarray(body.ipos) - offset  # type: ignore[attr-defined]
    body.pos = np.asarray(body.pos) + R_b @ offset  # type: ignore[attr-defined]


def _place_sites_and_cameras(spec: mujoco.MjSpec, chassis: object, R_b: Vector, p_b: Vector, ex: Extraction) -> None:
    """The imu site (axle midpoint, paper frame), the com site and the cameras, in the chassis frame."""
    P, a = ex.frame.axes, ex.frame.origin
    in_body = R_b.T @ P  # the paper frame's axes in the chassis frame
    site = chassis.add_site(pos=R_b.T @ (a - p_b), quat=_quat(in_body), size=[0.005, 0, 0])  # type: ignore[attr-defined]
    _rename(spec, "site", site, NAMES.imu_site)
    com = chassis.add_site(pos=R_b.T @ (a + P @ [0.0, 0.0, ex.params.l] - p_b), quat=_quat(in_body), size=[0.005, 0, 0])  # type: ignore[attr-defined]
    _rename(spec, "site", com, NAMES.com_site)
    for name, (pos, xaxis, yaxis) in CAMERAS.items():
        if spec.camera(name) is not None:
            continue
        x = np.array(xaxis) / np.linalg.norm(xaxis)
        y = np.array(yaxis) - (np.array(yaxis) @ x) * x
        y /= np.linalg.norm(y)
        cam = np.column_stack([x, y, np.cross(x, y)])
        chassis.add_camera(name=name, pos=R_b.T @ (a + P @ np.array(pos) - p_b), quat=_quat(in_body @ cam),  # type: ignore[attr-defined]
                           mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM)


def _add_inertia(body: object, R_body: Vector, R_iner: Vector, delta_world: Vector, key: str) -> None:
    """Add the world-frame tensor `delta_world` [kg·m²] to a body's inertia (re-diagonalised)."""
    world = R_iner @ np.diag(body.inertia) @ R_iner.T + delta_world  # type: ignore[attr-defined]
    local = R_body.T @ world @ R_body
    values, vectors = np.linalg.eigh(0.5 * (local + local.T))
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    if values.min() <= 0 or 2 * values.max() > values.sum() * (1 + 1e-12):
        raise PrepareError(key, f"the perturbed inertia {values.tolist()} kg·m² of body {body.name!r} is not physical "  # type: ignore[attr-defined]
                           "(expected positive principal moments obeying the triangle inequality)")
    body.inertia, body.iquat = values, _quat(vectors)  # type: ignore[attr-defined]


def _apply_params(spec: mujoco.MjSpec, m0: mujoco.MjModel, parts: Parts, ex: Extraction, want: Params,
                  bodies: dict[int, object], colliders: tuple[object, object], joints: tuple[object, object]) -> mujoco.MjModel:
    """Write `want` into the spec where it differs from the extracted `ex.params` and compile.

    M, m: the chassis' (wheels') subtree masses and body inertias scaled by M'/M (m'/m); l: every
    chassis body's CoM moved by Δl along the paper's z; d: the wheel bodies moved by ±Δd/2 along y;
    r: the wheel colliders' radius; C: the joints' damping; g: the gravity; then I1, I2, I3 (J, K)
    made what `want` says by a correction of the chassis (each wheel's) main body inertia."""
    have = ex.params
    data = mujoco.MjData(m0)
    mujoco.mj_kinematics(m0, data)
    P = ex.frame.axes
    sM, sm = want.M / have.M, want.m / have.m
    for group, s in ((ex.chassis_bodies, sM), (ex.wheel_bodies[0] + ex.wheel_bodies[1], sm)):
        if s != 1.0:
            for b in group:
                bodies[b].mass = bodies[b].mass * s  # type: ignore[attr-defined]
                bodies[b].inertia = np.asarray(bodies[b].inertia) * s  # type: ignore[attr-defined]
    if want.l != have.l:
        for b in ex.chassis_bodies:
            bodies[b].ipos = np.asarray(bodies[b].ipos) + data.xmat[b].reshape(3, 3).T @ (P[:, 2] * (want.l - have.l))  # type: ignore[attr-defined]
    if want.d != have.d:
        for side, j in ((1.0, parts.left), (-1.0, parts.right)):
            b = int(m0.jnt_bodyid[j])
            parent = data.xmat[m0.body_parentid[b]].reshape(3, 3)
            bodies[b].pos = np.asarray(bodies[b].pos) + parent.T @ (P[:, 1] * side * (want.d - have.d) / 2)  # type: ignore[attr-defined]
    if want.r != have.r:
        for geom in colliders:
            geom.size = [want.r, *list(geom.size)[1:]]  # type: ignore[attr-defined]
    if want.C != have.C:
        for joint in joints:
            joint.damping = [want.C, *list(joint.damping)[1:]]  # type: ignore[attr-defined]
    if want.g != have.g:
        spec.option.gravity = [0.0, 0.0, -want.g]
    model = spec.compile()
    got = extract(model, parts)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    corrections = []
    Ic = np.diag([want.I1 - got.params.I1, want.I2 - got.params.I2, want.I3 - got.params.I3])
    corrections.append((parts.chassis, Ic, "I1"))
    for j, g, wheel in zip((parts.left, parts.right), got.colliders, got.wheel_bodies):
        b = int(model.jnt_bodyid[j])
        Iw = P.T @ inertia_about(model, data, wheel, data.geom_xpos[g]) @ P
        armature = float(model.dof_armature[model.jnt_dofadr[j]])
        dK = want.K - Iw[2, 2]
        corrections.append((b, np.diag([dK, want.J - armature - Iw[1, 1], dK]), "J"))
    changed = False
    for b, delta, key in corrections:
        scale = max(want.I1, want.I2, want.I3) if key == "I1" else max(want.J, want.K)
        if np.max(np.abs(delta)) > INERTIA_RTOL * scale:
            _add_inertia(bodies[b], data.xmat[b].reshape(3, 3), data.ximat[b].reshape(3, 3), P @ delta @ P.T, key)
            changed = True
    return spec.compile() if changed else model


def prepare(spec: mujoco.MjSpec, m0: mujoco.MjModel, parts: Parts, ex: Extraction, params: Params,
            friction: float, sphere_contact: bool = True) -> mujoco.MjModel:
    """Edit `spec` (compiled as `m0`, read as `ex`) as the module docstring says and compile it.
    sphere_contact: cylinder wheel colliders touch the floor through a same-radius sphere.

    Raises PrepareError for parameters that cannot be written in; MuJoCo's own errors propagate."""
    data = mujoco.MjData(m0)
    mujoco.mj_kinematics(m0, data)
    bodies = {int(b.id): b for b in spec.bodies}
    joints = {int(j.id): j for j in spec.joints}
    geoms = {int(g.id): g for g in spec.geoms}
    floor_id = _floor(m0, data, ex)
    floor_z = float(data.geom_xpos[floor_id, 2]) if floor_id is not None else 0.0
    _materialize(spec, m0, bodies)
    chassis = bodies[parts.chassis]
    root = joints[int(m0.body_jntadr[parts.chassis])]
    wheel_joints = (joints[parts.left], joints[parts.right])
    colliders = (geoms[ex.colliders[0]], geoms[ex.colliders[1]])
    if sphere_contact:
        colliders = tuple(  # type: ignore[assignment]
            _sphere_contact(spec, m0, g, geoms[g], NAMES.wheel_collision(name))
            if m0.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER else geoms[g]
            for g, name in zip(ex.colliders, (NAMES.left_wheel, NAMES.right_wheel)))
    _rename(spec, "body", chassis, NAMES.chassis)
    _rename(spec, "joint", root, NAMES.root_joint)
    for name, j, jid, g, sign in zip((NAMES.left_wheel, NAMES.right_wheel), wheel_joints, (parts.left, parts.right),
                                     colliders, ex.signs):  # ids of m0 (a spec element's .id lapses as it is edited)
        _rename(spec, "joint", j, name)
        _rename(spec, "body", bodies[int(m0.jnt_bodyid[jid])], name)
        _rename(spec, "geom", g, NAMES.wheel_collision(name))
        if sign < 0:
            j.axis = -np.asarray(j.axis)
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    _add_motors_and_sensors(spec)
    R_b, p_b = data.xmat[parts.chassis].reshape(3, 3), data.xpos[parts.chassis].copy()
    offset = R_b.T @ (ex.frame.origin - p_b)
    if chassis.frame is None and offset.any():
        _recentre(chassis, offset, R_b)
        p_b = p_b + R_b @ offset
    _place_sites_and_cameras(spec, chassis, R_b, p_b, ex)
    if floor_id is None:
        floor = _add_floor(spec, colliders[0], friction)
    else:
        floor = geoms[floor_id]
        if floor_z != 0.0:
            _shift_world(spec, -floor_z)
    _rename(spec, "geom", floor, NAMES.floor)
    for g in (*colliders, floor):
        g.friction = [friction, *list(g.friction)[1:]]  # type: ignore[attr-defined]
    wheel_names = {NAMES.wheel_collision(NAMES.left_wheel), NAMES.wheel_collision(NAMES.right_wheel)}
    for pair in spec.pairs:
        if {pair.geomname1, pair.geomname2} & wheel_names and NAMES.floor in (pair.geomname1, pair.geomname2):
            pair.friction = [friction, friction, *list(pair.friction)[2:]]
    if params == ex.params:
        return spec.compile()
    return _apply_params(spec, m0, parts, ex, params, bodies, colliders, wheel_joints)
