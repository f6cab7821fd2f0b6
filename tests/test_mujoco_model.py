"""MJCF built from the parameters: masses, inertias, geometry, damping; sensing round trip;
MuJoCo's linearisation against the closed forms; slip while rolling."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from twir_mj.plants.linearize import mujoco_linearization
from twir_mj.plants.mjcf import NAMES, build_model
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER, Params, perturbed
from twir_mj.scenario.schema import parse_scenario
from twir_mj.plants.sensing import StateSensor, embed_state
from twir_mj.sim.loop import simulate
from twir_mj.model.state import S

PARAMS = [PAPER, perturbed("case3")]
IDS = ["nominal", "case3"]


@pytest.mark.parametrize("p", PARAMS, ids=IDS)
def test_masses_inertias_geometry_and_damping_equal_the_parameters(p: Params) -> None:
    m = build_model(p)
    chassis = m.body(NAMES.chassis)
    assert chassis.mass[0] == pytest.approx(p.M)
    np.testing.assert_allclose(chassis.ipos, [0, 0, p.l])  # CoM l above the axle
    np.testing.assert_allclose(chassis.inertia, [p.I1, p.I2, p.I3])  # about the CoM
    np.testing.assert_allclose(chassis.iquat, [1, 0, 0, 0])  # principal axes = x, y, z
    for wheel, side in ((NAMES.left_wheel, 1), (NAMES.right_wheel, -1)):
        b = m.body(wheel)
        assert b.mass[0] == pytest.approx(p.m)
        np.testing.assert_allclose(b.inertia, [p.K, p.J, p.K])  # J about the axle (y)
        np.testing.assert_allclose(b.iquat, [1, 0, 0, 0])
        np.testing.assert_allclose(b.pos, [0, side * p.d / 2, 0])
        assert m.geom(NAMES.wheel_collision(wheel)).size[0] == pytest.approx(p.r)
        j = m.joint(wheel)
        np.testing.assert_allclose(j.axis, [0, 1, 0])
        assert m.dof_damping[j.dofadr[0]] == pytest.approx(p.C)
    assert m.key(NAMES.keyframe).qpos[2] == pytest.approx(p.r)


@pytest.mark.parametrize("psi", [-3.0, -1.2, 0.0, 0.7, 2.5, 3.1])
def test_sensing_round_trip_at_any_heading(psi: float) -> None:
    m = build_model(PAPER)
    d = mujoco.MjData(m)
    sensor = StateSensor(m, PAPER)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = np.array([rng.uniform(-3, 3), rng.uniform(-0.6, 0.6), psi, *rng.uniform(-1, 1, 3)])
        d.qpos[:], d.qvel[:] = embed_state(m, PAPER, x, PAPER.r)
        mujoco.mj_forward(m, d)
        sensor.reset(psi)
        np.testing.assert_allclose(sensor.read(d), x, atol=1e-12)


def test_heading_is_unwrapped_over_many_turns() -> None:
    m = build_model(PAPER)
    d = mujoco.MjData(m)
    sensor = StateSensor(m, PAPER)
    sensor.reset(0.0)
    for psi in np.arange(0.0, 6 * 2 * math.pi, 0.4):  # three turns, one reading per 0.4 rad
        d.qpos[:], d.qvel[:] = embed_state(m, PAPER, np.array([0, 0.1, psi, 0, 0, 0]), PAPER.r)
        mujoco.mj_forward(m, d)
        assert sensor.read(d)[S.PSI] == pytest.approx(psi, abs=1e-12)


@pytest.fixture(scope="module", params=PARAMS, ids=IDS)
def linearizations(request):
    p = request.param
    return linear_ab(p), mujoco_linearization(p), mujoco_linearization(replace(p, C=0.0))


CONTACT_DAMPING_MAX = 0.5
"""|∂ẍ/∂ẋ| [1/s] that the soft contact alone adds (MuJoCo with C = 0: 0.42 nominal, 0.31 case 3,
from the tangential compliance of solref 16 ms). The paper's rigid contact has none."""


