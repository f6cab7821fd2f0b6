"""`simulate_batch`'s arguments checked (its `mujoco_engine` one of `plants.api.MUJOCO_ENGINES`)."""

from __future__ import annotations

import numbers
from typing import Any, Iterable

from twir_mj.errors import UsageError
from twir_mj.plants.api import MUJOCO_ENGINES, PLANTS
from twir_mj.scenario.schema import Scenario

__all__ = ["MUJOCO_ENGINES", "checked_arguments", "checked_controllers"]  # MUJOCO_ENGINES: plants.api's, for the old names


def _type_name(value: object) -> str:
    return type(value).__qualname__


def checked_arguments(
    scenarios: object, plant: object, threads: object, progress: object, mujoco_engine: object
) -> list[Scenario]:
    """simulate_batch's arguments checked, types first (TypeError naming the argument, and for a
    scenario its index and type), then values (UsageError); the scenarios as a list."""
    if isinstance(scenarios, (Scenario, str, bytes)) or not isinstance(scenarios, Iterable):
        raise TypeError(f"scenarios: expected a sequence of twir_mj.scenario.Scenario (got {_type_name(scenarios)})")
    listed = list(scenarios)
    for i, sc in enumerate(listed):
        if not isinstance(sc, Scenario):
            raise TypeError(f"scenarios[{i}]: expected a twir_mj.scenario.Scenario (got {_type_name(sc)})")
    for name, value in (("plant", plant), ("mujoco_engine", mujoco_engine)):
        if not isinstance(value, str):
            raise TypeError(f"{name}: expected a str (got {_type_name(value)})")
    if isinstance(threads, bool) or not isinstance(threads, numbers.Integral):
        raise TypeError(f"threads: expected an int (got {_type_name(threads)})")
    if progress is not None and not callable(progress):
        raise TypeError(f"progress: expected a callable progress(done, total) or None (got {_type_name(progress)})")
    if plant not in PLANTS:
        raise UsageError(f"plant: expected one of {', '.join(PLANTS)} (got {plant!r})")
    if mujoco_engine not in MUJOCO_ENGINES:
        raise UsageError(f"mujoco_engine: expected one of {', '.join(MUJOCO_ENGINES)} (got {mujoco_engine!r})")
    if threads < 1:
        raise UsageError(f"threads: expected at least 1 (got {threads})")
    return listed


def checked_controllers(controllers: object, n: int) -> list[Any]:
    """simulate_batch's `controllers` (None, or one controller object or None per scenario) as a
    list of n; TypeError for another type, UsageError for another length."""
    if controllers is None:
        return [None] * n
    if isinstance(controllers, (str, bytes)) or not isinstance(controllers, Iterable):
        raise TypeError(f"controllers: expected a sequence of controller objects or None (got {_type_name(controllers)})")
    listed = list(controllers)
    if len(listed) != n:
        raise UsageError(f"controllers: expected one per scenario ({n}), or None (got {len(listed)})")
    from twir_mj.controllers.python import as_controller

    return [None if c is None else as_controller(c) for c in listed]
