"""The termination rule (`twir_mj.sim.termination`): when a run ends early and the words it gives,
the scalar check of one robot against the vectorised one of many, and its reasons defined once."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twir_mj
from twir_mj.model.state import NX, S
from twir_mj.sim import termination as rule
from twir_mj.sim.termination import (
    FALL_PITCH,
    STATE_NOT_FINITE,
    Termination,
    non_finite_torque,
    state_checks,
    termination,
    torque_finite,
    torques_finite,
)

PACKAGE = Path(twir_mj.__file__).parent


def _state(theta: float = 0.0, **others: float) -> np.ndarray:
    x = np.zeros(NX)
    x[S.THETA] = theta
    for name, value in others.items():
        x[S[name]] = value
    return x


def test_the_reasons_read_as_they_always_have() -> None:
    assert STATE_NOT_FINITE == "the plant's state is not finite"
    assert termination(_state(2.0)) == Termination("fell", "|θ| = 2 rad > π/2")
    assert termination(_state(-1.7453)) == Termination("fell", "|θ| = 1.745 rad > π/2")
    assert non_finite_torque("lqr_dob", 0.0125) == Termination("diverged", "lqr_dob returned a non-finite torque at t = 0.0125 s")
    assert FALL_PITCH == math.pi / 2


def test_divergence_goes_before_a_fall_and_names_the_plants_reason() -> None:
    assert termination(_state(3.0, DX=np.nan)) == Termination("diverged", STATE_NOT_FINITE)
    assert termination(_state(np.inf)) == Termination("diverged", STATE_NOT_FINITE)
    assert termination(_state(np.nan), "MuJoCo: Nan") == Termination("diverged", "MuJoCo: Nan")
    assert termination(_state(0.1)) is None
    assert termination(_state(FALL_PITCH)) is None  # beyond π/2, not at it
    assert termination(_state(0.1, X=1e308, DX=1e308)) is None  # finite values whose sum overflows


_entry = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([FALL_PITCH, -FALL_PITCH, np.nextafter(FALL_PITCH, 4.0), 1e308, -1e308]),
)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(_entry, min_size=NX, max_size=NX), min_size=1, max_size=6))
def test_the_vectorised_rule_is_the_scalar_one(rows: list[list[float]]) -> None:
    x = np.array(rows, dtype=np.float64)
    finite, fell = state_checks(x)
    for j, row in enumerate(x):
        why = termination(row)
        assert (not finite[j]) == (why is not None and why.status == "diverged")
        assert bool(fell[j]) == (why is not None and why.status == "fell")


@pytest.mark.parametrize(
    "u", [np.zeros(2), np.array([1e308, 1e308]), np.array([np.nan, 0.0]), np.array([0.0, -np.inf]), [1.0, np.inf], np.zeros((2, 2))]
)
def test_torque_finite_is_numpys_test(u: object) -> None:
    assert torque_finite(u) == bool(np.all(np.isfinite(u)))


def test_torques_finite_is_per_row() -> None:
    u = np.array([[0.0, 1.0], [np.nan, 0.0], [1e308, 1e308], [0.0, np.inf]])
    assert torques_finite(u).tolist() == [True, False, True, False]


def test_the_old_names_are_the_rules() -> None:
    from twir_mj.sim import environment, loop

    assert environment.FALL_PITCH is rule.FALL_PITCH and loop.FALL_PITCH is rule.FALL_PITCH
    assert environment.Termination is rule.Termination and loop.Status is rule.Status


@pytest.mark.parametrize(
    "literal",
    [r"rad > π/2[\"']", r"returned a non-finite torque at t = ", r"[\"']the plant's state is not finite[\"']"],
)
def test_each_reason_is_written_once_in_the_package(literal: str) -> None:
    found = [p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py") if re.search(literal, p.read_text("utf-8"))]
    assert found == ["sim/termination.py"], found
