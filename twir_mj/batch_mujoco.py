"""The MuJoCo plant for n robots at once: one MjData per robot, stepped on a small thread pool.

`MujocoBatch` takes n `MujocoPlant`s (reset, with `physics_steps` set) and advances a subset of
them by one control period, each with the call sequence of `MujocoPlant.advance`: for each
physics step i of the period the controls u + d(t0 + i h) (and the push, on the chassis'
xfrc_applied) are written, mj_step2 finishes the step, the wheel contacts are measured after the
last one, and mj_step1 prepares the next; afterwards the simulation-changing warnings are checked
(`mujoco_plant.SIMULATION_CHANGING_WARNINGS`). mj_step1/mj_step2 release the GIL, so the robots'
physics run on `threads` threads (the calling one included) while each keeps its own MjData and
warm start, and so its single run's trajectory bit for bit.

The paper state is then read for all robots together from a copy of their sensordata
(`sense`: `sensing.StateSensor.read`'s arithmetic on (m,) arrays, atan2 and asin from math, the
heading unwrapped from each robot's last reading), and the wheel contact forces as
`MujocoPlant._measure_contacts` (with the elliptic cone of models/twir.xml, mj_contactForce copies
efc_force; any other cone calls it). A robot whose MuJoCo warned is returned by `advance`: the
caller re-runs it alone, where the plant says why (its reason in summary.json).
"""

from __future__ import annotations

import math
from concurrent.futures import Future, ThreadPoolExecutor

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.batch_signals import cos, sin
from twir_mj.mjcf import NAMES
from twir_mj.mujoco_plant import SIMULATION_CHANGING_WARNINGS, MujocoPlant
from twir_mj.state import NU, NX, S

__all__ = ["MujocoBatch"]

Array = NDArray[np.float64]
Rows = NDArray[np.intp]

_CHANGING_LIST = [int(w) for w in SIMULATION_CHANGING_WARNINGS]


