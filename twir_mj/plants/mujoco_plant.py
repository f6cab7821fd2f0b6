"""The MuJoCo plant: the MJCF robot (models/twir.xml) built for a parameter set, stepped by MuJoCo.

Input torques d(t) and pushes are sampled at the start of every physics step (the timestep in
models/twir.xml). Conditions:
- push(t): data.xfrc_applied on the chassis, a horizontal world-frame force at its CoM.
- set_slope(angle, direction): gravity tilted by `angle` (the floor stays the world's xy plane,
  so θ is measured from the floor normal).
- set_friction(mu): the wheel and floor geoms' sliding friction (MuJoCo takes the larger), and
  that of the explicit contact pairs between them (an imported MJCF's, `plants.mjcf_import`).
- add_payload(mass, height): the chassis' mass, CoM and inertias become plant_api.payload_params';
  on an imported MJCF (own chassis frame, bodies under the chassis) a point mass at `height` above
  the axle is added to the chassis body instead (`_add_point_mass`).

Traction (`contact_forces`): the wheel–floor contact of the last physics step of each control
period, per wheel: normal and |tangential| force [N], read from each wheel's contact sensor
(models/twir.xml: the contact-frame force, the values mj_contactForce gives), and the sliding
speed [m/s] of the wheel's material point at the contact (`sensing.wheel_contacts`, from
the contact-point and wheel frame sensors, position- and velocity-stage: those of the state at the
period's end, t_k, that mj_step1 computes; the velocity is the one the last step's solver left), so
the batched engine (`twir_mj.plants.mujoco_batch`) reads the same numbers from sensordata after the
period. They change nothing of the simulation. Both are read in one call of the C kernel
`_sensordata.contacts` after the period (the contact sensors are acceleration-stage: mj_step1 leaves
the last mj_step2's forces in place), the same kernel the batched engine reads n robots with.
"""

from __future__ import annotations

import hashlib
import logging
import math
from typing import Callable

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.mjcf import DEFAULT_FRICTION, NAMES, build_model
from twir_mj.model.params import Params
from twir_mj.signals.disturbances import no_disturbance, pair_sampler
from twir_mj.plants.api import DisturbanceFn, PushFn, payload_params
from twir_mj.plants.sensing import SensorLayout, StateSensor, contact_index, embed_state, imu_frame
from twir_mj.kernels import _sensordata  # type: ignore[attr-defined]  # the C kernel (kernels/_sensordata.c)
from twir_mj.plants.mujoco_steps import steps, warned
from twir_mj.model.state import NX, S

__all__ = ["SIMULATION_CHANGING_WARNINGS", "MujocoPlant", "rest_height"]

Vector = NDArray[np.float64]

SET_CONST_FIELDS = (
    "body_subtreemass", "body_invweight0", "dof_invweight0", "dof_M0", "dof_length",
    "actuator_acc0", "cam_poscom0", "light_poscom0", "bvh_aabb",
)
"""The model fields `mujoco.mj_setConst` derives from the masses (those it changed for a payload on
this model), restored with the masses by reset()."""

SIMULATION_CHANGING_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)
"""MuJoCo warnings after which the simulation is not the one asked for: a reset state, zeroed
controls, dropped contacts or constraints. Any of them ends the run as diverged."""

_WARNING_INDEX = np.array([int(w) for w in SIMULATION_CHANGING_WARNINGS], dtype=np.intp)
"""SIMULATION_CHANGING_WARNINGS as indices of `data.warning.number` (all counters in one read)."""


_log = logging.getLogger("twir_mj.mujoco")
_last_mujoco_warning: list[str] = [""]


def _on_mujoco_warning(message: str) -> None:
    """MuJoCo's warnings go to the `twir_mj.mujoco` logger instead of stderr and MUJOCO_LOG.TXT;
    a diverged run reports the last one as its reason."""
    _last_mujoco_warning[0] = message.strip()
    _log.info("%s", message.strip())


