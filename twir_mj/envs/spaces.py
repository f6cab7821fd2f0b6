"""The Gymnasium task's interface: observation layout and bounds, action scaling, reward.

Shared by the single environment (`twir_mj.envs.balance`) and the vector one
(`twir_mj.envs.vector`), and written on (n, …) arrays so that both compute every number the
same way, bit for bit (a row of a batch is computed exactly as a batch of one).

Observation (float64, shape (14,)), at control instant t_k:

    index  name        what                                            unit
    0–5    x           sensed paper state [x, θ, ψ, ẋ, θ̇, ψ̇] (eq. 4):  m, rad, rad, m/s, rad/s, rad/s
                       what a controller reads (sensor bias and noise
                       of the scenario included)
    6–11   e           reference error x − x_d(t_k), same order/units
    12–13  d_hat       the scenario controller's disturbance estimate  N·m
                       d̂ = [d̂_L, d̂_R] (compound observer, §3.2; zeros
                       when its kind has no observer)

Bounds: (−∞, ∞) in every component, and that is the honest bound: x and ψ grow without limit
(ψ is unwrapped, it keeps counting turns), the rates have no physical cap, sensor noise is
Gaussian, and θ is only kept in (−π/2, π/2] by ending the episode when the robot falls (the last
observation of a fallen episode reads |θ| > π/2). Gymnasium's check_env warns about infinite
bounds; no finite Box would be true.

Action (float64, shape (2,)), Box [−1, 1]², normalised as Gymnasium and stable-baselines3
recommend; values outside are clipped to it. Its meaning depends on `residual`:
    residual=False: the wheel torques u = max_torque · a [N·m];
    residual=True:  a correction on the scenario's controller: u = u_base + residual_scale · a [N·m],
                    u_base the paper's law of the scenario (e.g. eq. 31 with d̂), so a = 0 is the
                    scenario's own closed loop.
The actuator of the scenario (latency, torque limit) then acts on u as in `twir run`.

Reward of a control period [t_k, t_{k+1}), the quadratic cost of eq. (40) integrated over it:

    r_k = −½ T_s (e_{k+1}ᵀ Q e_{k+1} + u_kᵀ R u_k)  −  fall_penalty·[the robot fell or diverged]

e_{k+1} = x_true(t_{k+1}) − x_d(t_{k+1}) (the true state: the cost of what happened, not of what
the sensors say), u_k the torque the motors held (after the actuator). An episode's return is
then −F of eq. (40) over the run (rectangle rule), less the penalty if it ended in a fall. Q
(6, diagonal) and R (2, diagonal) come from the scenario: its controller's own design weights
when it has them ({lqr: {Q, R}} gains, hinf_relin's Q and R), else the weights the paper states
in §4, Q_c = diag(4, 3, 20, 3.5, 0.001, 0.9), R_c = I (control.PAPER_QC, PAPER_RC); either can
be replaced by the `reward_weights` argument. The fall penalty (default 100, against about 8 for
the paper's law over the whole of case 3) keeps "fall early" from being the cheapest episode.
A step's reward is the sum over its `action_repeat` periods; its terms (REWARD_TERMS: one per
weighted state error and torque, and the fall) are in `info`, and add up to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from twir_mj.controllers.paper import PAPER_QC, PAPER_RC
from twir_mj.controllers.registry import HinfRelinSpec, LqrDobRobustSpec, LqrDobSpec, LqrGainSpec, LqrSpec, TrackingSpec
from twir_mj.model.state import INPUT_NAMES, NU, NX, STATE_NAMES

__all__ = [
    "OBS_NAMES",
    "OBS_X",
    "OBS_ERROR",
    "OBS_D_HAT",
    "OBS_DIM",
    "DEFAULT_MAX_TORQUE",
    "DEFAULT_RESIDUAL_SCALE",
    "DEFAULT_FALL_PENALTY",
    "RewardWeights",
    "reward_weights",
    "observation_space",
    "action_space",
    "observations",
    "period_cost",
    "period_cost_terms",
    "period_cost_and_terms",
    "REWARD_TERMS",
    "REWARD_FALL",
    "torques",
]

Array = NDArray[np.float64]

OBS_NAMES: tuple[str, ...] = (
    *STATE_NAMES,
    *(f"e_{n}" for n in STATE_NAMES),
    "d_hat_L",
    "d_hat_R",
)
"""Names of the observation's components, in order (see the module docstring)."""
OBS_X = slice(0, NX)
OBS_ERROR = slice(NX, 2 * NX)
OBS_D_HAT = slice(2 * NX, 2 * NX + NU)
OBS_DIM = len(OBS_NAMES)

REWARD_TERMS: tuple[str, ...] = (
    *(f"reward_{n}" for n in STATE_NAMES),
    *(f"reward_{n}" for n in INPUT_NAMES),
    "reward_fall",
)
"""The reward's terms, each in `info` under its name (summing to the reward, up to rounding):
reward_x … reward_dpsi = −½ T_s Q_j e_j² and reward_tau_L, reward_tau_R = −½ T_s R_j u_j², summed
over the step's periods, and reward_fall = −fall_penalty in the period of a fall or divergence."""
REWARD_FALL = len(REWARD_TERMS) - 1
"""Position of reward_fall in REWARD_TERMS (the others are period_cost_terms' columns)."""

