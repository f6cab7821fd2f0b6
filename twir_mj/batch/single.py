"""Which robots of a batch the array path does not model (`sim.build.fast_path_reason`, derived
from the builder's table of parts; this name stays for its old callers)."""

from __future__ import annotations

from twir_mj.sim.build import fast_path_reason

__all__ = ["fast_path_reason"]