class _SensorLayout:
    """Addresses in sensordata of what `sensing.StateSensor` reads (models/twir.xml's sensors)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        def adr(name: str) -> int:
            return int(model.sensor(name).adr[0])

        self.quat = adr(NAMES.quat_sensor)
        self.gyro = adr(NAMES.gyro_sensor)
        self.axle = adr(NAMES.axle_pos_sensor)
        self.phi_l, self.phi_r = adr(NAMES.left_angle_sensor), adr(NAMES.right_angle_sensor)
        self.dphi_l, self.dphi_r = adr(NAMES.left_speed_sensor), adr(NAMES.right_speed_sensor)
        self.key = (self.quat, self.gyro, self.axle, self.phi_l, self.phi_r, self.dphi_l, self.dphi_r, model.nsensordata)


class MujocoBatch:
    """n MuJoCo robots (module docstring), stepped on `threads` threads (1: the calling one only)."""

    def __init__(self, plants: list[MujocoPlant], threads: int = 2) -> None:
        self.plants = plants
        self.n = len(plants)
        self.models = [p.model for p in plants]
        self.datas = [p.data for p in plants]
        self.ctrls = [d.ctrl for d in self.datas]  # live views, made once
        self.xfrcs = [d.xfrc_applied[p._chassis] for p, d in zip(plants, self.datas)]
        self.sensordata = [d.sensordata for d in self.datas]
        self.warnings = [d.warning.number for d in self.datas]
        self.ctrl_ids = [(p._ctrl_l, p._ctrl_r) for p in plants]
        # ctrl[:] = (u + d) in one write where the wheels are the model's only actuators, in order
        self.ctrl_pair = [ids == (0, 1) and m.nu == NU for ids, m in zip(self.ctrl_ids, self.models)]
        self.wheel_geoms = [p._wheel_geoms for p in plants]
        self.elliptic = [int(m.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC) for m in self.models]
        self.substeps = np.array([p._steps for p in plants], dtype=np.intp)
        layouts = {_SensorLayout(m).key for m in self.models}
        if len(layouts) != 1:
            raise ValueError("the robots' models have different sensor layouts")
        self.layout = _SensorLayout(self.models[0])
        self.radius = np.array([p.params.r for p in plants])
        self.sd = np.zeros((self.n, self.models[0].nsensordata))  # sensordata after the last period
        self.contact = np.zeros((self.n, 2, 2))  # per wheel (L, R): normal, |tangential| [N]
        for i, p in enumerate(plants):
            self.sd[i] = self.sensordata[i]
            self.contact[i] = p.contact_forces()
        self.threads = max(1, int(threads))
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None

    def close(self) -> None:
        """Stop the thread pool."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    # ------------------------------------------------------------------------------------------
    def _measure_contacts(self, i: int) -> None:
        """Robot i's wheel–floor contact forces of the current data (after mj_step2), as
        `MujocoPlant._measure_contacts`."""
        if not self.elliptic[i]:
            p = self.plants[i]
            p._measure_contacts()
            self.contact[i] = p._contact
            return
        d = self.datas[i]
        gl, gr = self.wheel_geoms[i]
        con = d.contact
        efc = d.efc_force.tolist()
        f = [[0.0, 0.0], [0.0, 0.0]]  # the same sums as on MujocoPlant's zeroed array, on floats
        for (g1, g2), adr, dim in zip(con.geom.tolist(), con.efc_address.tolist(), con.dim.tolist()):
            w = 0 if gl in (g1, g2) else 1 if gr in (g1, g2) else -1
            if w < 0 or adr < 0:
                continue
            # mj_contactForce with an elliptic cone: the contact-frame force is efc_force[adr:adr+dim]
            f[w][0] += efc[adr]
            f[w][1] += math.hypot(efc[adr + 1] if dim > 1 else 0.0, efc[adr + 2] if dim > 2 else 0.0)
        self.contact[i] = f

    def _work(self, rows: list[int], cmd: Array, push: Array | None, pushed: list[bool], out: list[int]) -> None:
        """Advance robots `rows` (positions j in the call's arrays, robot ids) by one period."""
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for j, i in rows:
            m, d, ctrl = self.models[i], self.datas[i], self.ctrls[i]
            cl, cr = self.ctrl_ids[i]
            n = int(self.substeps[i])
            c = cmd[j]
            xfrc = self.xfrcs[i] if pushed[j] else None
            pair = self.ctrl_pair[i]
            for s in range(n):
                if pair:
                    ctrl[:] = c[s]
                else:
                    ctrl[cl] = c[s, 0]
                    ctrl[cr] = c[s, 1]
                if xfrc is not None:
                    xfrc[:2] = push[j, s]  # type: ignore[index]
                step2(m, d)
                if s == n - 1:
                    self._measure_contacts(i)
                step1(m, d)
            if xfrc is not None:
                xfrc[:] = 0.0
            counts = self.warnings[i].tolist()
            if any(counts) and any(counts[w] for w in _CHANGING_LIST):
                out.append(i)
            self.sd[i] = self.sensordata[i]

    def advance(self, rows: Rows, cmd: Array, push: Array | None, pushed: NDArray[np.bool_]) -> list[int]:
        """One control period of robots `rows` (m,): cmd (m, substeps, 2) the wheel controls
        u + d(t0 + i h) [N·m] per physics step, push None or (m, substeps, 2) the pushes [N] of
        the robots `pushed` (m,). Returns the robots whose MuJoCo reported a simulation-changing
        warning (sorted)."""
        work = list(zip(range(len(rows)), rows.tolist()))
        flags = pushed.tolist()
        parts = [work[t :: self.threads] for t in range(self.threads)]
        outs: list[list[int]] = [[] for _ in parts]
        futures: list[Future[None]] = []
        if self._pool is not None:
            futures = [self._pool.submit(self._work, parts[t], cmd, push, flags, outs[t]) for t in range(1, len(parts))]
        self._work(parts[0], cmd, push, flags, outs[0])
        for f in futures:
            f.result()
        return sorted(i for o in outs for i in o)

    # ------------------------------------------------------------------------------------------
    def sense(self, rows: Rows | slice, psi_prev: Array) -> tuple[Array, Array]:
        """Paper states (m, 6) and axle positions (m, 2) [m] of robots `rows` from their
        sensordata, the heading unwrapped from psi_prev (m,) [rad] (`StateSensor.read`)."""
        L = self.layout
        sd = self.sd[rows]
        w, x, y, z = (sd[:, L.quat + q] for q in range(4))
        yb0, yb1, yb2 = 2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)
        zb0, zb1, zb2 = 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)
        atan2, asin = math.atan2, math.asin
        psi_raw = np.array([atan2(-a, b) for a, b in zip(yb0.tolist(), yb1.tolist())])
        roll = np.array([asin(max(-1.0, min(1.0, v))) for v in yb2.tolist()])
        forward = cos(psi_raw) * zb0 + sin(psi_raw) * zb1
        theta = np.array([atan2(a, b) for a, b in zip((cos(roll) * forward).tolist(), zb2.tolist())])
        psi = psi_prev + (np.remainder(psi_raw - psi_prev + math.pi, 2 * math.pi) - math.pi)  # sensing.wrap_angle
        wx, wy, wz = sd[:, L.gyro], sd[:, L.gyro + 1], sd[:, L.gyro + 2]
        ct, st = cos(theta), sin(theta)
        dpsi = (ct * wz - st * wx) / cos(roll)
        dtheta = wy - dpsi * sin(roll)
        phi = 0.5 * (sd[:, L.phi_l] + sd[:, L.phi_r])
        dphi = 0.5 * (sd[:, L.dphi_l] + sd[:, L.dphi_r])
        r = self.radius[rows]
        out = np.empty((sd.shape[0], NX))
        out[:, S.X] = r * (phi + theta)
        out[:, S.THETA] = theta
        out[:, S.PSI] = psi
        out[:, S.DX] = r * (dphi + dtheta)
        out[:, S.DTHETA] = dtheta
        out[:, S.DPSI] = dpsi
        return out, sd[:, L.axle : L.axle + NU].copy()
