"""A, B of the MuJoCo robot at the upright equilibrium, in the paper's state (eq. 13's form).

`mjd_transitionFD` gives the discrete-time Jacobians of one physics step in MuJoCo's tangent
space (2 nv = 16 states: free body, wheels, their velocities). They are reduced to the paper
state with the embedding G = ∂(qpos, qvel)/∂x (sensing.embed_state: rolling without slip) and
the read-out H = ∂x/∂(qpos, qvel) (the StateSensor): Φ = H A_d G, Γ = H B_d.

MuJoCo's step is semi-implicit Euler: the velocities advance as v' = v + h·v̇(x, u), and the
positions with the new velocities. So the rows of ẋ, θ̇, ψ̇ give the continuous dynamics
directly, A[3:] = (Φ[3:] − [0 I]) / h and B[3:] = Γ[3:] / h, while the kinematic rows are
[0 I] and 0 by definition of the state (eq. 7). A small timestep h (1e-5 s) keeps the implicit
damping's O(h C / J) correction negligible; the soft contacts are resolved either way.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
from numpy.typing import NDArray

from twir_mj.plants.mjcf import DEFAULT_FRICTION, build_model
from twir_mj.model.params import Params
from twir_mj.plants import rest_height
from twir_mj.plants.sensing import StateSensor, embed_state
from twir_mj.model.state import NU, NX, S

__all__ = ["mujoco_linearization"]

Matrix = NDArray[np.float64]


def _tangent(model: mujoco.MjModel, qpos: NDArray, qvel: NDArray, qpos0: NDArray, qvel0: NDArray) -> NDArray:
    dq = np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, dq, 1.0, qpos0, qpos)
    return np.concatenate((dq, qvel - qvel0))


def mujoco_linearization(
    p: Params,
    *,
    timestep: float = 1e-5,
    eps: float = 1e-6,
    friction: float = DEFAULT_FRICTION,
    model: mujoco.MjModel | None = None,
) -> tuple[Matrix, Matrix]:
    """Continuous-time A (6×6), B (6×2) of the MuJoCo robot with parameters p at x_e = 0.

    Args:
        p: physical parameters the model is built with.
        timestep: physics timestep used for the finite differences [s].
        eps: finite-difference step, for MuJoCo's and for the embedding/read-out Jacobians.
        friction: wheel–floor friction coefficient.
        model: linearise this model (a copy of it) instead of build_model(p, friction=friction),
            e.g. a variant or a deliberately wrong one; `p` must still describe its geometry.
    """
    model = build_model(p, friction=friction) if model is None else copy.copy(model)
    model.opt.timestep = timestep
    data = mujoco.MjData(model)
    height = rest_height(model, p)
    x0 = np.zeros(NX)
    qpos0, qvel0 = embed_state(model, p, x0, height)
    nv = model.nv

    # G: paper state → MuJoCo tangent state, by central differences of the embedding.
    G = np.zeros((2 * nv, NX))
    for i in range(NX):
        e = np.zeros(NX)
        e[i] = eps
        plus = _tangent(model, *embed_state(model, p, x0 + e, height), qpos0, qvel0)
        minus = _tangent(model, *embed_state(model, p, x0 - e, height), qpos0, qvel0)
        G[:, i] = (plus - minus) / (2 * eps)

    # H: MuJoCo tangent state → paper state, by central differences of the sensor read-out.
    sensor = StateSensor(model, p)

    def read(dtan: NDArray) -> NDArray:
        qpos = qpos0.copy()
        mujoco.mj_integratePos(model, qpos, dtan[:nv], 1.0)
        data.qpos[:], data.qvel[:] = qpos, qvel0 + dtan[nv:]
        mujoco.mj_forward(model, data)
        sensor.reset(0.0)
        return sensor.read(data)

    H = np.zeros((NX, 2 * nv))
    for j in range(2 * nv):
        e = np.zeros(2 * nv)
        e[j] = eps
        H[:, j] = (read(e) - read(-e)) / (2 * eps)

    data.qpos[:], data.qvel[:] = qpos0, qvel0
    data.ctrl[:] = 0.0
    mujoco.mj_forward(model, data)
    Ad = np.zeros((2 * nv + model.na, 2 * nv + model.na))
    Bd = np.zeros((2 * nv + model.na, model.nu))
    mujoco.mjd_transitionFD(model, data, eps, True, Ad, Bd, None, None)
    Phi = H @ Ad[: 2 * nv, : 2 * nv] @ G
    Gamma = H @ Bd[: 2 * nv]
    rates = slice(S.DX, NX)
    A = np.zeros((NX, NX))
    A[: S.DX, S.DX :] = np.eye(NX - S.DX)
    A[rates] = (Phi[rates] - np.eye(NX)[rates]) / timestep
    B = np.zeros((NX, NU))
    B[rates] = Gamma[rates] / timestep
    return A, B