DEFAULT_MAX_TORQUE = 5.0
"""[N·m] full-scale torque of an action in torque mode when the scenario sets no torque limit
(the paper's law peaks at 1.95 N·m in case 3; with a limit, the limit is the full scale)."""
DEFAULT_RESIDUAL_SCALE = 0.5
"""[N·m] full-scale residual torque (about a quarter of the paper's law's peak in case 3)."""
DEFAULT_FALL_PENALTY = 100.0
"""Subtracted from the reward of the period in which the robot falls (or the run diverges)."""


@dataclass(frozen=True)
class RewardWeights:
    """Diagonals of the cost's Q (6) and R (2), the fall penalty, and where the weights came from."""

    Q: tuple[float, ...]
    R: tuple[float, ...]
    fall_penalty: float = DEFAULT_FALL_PENALTY
    source: str = "given"

    def __post_init__(self) -> None:
        q, r = np.asarray(self.Q, dtype=float), np.asarray(self.R, dtype=float)
        if q.shape != (NX,) or r.shape != (NU,):
            raise ValueError(f"reward weights: expected Q of 6 and R of 2 numbers (got {q.shape}, {r.shape})")
        if not (np.all(np.isfinite(q)) and np.all(q >= 0) and np.all(np.isfinite(r)) and np.all(r >= 0)):
            raise ValueError("reward weights: expected finite, non-negative Q and R")
        if not (math.isfinite(self.fall_penalty) and self.fall_penalty >= 0):
            raise ValueError(f"fall_penalty: expected a finite number ≥ 0 (got {self.fall_penalty!r})")
        object.__setattr__(self, "Q", tuple(float(v) for v in q))
        object.__setattr__(self, "R", tuple(float(v) for v in r))

    @cached_property
    def q(self) -> Array:
        """Q's diagonal as an array (made once; do not write to it)."""
        return np.array(self.Q)

    @cached_property
    def r(self) -> Array:
        """R's diagonal as an array (made once; do not write to it)."""
        return np.array(self.R)


GAIN_SPECS = (LqrSpec, LqrDobSpec, TrackingSpec, LqrDobRobustSpec)
"""The controller specs with a `gain` (the paper's laws; TrackingDobSpec and TrackingDobRobustSpec
are subclasses): a gain designed by LQR ({lqr: {Q, R}}) gives the reward its weights."""


def reward_weights(controller_spec: object, fall_penalty: float = DEFAULT_FALL_PENALTY) -> RewardWeights:
    """The cost weights a scenario's controller spec implies (see the module docstring)."""
    if isinstance(controller_spec, GAIN_SPECS) and isinstance(controller_spec.gain, LqrGainSpec):
        lqr = controller_spec.gain.lqr
        return RewardWeights(lqr.Q, lqr.R, fall_penalty, f"controller.gain.lqr ({controller_spec.kind})")
    if isinstance(controller_spec, HinfRelinSpec):
        return RewardWeights(controller_spec.Q, controller_spec.R, fall_penalty, "controller Q, R (hinf_relin)")
    return RewardWeights(tuple(np.diag(PAPER_QC)), tuple(np.diag(PAPER_RC)), fall_penalty, "paper §4 Q_c, R_c")


def observation_space() -> spaces.Box:
    """Box(−∞, ∞, (14,), float64): see the module docstring for the layout and why unbounded."""
    return spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float64)


def action_space() -> spaces.Box:
    """Box(−1, 1, (2,), float64): the normalised left and right wheel torque (or residual)."""
    return spaces.Box(-1.0, 1.0, shape=(NU,), dtype=np.float64)


def observations(x: Array, x_ref: Array, d_hat: Array) -> Array:
    """(n, 14) observations from sensed states x (n, 6), references x_d (n, 6) and d̂ (n, 2)."""
    return np.concatenate((x, x - x_ref, d_hat), axis=1)


def period_cost(e: Array, u: Array, weights: RewardWeights, Ts: float) -> Array:
    """(n,) ½ T_s (eᵀQe + uᵀRu) for errors e (n, 6) and held torques u (n, 2)."""
    return 0.5 * Ts * ((weights.q * e * e).sum(axis=1) + (weights.r * u * u).sum(axis=1))


def period_cost_terms(e: Array, u: Array, weights: RewardWeights, Ts: float) -> Array:
    """(n, 8) the terms of period_cost: ½ T_s Q_j e_j² (6 columns), then ½ T_s R_j u_j² (2)."""
    return period_cost_and_terms(e, u, weights, Ts)[1]


def period_cost_and_terms(e: Array, u: Array, weights: RewardWeights, Ts: float) -> tuple[Array, Array]:
    """period_cost (n,), bit for bit, and period_cost_terms (n, 8), from one set of products."""
    qe, ru = weights.q * e * e, weights.r * u * u
    half = 0.5 * Ts
    return half * (qe.sum(axis=1) + ru.sum(axis=1)), half * np.concatenate((qe, ru), axis=1)


def torques(action: Array, residual: bool, scale: float, u_base: Array) -> Array:
    """(n, 2) commanded torques [N·m] for actions (n, 2) (clipped to [−1, 1]), see the docstring."""
    a = np.minimum(np.maximum(action, -1.0), 1.0)
    return u_base + scale * a if residual else scale * a