def test_mujoco_linearisation_agrees_with_eq13(linearizations) -> None:
    """Contact softness and the sphere collider's sinking (~0.1 mm) shift MuJoCo's A, B from the
    rigid-contact closed forms by under 1 %, except a44 (friction, ẋ → ẍ): there the contact's
    own tangential damping adds up to CONTACT_DAMPING_MAX, which is 5 % of case 3's small a44.
    Net of that contact term (MuJoCo's a44 with C = 0), a44 agrees to 1 % as well."""
    (A, B), (Am, Bm), (Az, _) = linearizations
    for i, j in [(S.DX, S.THETA), (S.DX, S.DTHETA), (S.DTHETA, S.THETA), (S.DTHETA, S.DX), (S.DTHETA, S.DTHETA), (S.DPSI, S.DPSI)]:
        assert Am[i, j] == pytest.approx(A[i, j], rel=0.01), (i, j)
    assert abs(Az[S.DX, S.DX]) < CONTACT_DAMPING_MAX
    assert Am[S.DX, S.DX] - Az[S.DX, S.DX] == pytest.approx(A[S.DX, S.DX], rel=0.01)
    np.testing.assert_allclose(Bm, B, rtol=0.01, atol=1e-6 * np.abs(B).max())
    # The columns of x and ψ vanish: position and heading do not enter the dynamics.
    assert np.abs(Am[:, [S.X, S.PSI]]).max() < 1e-3


def test_rolling_without_slip_odometry_matches_the_body_path() -> None:
    """Driving to a setpoint 1 m away while turning 0.5 rad, the odometry x equals the axle's
    signed path length on the floor within 0.5 %. The wheel sinks δ ≈ 0.23 mm into the soft floor,
    so it rolls on a radius of about r − δ/2 and odometry (which uses r) over-reads by
    δ/(2r) ≈ 0.35 % (measured 0.349 %); tangential creep adds little (noslip solver)."""
    scenario = parse_scenario(
        {
            "reference": {"kind": "setpoint", "x": 1.0, "psi": 0.5},
            "duration": 6.0,
            "controller": {"kind": "lqr"},
        }
    )
    r = simulate(scenario, "mujoco")
    assert r.status == "completed"
    steps = np.linalg.norm(np.diff(r.pos_xy, axis=0), axis=1) * np.sign(r.x[1:, S.DX])
    path = float(np.sum(steps))
    assert r.x[-1, S.X] > 0.9  # it rolled
    assert r.x[-1, S.X] == pytest.approx(path, rel=5e-3)


def test_pitch_and_rates_with_the_body_rolled() -> None:
    """A rolled chassis (φ = 0.2 rad, e.g. one wheel on a bump) and a pitch beyond π/2: the
    heading–roll–pitch read-out still returns the ψ, θ, ψ̇, θ̇ the orientation was built from."""
    m = build_model(PAPER)
    d = mujoco.MjData(m)
    sensor = StateSensor(m, PAPER)
    psi, roll, theta, dpsi, droll, dtheta = 2.0, 0.2, 1.8, 0.7, -0.3, 1.1
    quat = np.empty(4)
    tmp = np.empty(4)
    mujoco.mju_mulQuat(tmp, [math.cos(psi / 2), 0, 0, math.sin(psi / 2)], [math.cos(roll / 2), math.sin(roll / 2), 0, 0])
    mujoco.mju_mulQuat(quat, tmp, [math.cos(theta / 2), 0, math.sin(theta / 2), 0])
    st, ct, sr, cr = math.sin(theta), math.cos(theta), math.sin(roll), math.cos(roll)
    omega_body = dpsi * np.array([-st * cr, sr, ct * cr]) + droll * np.array([ct, 0, st]) + dtheta * np.array([0, 1, 0])
    root = m.joint(NAMES.root_joint)
    d.qpos[root.qposadr[0] + 3 : root.qposadr[0] + 7] = quat
    d.qvel[root.dofadr[0] + 3 : root.dofadr[0] + 6] = omega_body
    mujoco.mj_forward(m, d)
    sensor.reset(psi)
    x = sensor.read(d)
    assert (x[S.PSI], x[S.THETA], x[S.DPSI], x[S.DTHETA]) == pytest.approx((psi, theta, dpsi, dtheta), abs=1e-12)
