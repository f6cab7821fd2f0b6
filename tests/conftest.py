"""Shared fixtures: scenario paths and cached closed-loop runs of the paper's cases."""

from __future__ import annotations

import os

# One BLAS thread per test process: with two xdist workers on two cores, threaded BLAS only
# oversubscribes (a 6×6 Riccati solve went from 1 ms to 10–24 ms that way).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from functools import lru_cache
from pathlib import Path

import pytest

from twir_mj.scenario import load_scenario
from twir_mj.sim import SimResult, simulate

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@lru_cache(maxsize=None)
def paper_run(name: str, plant: str) -> SimResult:
    """One full run of scenarios/<name>.yaml on `plant`, computed once per test process."""
    return simulate(load_scenario(SCENARIOS / f"{name}.yaml"), plant)


@pytest.fixture(scope="session")
def run_case():
    return paper_run
