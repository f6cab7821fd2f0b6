"""The C sensordata kernel (`twir_mj.kernels._sensordata`, twir_mj/kernels/_sensordata.c) against the
arithmetic it replaced, written out below on Python floats: the same bits, for one robot and n.

The references are the paper state's formulas of `sensing.StateSensor.read` (the quaternion's body
axes, atan2/asin from `math`, the heading wrapped with Python's `%`) and the wheels' contact readings
(math.hypot, math.sqrt of the sliding speed's square): the kernel was written to give exactly these
floats, so every golden log stays as it was (tests/test_log_digests.py holds that for the runs).
Inputs are random sensordata rows, with quaternions both unit and not (the clamp of asin's argument),
NaNs, signed zeros and contacts both present and absent.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.model.params import PAPER
from twir_mj.model.state import NX, S
from twir_mj.kernels import _sensordata  # type: ignore[attr-defined]
from twir_mj.plants.api import CONTACT_NORMAL, CONTACT_SLIDING, CONTACT_TANGENTIAL
from twir_mj.plants.mujoco_plant import MujocoPlant
from twir_mj.plants.sensing import SensorLayout, contact_index, heading_roll_pitch, state_index, wheel_contacts

N_ROBOTS = 64
PLANT = MujocoPlant(PAPER)
LAYOUT: SensorLayout = PLANT.sensor_layout


def _reference_state(sd: list[float], L: SensorLayout, r: float, psi_last: float) -> list[float]:
    """StateSensor.read as it was written on Python floats (before the kernel)."""
    w, x, y, z = sd[L.quat : L.quat + 4]
    yb = (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x))
    zb = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    psi_raw = math.atan2(-yb[0], yb[1])
    roll = math.asin(max(-1.0, min(1.0, yb[2])))
    forward = math.cos(psi_raw) * zb[0] + math.sin(psi_raw) * zb[1]
    theta = math.atan2(math.cos(roll) * forward, zb[2])
    psi = psi_last + ((psi_raw - psi_last + math.pi) % (2 * math.pi) - math.pi)
    wx, wy, wz = sd[L.gyro], sd[L.gyro + 1], sd[L.gyro + 2]
    ct, st = math.cos(theta), math.sin(theta)
    dpsi = (ct * wz - st * wx) / math.cos(roll)
    dtheta = wy - dpsi * math.sin(roll)
    phi = 0.5 * (sd[L.phi_l] + sd[L.phi_r])
    dphi = 0.5 * (sd[L.dphi_l] + sd[L.dphi_r])
    out = [0.0] * NX
    out[S.X], out[S.THETA], out[S.PSI] = r * (phi + theta), theta, psi
    out[S.DX], out[S.DTHETA], out[S.DPSI] = r * (dphi + dtheta), dtheta, dpsi
    return out


def _reference_contacts(sd: list[float], L: SensorLayout) -> list[list[float]]:
    """MujocoPlant's contact readings as they were written on Python floats (before the kernel)."""
    rows = []
    for w in range(2):
        f = L.contact[w]
        p, g, v, o = L.contact_point[w], L.wheel_centre[w], L.wheel_linvel[w], L.wheel_angvel[w]
        rx, ry, rz = sd[p] - sd[g], sd[p + 1] - sd[g + 1], sd[p + 2] - sd[g + 2]
        ox, oy, oz = sd[o], sd[o + 1], sd[o + 2]
        nx, ny, nz = sd[p + 3], sd[p + 4], sd[p + 5]
        cx = sd[v] + (oy * rz - oz * ry)
        cy = sd[v + 1] + (oz * rx - ox * rz)
        cz = sd[v + 2] + (ox * ry - oy * rx)
        vn = cx * nx + cy * ny + cz * nz
        found = nx * nx + ny * ny + nz * nz
        tx, ty, tz = cx - vn * nx, cy - vn * ny, cz - vn * nz
        row = [0.0] * 3
        row[CONTACT_NORMAL] = 0.0 + sd[f]
        row[CONTACT_TANGENTIAL] = 0.0 + math.hypot(sd[f + 1], sd[f + 2])
        row[CONTACT_SLIDING] = math.sqrt((tx * tx + ty * ty + tz * tz) * found)
        rows.append(row)
    return rows


