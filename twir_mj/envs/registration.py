"""twir_mj's Gymnasium ids, and how `gymnasium.make("twir_mj/Balance-v0")` finds them unimported.

`register_envs()` registers the ids of `ENV_IDS` (string entry points only: nothing of twir_mj is
imported until an environment is made). `twir_mj.envs` calls it when imported.

Gymnasium 1.x loads no plugins (its entry-point group went in 1.0), so for `gymnasium.make` to
know the ids in a program that never imports twir_mj, the wheel installs two files at the root of
site-packages (written by twir_mj/envs/_build_hook.py at build time): `PTH_NAME`, whose one line
`import _twir_mj_gymnasium_hook` Python's `site` runs at start-up, and that module, a copy of
twir_mj/envs/gymnasium_hook.py. It only puts a finder on `sys.meta_path` (stdlib only, no other
import); the finder answers None to every import but gymnasium's, lets gymnasium load, then runs
this file on its own, by path, and its `register_envs()` — so neither `twir_mj` (whose package
runs code at import) nor MuJoCo is loaded, and a Python without gymnasium never triggers it.
Always working, hook or not (`python -S`, a source checkout on PYTHONPATH):
`gymnasium.make("twir_mj.envs:twir_mj/Balance-v0")`.

This module imports nothing at module level but the standard library (the hook runs it alone).
"""

from __future__ import annotations

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "ENTRY_POINT", "VECTOR_ENTRY_POINT", "PTH_NAME", "HOOK_MODULE", "register_envs", "pth_line"]

ENV_IDS = {
    "twir_mj/Balance-v0": "paper_case3",
    "twir_mj/TrackCircle-v0": "paper_case4_tracking",
}
"""The registered ids and the shipped scenario each plays by default."""

MAX_EPISODE_STEPS = {
    "twir_mj/Balance-v0": 2000,  # paper_case3: 20 s / (10 periods × 1 ms)
    "twir_mj/TrackCircle-v0": 2000,  # paper_case4_tracking: 20 s / (10 periods × 1 ms)
}
"""Each id's `max_episode_steps`: its default scenario's duration over the default policy period
(balance.DEFAULT_POLICY_RATE: action_repeat 10 at T_s = 1 ms), the steps at which the environment
truncates by itself; written out because this module imports nothing of twir_mj (tests check them
against the scenarios). gym.make's TimeLimit and gym.make_vec's max_episode_steps use it: give
max_episode_steps= to them when action_repeat or duration makes an episode longer."""

ENTRY_POINT = "twir_mj.envs.balance:BalanceEnv"
VECTOR_ENTRY_POINT = "twir_mj.envs.vector:BalanceVectorEnv"

PTH_NAME = "twir_mj_gymnasium.pth"
"""The start-up file the wheel installs at the root of site-packages."""


def register_envs() -> list[str]:
    """Register the ids of ENV_IDS not registered yet with Gymnasium; returns those it added."""
    from gymnasium.envs.registration import register, registry

    added = []
    for env_id, scenario in ENV_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=ENTRY_POINT,
                vector_entry_point=VECTOR_ENTRY_POINT,
                kwargs={"scenario": scenario},
                max_episode_steps=MAX_EPISODE_STEPS[env_id],
                disable_env_checker=False,
            )
            added.append(env_id)
    return added


HOOK_MODULE = "_twir_mj_gymnasium_hook"
"""The start-up hook's module at the root of site-packages: a copy of twir_mj/envs/gymnasium_hook.py."""


def pth_line() -> str:
    """The one line of PTH_NAME (`site` executes a .pth line that starts with `import`)."""
    return f"import {HOOK_MODULE}"