mujoco.set_mju_user_warning(_on_mujoco_warning)


class MujocoPlant:
    """The MJCF robot (models/twir.xml) in MuJoCo, built for parameter set `params`."""

    def __init__(
        self, params: Params, model: mujoco.MjModel | None = None, *, friction: float = DEFAULT_FRICTION
    ) -> None:
        self.params = params
        self.model = build_model(params, friction=friction) if model is None else model
        self.data = mujoco.MjData(self.model)
        self._warning_counts = self.data.warning.number  # a view of MuJoCo's counters (int32, one per warning)
        self.sensor = StateSensor(self.model, params)
        self.rest_height = _remembered_rest_height(self.model, params)
        self._ctrl_l = int(self.model.actuator(NAMES.left_wheel).id)
        self._ctrl_r = int(self.model.actuator(NAMES.right_wheel).id)
        self._chassis = int(self.model.body(NAMES.chassis).id)
        self._contact_index = contact_index(self.sensor.layout)
        self._contact = np.zeros((2, 3))  # per wheel (L, R): normal, |tangential| [N], sliding speed [m/s]
        self._contact_out = self._contact.reshape(1, 2, 3)  # the same memory, as the kernel's (robots, 2, 3)
        self.imu_enabled = False  # enable_imu(): measure the accelerometer once per period
        self._imu_site = int(self.model.site(NAMES.imu_site).id)
        self._accel = np.zeros(3)
        self._acc6 = np.zeros(6)
        self.diverged = False
        self.failure_reason = ""
        self._nominal_timestep = float(self.model.opt.timestep)
        self._period, self._steps = math.nan, 0
        self._d_src: object = None  # the disturbance that _d_pair samples
        self._d_pair: Callable[[float], tuple[float, float]] = no_disturbance
        self._params0 = params
        self._as_built = {  # what conditions change, restored by reset()
            name: getattr(self.model, name).copy()
            for name in ("body_mass", "body_ipos", "body_inertia", "body_iquat", "geom_friction", "pair_friction",
                         *SET_CONST_FIELDS)
        }
        wheel_geoms = {int(self.model.geom(NAMES.wheel_collision(w)).id) for w in (NAMES.left_wheel, NAMES.right_wheel)}
        floor = int(self.model.geom(NAMES.floor).id)
        self._friction_pairs = [  # explicit wheel–floor contact pairs (none in models/twir.xml)
            k for k in range(self.model.npair)
            if {int(self.model.pair_geom1[k]), int(self.model.pair_geom2[k])} & wheel_geoms
            and floor in (int(self.model.pair_geom1[k]), int(self.model.pair_geom2[k]))
        ]
        # the chassis body is the paper's body (models/twir.xml) or not (an imported MJCF)
        children = [b for b in range(self.model.nbody) if int(self.model.body_parentid[b]) == self._chassis]
        wheel_bodies = {int(self.model.joint(w).bodyid[0]) for w in (NAMES.left_wheel, NAMES.right_wheel)}
        self._paper_chassis = imu_frame(self.model) is None and set(children) == wheel_bodies
        self._gravity0 = self.model.opt.gravity.copy()
        self._pointers = (self.model._address, self.data._address)  # mjModel*, mjData* for the C steps

    _stepwise = False
    """A subclass overrides the per-step hook `_after_step`: the physics steps are taken one at a time."""

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        cls._stepwise = any("_after_step" in vars(k) for k in cls.__mro__[: cls.__mro__.index(MujocoPlant)])

    can_slip = True
    """Wheel–floor contact with friction: the wheels can slip."""
    measures_contact = True
    """contact_forces() reads MuJoCo's contact forces."""
    has_imu = True
    """The MJCF carries an IMU site (accelerometer, gyro) and wheel encoders."""
    steps_physics = True
    """MuJoCo's fixed physics steps; advance() takes d and pushes tabled at them (`inputs`)."""

    def __getstate__(self) -> dict[str, object]:
        """For pickle and deepcopy: everything (MjModel and MjData pickle whole) but the cached
        d(t) sampler, a closure of `disturbances.pair_sampler` that pickle cannot take; the next
        advance() rebuilds it from its disturbance (the same function of t, so the same bits)."""
        state = self.__dict__.copy()
        state["_d_src"], state["_d_pair"] = None, no_disturbance
        del state["_contact_out"], state["_warning_counts"]  # views (of _contact, data): pickle would copy them apart
        del state["_pointers"]  # the addresses of this process's model and data
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._contact_out = self._contact.reshape(1, 2, 3)
        self._warning_counts = self.data.warning.number
        self._pointers = (self.model._address, self.data._address)

    def set_slope(self, angle: float, direction: float = 0.0) -> None:
        """Incline the floor by `angle` [rad], uphill towards world heading `direction` [rad]."""
        g = self.params.g
        self.model.opt.gravity[:] = (
            -g * math.sin(angle) * math.cos(direction),
            -g * math.sin(angle) * math.sin(direction),
            -g * math.cos(angle),
        )
        mujoco.mj_forward(self.model, self.data)  # the bias forces of mj_step1 change with gravity

    def set_friction(self, mu: float) -> None:
        """Wheel–floor sliding friction coefficient, from now on (MuJoCo takes the larger of the pair)."""
        for name in (NAMES.wheel_collision(NAMES.left_wheel), NAMES.wheel_collision(NAMES.right_wheel), NAMES.floor):
            self.model.geom_friction[self.model.geom(name).id, 0] = mu
        for k in self._friction_pairs:  # a pair's friction is its own (both tangential directions)
            self.model.pair_friction[k, :2] = mu
        mujoco.mj_forward(self.model, self.data)  # mj_step1's contacts carry the friction

    def add_payload(self, mass: float, height: float) -> None:
        """Fix a payload to the body from now on (see the module docstring)."""
        p = payload_params(self.params, mass, height)
        b = self._chassis
        if self._paper_chassis:
            self.model.body_mass[b] = p.M
            self.model.body_ipos[b] = (0.0, 0.0, p.l)
            self.model.body_inertia[b] = (p.I1, p.I2, p.I3)
        else:
            self._add_point_mass(mass, height)
        self.params = p
        # the constants MuJoCo derives from the masses (the contacts' regularisation weights
        # body_invweight0/dof_invweight0, …) as a model compiled with this body has them;
        # mj_setConst works in qpos0, so the state is kept aside and put back
        state = np.empty(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        mujoco.mj_getState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_setConst(self.model, self.data)
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self.data)

    def _add_point_mass(self, mass: float, height: float) -> None:
        """Add a point mass [kg] `height` [m] above the axle midpoint (the imu site) to the chassis
        body: its mass, CoM and inertia about the new CoM (parallel-axis theorem, re-diagonalised)."""
        model, b = self.model, self._chassis
        site = model.site(NAMES.imu_site)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, site.quat)
        point = site.pos + rot.reshape(3, 3) @ np.array([0.0, 0.0, height])  # chassis frame [m]
        mujoco.mju_quat2Mat(rot, model.body_iquat[b])
        R = rot.reshape(3, 3)
        m0, c0 = float(model.body_mass[b]), model.body_ipos[b].copy()
        total = m0 + mass
        com = (m0 * c0 + mass * point) / total
        u, v = c0 - com, point - com
        tensor = R @ np.diag(model.body_inertia[b]) @ R.T
        tensor += m0 * (u @ u * np.eye(3) - np.outer(u, u)) + mass * (v @ v * np.eye(3) - np.outer(v, v))
        values, vectors = np.linalg.eigh(tensor)
        if np.linalg.det(vectors) < 0:
            vectors[:, 0] = -vectors[:, 0]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, vectors.ravel())
        model.body_mass[b], model.body_ipos[b] = total, com
        model.body_inertia[b], model.body_iquat[b] = values, quat

    @property
    def timestep(self) -> float:
        """Physics timestep [s]."""
        return float(self.model.opt.timestep)

    @property
    def actuator_ids(self) -> tuple[int, int]:
        """The left and right wheel motors' indices in `data.ctrl`."""
        return self._ctrl_l, self._ctrl_r

    @property
    def chassis_id(self) -> int:
        """The chassis body's index (its row of `data.xfrc_applied` takes the pushes)."""
        return self._chassis

    @property
    def steps_per_period(self) -> int:
        """Physics steps per control period, as the last `physics_steps(duration)` set them (0 before
        the first call)."""
        return self._steps

    @property
    def sensor_layout(self) -> SensorLayout:
        """Where the model's sensors are in `data.sensordata` (`self.sensor.layout`)."""
        return self.sensor.layout

    def reset(self, x0: Vector) -> None:
        """Place the robot at x0 on the plant as built: conditions of an earlier run (slope,
        payload, friction change) are undone."""
        for name, value in self._as_built.items():
            getattr(self.model, name)[:] = value
        self.model.opt.gravity[:] = self._gravity0
        self.params = self._params0
        mujoco.mj_resetData(self.model, self.data)
        _last_mujoco_warning[0] = ""
        self.data.qpos[:], self.data.qvel[:] = embed_state(self.model, self.params, x0, self.rest_height)
        mujoco.mj_forward(self.model, self.data)
        self._measure_contacts()
        if self.imu_enabled:
            self._measure_accel()
        self.sensor.reset(float(x0[S.PSI]))
        self.diverged = False
        self.failure_reason = ""

    def sense(self) -> Vector:
        """Paper state; all NaN once MuJoCo reported a warning that changed the simulation."""
        if self.diverged:
            return np.full(NX, np.nan)
        return self.sensor.read(self.data)

    def position_xy(self) -> Vector:
        return self.sensor.axle_xy(self.data)

    def physics_steps(self, duration: float) -> int:
        """Physics steps in `duration` [s]: the fewest whose length, duration / n, is at most the
        model's timestep (models/twir.xml); the model's timestep is set to that length, so any
        control period is simulated exactly (1 ms: two steps of 0.5 ms, as written)."""
        if duration != self._period:
            n = max(1, math.ceil(duration / self._nominal_timestep * (1 - 1e-12)))
            self.model.opt.timestep = self._nominal_timestep if n * self._nominal_timestep == duration else duration / n
            self._period, self._steps = duration, n
        return self._steps

    def advance(
        self, u: Vector, disturbance: DisturbanceFn, t0: float, duration: float, push: PushFn | None = None,
        inputs: tuple[Vector, Vector | None] | None = None,
    ) -> None:
        """Hold u over [t0, t0 + duration) with d(t) (and the push) at every physics step t0 + i h;
        `inputs`: those already sampled, (steps, 2) d and (steps, 2) push or None (the
        Environment's tables, `sim.tables.BlockTables`: the same values, no call per step)."""
        n = self.physics_steps(duration)
        if inputs is not None and n == len(inputs[0]):
            self._advance_tabled(u, inputs[0], inputs[1])
            return
        # d(t) and the push sampled at the steps t0 + i h, as the tables hold them
        h = self.model.opt.timestep
        if disturbance is not self._d_src:  # d(t) as two floats, bit for bit (built once per object)
            self._d_src, self._d_pair = disturbance, pair_sampler(disturbance)
        d_pair = self._d_pair
        times = [t0 + i * h for i in range(n)]
        d_steps = np.array([d_pair(ti) for ti in times], dtype=np.float64).reshape(n, 2)
        p_steps = None if push is None else np.array([push(ti) for ti in times], dtype=np.float64).reshape(n, 2)
        self._advance_tabled(u, d_steps, p_steps)

    def _advance_tabled(self, u: Vector, d_steps: Vector, p_steps: Vector | None) -> None:
        """advance's steps with d and the push of every step given, (steps, 2) each: step i holds
        ctrl = u + d_i (and xfrc = p_i on the chassis while pushed), then mj_step2 and mj_step1
        (`mujoco_steps.steps`, in C). MuJoCo's control-callback pattern: data holds mj_step1's
        positions, velocities and sensors of the current state (from reset's mj_forward or the
        previous step); the controls are set, mj_step2 finishes the step, mj_step1 prepares the
        next one. Together they are mj_step, and the sensors are valid after the period with no
        extra mj_forward. With the IMU on or a subclass's `_after_step`, the steps are taken one
        at a time so that those run after each mj_step2."""
        pushed = p_steps is not None
        model, data = self.model, self.data
        xfrc = data.xfrc_applied if pushed else None
        n = len(d_steps)
        m_ptr, d_ptr = self._pointers
        if not (self.imu_enabled or self._stepwise):
            try:
                steps(m_ptr, d_ptr, data.ctrl, self._ctrl_l, self._ctrl_r, u, d_steps, xfrc,
                      self._chassis, p_steps, 0, n, True)
            except (TypeError, ValueError, BufferError):  # not contiguous float64 arrays (a list, a view): as arrays
                steps(m_ptr, d_ptr, data.ctrl, self._ctrl_l, self._ctrl_r, *_float_arrays(u, d_steps), xfrc,
                      self._chassis, *_float_arrays(p_steps), 0, n, True)
        else:
            u, d_steps = _float_arrays(u, d_steps)
            (p_steps,) = _float_arrays(p_steps)
            for i in range(n):
                steps(m_ptr, d_ptr, data.ctrl, self._ctrl_l, self._ctrl_r, u, d_steps, xfrc,
                      self._chassis, p_steps, i, 1, False)
                if i == n - 1 and self.imu_enabled:
                    self._measure_accel()
                self._after_step()
                mujoco.mj_step1(model, data)
        self._finish_period(pushed)

    def _finish_period(self, pushed: bool) -> None:
        """The end of advance (either form): the wheels' contact readings, the push released,
        MuJoCo's warnings read, the period hook."""
        self._measure_contacts()
        if pushed:
            self.data.xfrc_applied[self._chassis][:] = 0.0
        # MuJoCo resets the state (bad qpos, qvel, qacc) or zeroes the controls (bad ctrl) and
        # counts a warning: the simulation is no longer the one asked for, so the run has diverged.
        if not self.diverged and warned(self._warning_counts, _WARNING_INDEX):  # the counters, read in C
            w = next(w for w in SIMULATION_CHANGING_WARNINGS if self.data.warning[w].number > 0)
            self.diverged = True
            self.failure_reason = f"MuJoCo: {_last_mujoco_warning[0] or w.name}"
        self._after_period()

    def contact_forces(self) -> Vector:
        """Wheel–floor contact of the last physics step, shape (2, 3): rows left, right wheel;
        columns (plants.api.CONTACT_NORMAL, CONTACT_TANGENTIAL, CONTACT_SLIDING) normal force,
        |tangential| force [N] and the sliding speed of the wheel's material point at the contact
        on the floor [m/s] (zeros: the wheel has no contact)."""
        return self._contact.copy()

    def enable_imu(self) -> None:
        """Measure the accelerometer from now on (`imu_reading`); off by default (it costs an
        mj_rnePostConstraint per period and the paper's runs read the exact state)."""
        self.imu_enabled = True

    def imu_reading(self) -> tuple[Vector, Vector, Vector]:
        """What the robot's own sensors read, without their errors: the IMU site's specific force
        [m/s²] (accelerometer: linear acceleration minus gravity, site frame; from the last physics
        step of the period), its angular velocity [rad/s] (gyro, site frame) and the two wheels'
        hinge angles relative to the chassis [rad] (the encoders' shafts), each shape (3,), (3,), (2,)."""
        sd = self.data.sensordata
        L = self.sensor.layout
        return self._accel.copy(), np.array(sd[L.gyro_values]), np.array([sd[L.phi_l], sd[L.phi_r]])

    def _measure_accel(self) -> None:
        mujoco.mj_rnePostConstraint(self.model, self.data)  # cacc, with the world's at −gravity
        mujoco.mj_objectAcceleration(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._imu_site, self._acc6, 1)
        self._accel[:] = self._acc6[3:]

    def _measure_contacts(self) -> None:
        """The wheels' contact forces and sliding speeds of the current data (after mj_forward or
        a period's last mj_step1), in one call of the C kernel (`sensing.wheel_contacts`' arithmetic):
        the contact sensors (acceleration stage, the last mj_step2's forces, which mj_step1 leaves
        as they are) and the contact-point and frame sensors of the positions and velocities."""
        _sensordata.contacts(self.data.sensordata, None, self._contact_index, self._contact_out)

    def _after_step(self) -> None:
        """Hook called after every physics step (after mj_step2: the new state, with the contacts
        and forces the step computed), before the next mj_step1 (none here)."""

    def _after_period(self) -> None:
        """Hook called at the end of every advance(), with the sensors of the new state (none here)."""


