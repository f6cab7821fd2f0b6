"""The plants by name: `make_plant("mujoco" | "analytic", params)`.

The interface both satisfy is `twir_mj.plants.api.Plant`; the MuJoCo plant is imported only when
asked for, so the analytic plant runs without loading MuJoCo.
"""

from __future__ import annotations

from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.model.params import DEFAULT_FRICTION, Params
from twir_mj.plants.api import (PLANT_CAPS, PLANTS, ConditionError, DisturbanceFn, Plant, PushFn, check_plant_conditions,
                               payload_params, zero_disturbance)

__all__ = [
    "Plant",
    "AnalyticPlant",
    "DisturbanceFn",
    "PushFn",
    "make_plant",
    "PLANTS",
    "payload_params",
    "zero_disturbance",
    "ConditionError",
    "PLANT_CAPS",
    "check_plant_conditions",
]


def make_plant(kind: str, params: Params, *, friction: float = DEFAULT_FRICTION) -> Plant:
    """A plant by name: "mujoco" or "analytic" (which has no contact, so ignores `friction`: a
    scenario's friction on it is refused by `check_plant_conditions`)."""
    if kind == "mujoco":
        from twir_mj.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(params, friction=friction)
    if kind == "analytic":
        return AnalyticPlant(params)
    raise ValueError(f"unknown plant {kind!r}; expected one of {', '.join(PLANTS)}")


def __getattr__(name: str):  # MujocoPlant on first use, so importing this module loads no MuJoCo
    if name in ("MujocoPlant", "rest_height"):
        from twir_mj.plants import mujoco_plant

        return getattr(mujoco_plant, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
