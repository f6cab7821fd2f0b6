"""The robot as Gymnasium environments (docs/gymnasium.md).

Importing this package registers, with Gymnasium:
    twir_mj/Balance-v0        `BalanceEnv` on paper_case3 (perturbed plant, eq. 46, setpoint)
    twir_mj/TrackCircle-v0    `BalanceEnv` on paper_case4_tracking (the circle of case 4)
each also as a vector environment (`BalanceVectorEnv`: gymnasium.make_vec(…,
vectorization_mode="vector_entry_point")). Any keyword of `BalanceEnv` (scenario=, plant=,
residual=, duration=, …) can be given to gymnasium.make.

    import gymnasium, twir_mj.envs
    env = gymnasium.make("twir_mj/Balance-v0", scenario="paper_case3", residual=True)
    # or, without importing twir_mj first:
    env = gymnasium.make("twir_mj.envs:twir_mj/Balance-v0")

Gymnasium 1.x loads no plugins through entry points: the package that registers must be imported
(either way above), as for any third-party environment.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from twir_mj.envs.balance import BalanceEnv
from twir_mj.envs.spaces import OBS_NAMES
from twir_mj.envs.vector import BalanceVectorEnv

__all__ = ["BalanceEnv", "BalanceVectorEnv", "ENV_IDS", "OBS_NAMES"]

ENV_IDS = {
    "twir_mj/Balance-v0": "paper_case3",
    "twir_mj/TrackCircle-v0": "paper_case4_tracking",
}
"""The registered ids and the shipped scenario each plays by default."""

for _id, _scenario in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point="twir_mj.envs.balance:BalanceEnv",
            vector_entry_point="twir_mj.envs.vector:BalanceVectorEnv",
            kwargs={"scenario": _scenario},
            disable_env_checker=False,
        )