def _random_rows(seed: int, n: int = N_ROBOTS) -> np.ndarray:
    """n random sensordata rows: random quaternions (unit for most, scaled for some, so that asin's
    argument leaves [−1, 1]), values across magnitudes, a contact on some wheels, NaNs and −0."""
    rng = np.random.default_rng(seed)
    sd = rng.standard_normal((n, LAYOUT.nsensordata)) * 10.0 ** rng.integers(-6, 3, (n, LAYOUT.nsensordata))
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[: n // 8] *= 1.3  # not unit: |2(yz + wx)| may pass 1
    sd[:, LAYOUT.quat : LAYOUT.quat + 4] = q
    for w in range(2):
        p = LAYOUT.contact_point[w]
        normal = rng.standard_normal((n, 3))
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        normal[rng.random(n) < 0.3] = 0.0  # no contact: the sensor's normal is zero
        sd[:, p + 3 : p + 6] = normal
    if n > 4:
        sd[1, LAYOUT.gyro] = np.nan
        sd[2, LAYOUT.quat] = np.nan
        sd[3, LAYOUT.contact[0] + 1] = np.nan
        sd[4, LAYOUT.contact[1]] = -0.0
    return sd


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def test_the_kernel_writes_the_layouts_the_package_reads():
    assert (_sensordata.NORMAL, _sensordata.TANGENTIAL, _sensordata.SLIDING) == (
        CONTACT_NORMAL, CONTACT_TANGENTIAL, CONTACT_SLIDING)
    assert (_sensordata.X, _sensordata.THETA, _sensordata.PSI, _sensordata.DX, _sensordata.DTHETA, _sensordata.DPSI) == (
        S.X, S.THETA, S.PSI, S.DX, S.DTHETA, S.DPSI)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sense_gives_the_python_arithmetic_bit_for_bit(seed):
    sd = _random_rows(seed)
    rng = np.random.default_rng(100 + seed)
    radius = 0.05 + 0.1 * rng.random(N_ROBOTS)
    psi_last = rng.uniform(-20.0, 20.0, N_ROBOTS)  # many turns unwrapped
    psi = psi_last.copy()
    x, xy = np.empty((N_ROBOTS, NX)), np.empty((N_ROBOTS, 2))
    _sensordata.sense(sd, None, state_index(LAYOUT), radius, psi, x, xy)
    want = np.array([_reference_state(row, LAYOUT, r, p) for row, r, p in zip(sd.tolist(), radius.tolist(), psi_last.tolist())])
    assert np.array_equal(_bits(x), _bits(want))
    assert np.array_equal(_bits(psi), _bits(want[:, S.PSI]))
    assert np.array_equal(xy, sd[:, LAYOUT.axle : LAYOUT.axle + 2])
    assert np.isnan(x[1, S.DPSI]) and np.isnan(x[2, S.THETA])  # a NaN gyro or quaternion reads NaN
    assert np.any(np.abs(2 * (sd[: N_ROBOTS // 8, LAYOUT.quat + 2] * sd[: N_ROBOTS // 8, LAYOUT.quat + 3]
                              + sd[: N_ROBOTS // 8, LAYOUT.quat] * sd[: N_ROBOTS // 8, LAYOUT.quat + 1])) > 1)  # the clamp ran


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_contacts_give_the_python_arithmetic_bit_for_bit(seed):
    sd = _random_rows(seed)
    out = np.empty((N_ROBOTS, 2, 3))
    _sensordata.contacts(sd, None, contact_index(LAYOUT), out)
    want = np.array([_reference_contacts(row, LAYOUT) for row in sd.tolist()])
    assert np.array_equal(_bits(out), _bits(want))
    assert np.isnan(out[3, 0, CONTACT_TANGENTIAL])
    assert math.copysign(1.0, out[4, 1, CONTACT_NORMAL]) == 1.0  # −0 reads +0
    no_contact = np.all(sd[:, [LAYOUT.contact_point[0] + k for k in (3, 4, 5)]] == 0.0, axis=1)
    assert no_contact.any() and np.all(out[no_contact, 0, CONTACT_SLIDING] == 0.0)


def test_one_robots_row_and_a_subset_of_rows_read_as_the_whole():
    sd = _random_rows(7)
    whole_x, whole_c = np.empty((N_ROBOTS, NX)), np.empty((N_ROBOTS, 2, 3))
    radius, psi = np.full(N_ROBOTS, 0.1), np.zeros(N_ROBOTS)
    _sensordata.sense(sd, None, state_index(LAYOUT), radius, psi, whole_x, np.empty((N_ROBOTS, 2)))
    _sensordata.contacts(sd, None, contact_index(LAYOUT), whole_c)
    rows = np.array([0, 5, 6, 40, 63], dtype=np.intp)
    x, c, psi = np.full((N_ROBOTS, NX), -7.0), np.full((N_ROBOTS, 2, 3), -7.0), np.zeros(N_ROBOTS)
    _sensordata.sense(sd, rows, state_index(LAYOUT), radius, psi, x, np.empty((N_ROBOTS, 2)))
    _sensordata.contacts(sd, rows, contact_index(LAYOUT), c)
    others = np.setdiff1d(np.arange(N_ROBOTS), rows)
    assert np.array_equal(_bits(x[rows]), _bits(whole_x[rows])) and np.all(x[others] == -7.0)
    assert np.array_equal(_bits(c[rows]), _bits(whole_c[rows])) and np.all(c[others] == -7.0)
    for i in rows.tolist():  # one robot's 1-D sensordata, as MujocoPlant reads it
        assert np.array_equal(_bits(wheel_contacts(sd[i], LAYOUT)), _bits(whole_c[i]))
    strided = np.asfortranarray(sd)  # MuJoCo's batch rows or a transposed copy: any strides
    x2 = np.empty((N_ROBOTS, NX))
    _sensordata.sense(strided, None, state_index(LAYOUT), radius, np.zeros(N_ROBOTS), x2, np.empty((N_ROBOTS, 2)))
    assert np.array_equal(_bits(x2), _bits(whole_x))


def test_heading_roll_pitch_is_the_kernels():
    rng = np.random.default_rng(3)
    for q in rng.standard_normal((200, 4)):
        q = q / np.linalg.norm(q)
        sd = np.zeros(LAYOUT.nsensordata)
        sd[LAYOUT.quat : LAYOUT.quat + 4] = q
        x = np.empty((1, NX))
        _sensordata.sense(sd, None, state_index(LAYOUT), np.ones(1), np.zeros(1), x, np.empty((1, 2)))
        psi, _roll, theta = heading_roll_pitch(q)
        assert x[0, S.THETA] == theta
        assert x[0, S.PSI] == (psi + math.pi) % (2 * math.pi) - math.pi  # read from ψ = 0: ψ wrapped once


@pytest.mark.parametrize(
    "call, error, words",
    [
        (lambda sd, o: _sensordata.contacts(sd.astype(np.float32), None, contact_index(LAYOUT), o), TypeError, "sd: expected a float64"),
        (lambda sd, o: _sensordata.contacts(sd, None, contact_index(LAYOUT).astype(np.int32), o), TypeError, "index: expected a intp"),
        (lambda sd, o: _sensordata.contacts(sd, None, contact_index(LAYOUT), o[:, :1]), ValueError, "out: expected shape (4, 2, 3)"),
        (lambda sd, o: _sensordata.contacts(sd, np.array([4], dtype=np.intp), contact_index(LAYOUT), o), IndexError, "rows: robot 4 of 4"),
        (lambda sd, o: _sensordata.contacts(sd[:, :40], None, contact_index(LAYOUT), o), IndexError, "index: sensordata value"),
        (lambda sd, o: _sensordata.sense(sd, None, state_index(LAYOUT), np.ones(3), np.zeros(4), np.empty((4, 6)), np.empty((4, 2))), ValueError, "radius: expected shape (4,)"),
        (lambda sd, o: _sensordata.sense(sd, None, state_index(LAYOUT), np.ones(4), np.zeros(4), np.empty((4, 6))[::-1].T.T[:, :5], np.empty((4, 2))), ValueError, "x: expected shape (4, 6)"),
        (lambda sd, o: _sensordata.sense(sd, None), TypeError, "sense(sd, rows, index, radius, psi, x, xy)"),
    ],
)
def test_bad_arguments_are_refused_with_what_was_expected(call, error, words):
    sd = _random_rows(0, 4)
    out = np.empty((4, 2, 3))
    with pytest.raises(error) as info:
        call(sd, out)
    assert words in str(info.value)


def test_read_only_outputs_are_refused():
    sd = _random_rows(0, 4)
    out = np.empty((4, 2, 3))
    out.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        _sensordata.contacts(sd, None, contact_index(LAYOUT), out)


def test_one_robots_state_may_be_written_into_a_vector():
    sd = _random_rows(9, 1)[0]
    rows, vec = np.empty((1, NX)), np.empty(NX)
    _sensordata.sense(sd, None, state_index(LAYOUT), np.full(1, 0.1), np.zeros(1), rows, np.empty((1, 2)))
    _sensordata.sense(sd, None, state_index(LAYOUT), np.full(1, 0.1), np.zeros(1), vec, np.empty(2))
    assert np.array_equal(_bits(vec), _bits(rows[0]))
    with pytest.raises(ValueError, match="x: expected shape"):
        _sensordata.sense(sd, None, state_index(LAYOUT), np.full(1, 0.1), np.zeros(1), np.empty(5), np.empty(2))
