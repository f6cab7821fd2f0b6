"""The robot as Gymnasium environments (docs/gymnasium.md).

Importing this package registers, with Gymnasium:
    twir_mj/Balance-v0        `BalanceEnv` on paper_case3 (perturbed plant, eq. 46, setpoint)
    twir_mj/TrackCircle-v0    `BalanceEnv` on paper_case4_tracking (the circle of case 4)
each also as a vector environment (`BalanceVectorEnv`: gymnasium.make_vec(…,
vectorization_mode="vector_entry_point")). Any keyword of `BalanceEnv` (scenario=, plant=,
residual=, duration=, …) can be given to gymnasium.make.

    import gymnasium, twir_mj.envs
    env = gymnasium.make("twir_mj/Balance-v0", scenario="paper_case3", residual=True)

An installed wheel registers the ids also when only gymnasium is imported (a start-up hook,
`twir_mj.envs.registration`); without it (`python -S`, a checkout on PYTHONPATH) this always works:
    env = gymnasium.make("twir_mj.envs:twir_mj/Balance-v0")
"""

from __future__ import annotations

from twir_mj.envs.balance import BalanceEnv
from twir_mj.envs.registration import ENV_IDS, register_envs
from twir_mj.envs.spaces import OBS_NAMES
from twir_mj.envs.vector import BalanceVectorEnv

__all__ = ["BalanceEnv", "BalanceVectorEnv", "ENV_IDS", "OBS_NAMES"]

register_envs()