def _float_arrays(*arrays: object) -> tuple[Vector | None, ...]:
    """Each as the C steps take it, a contiguous float64 array (a copy only where it is not one); None stays."""
    return tuple(None if a is None else np.ascontiguousarray(a, dtype=np.float64) for a in arrays)


_REST_HEIGHTS: dict[tuple[bytes, Params], float] = {}
"""rest_height by the model's contents (sha256 of `mj_saveModel`'s bytes: every field) and the
parameters: the same model gives the same bisection, bit for bit, so the runs of a sweep, a batch
or a test session on one robot (each on its own copy of a compiled model) pay its 60 mj_forward
calls once. Bounded: cleared past _REST_HEIGHTS_MAX entries."""
_REST_HEIGHTS_MAX = 4096
_FINGERPRINT_MAX_BYTES = 2 << 20
"""Models larger than this (an imported MJCF's textures and meshes) are not fingerprinted: saving
and hashing them would cost more than the bisection (6 ms)."""


def _remembered_rest_height(model: mujoco.MjModel, params: Params) -> float:
    """rest_height(model, params), remembered by the model's contents (`_REST_HEIGHTS`)."""
    size = mujoco.mj_sizeModel(model)
    if size > _FINGERPRINT_MAX_BYTES:
        return rest_height(model, params)
    buffer = np.empty(size, dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    key = (hashlib.sha256(buffer).digest(), params)
    height = _REST_HEIGHTS.get(key)
    if height is None:
        if len(_REST_HEIGHTS) >= _REST_HEIGHTS_MAX:
            _REST_HEIGHTS.clear()
        height = _REST_HEIGHTS[key] = rest_height(model, params)
    return height


def rest_height(model: mujoco.MjModel, params: Params, iterations: int = 60) -> float:
    """Axle height [m] at which the soft wheel contacts carry the robot's weight (upright, at rest).

    MuJoCo's contacts are soft, so at rest the wheels sink slightly below the floor; starting
    there avoids a drop transient. Found by bisection on the vertical acceleration of the chassis.
    """
    data = mujoco.MjData(model)
    vz = int(model.joint(NAMES.root_joint).dofadr[0]) + 2
    lo, hi = params.r - 0.05 * params.r, params.r + 0.01 * params.r
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        data.qpos[:], data.qvel[:] = embed_state(model, params, np.zeros(NX), mid)
        mujoco.mj_forward(model, data)
        if data.qacc[vz] > 0:  # pushed up: too deep
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
