"""Names of the paper's state and input components (eq. 4), so no module uses a bare index.

State x = [x, θ, ψ, ẋ, θ̇, ψ̇]: x distance travelled along the heading [m], θ body pitch [rad]
(positive = tilted forward), ψ heading [rad], and their rates. Input u = [τ_L, τ_R] [N·m].
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["S", "U", "STATE_NAMES", "INPUT_NAMES", "NX", "NU"]


class S(IntEnum):
    """Index of each component of the paper state (eq. 4)."""

    X = 0
    THETA = 1
    PSI = 2
    DX = 3
    DTHETA = 4
    DPSI = 5


class U(IntEnum):
    """Index of each wheel torque in the input (eq. 4)."""

    LEFT = 0
    RIGHT = 1


STATE_NAMES: tuple[str, ...] = ("x", "theta", "psi", "dx", "dtheta", "dpsi")
INPUT_NAMES: tuple[str, ...] = ("tau_L", "tau_R")
NX = len(S)
NU = len(U)
