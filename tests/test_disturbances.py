"""Input disturbances d(t) and pushes against their closed forms, at and around their edges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.signals.disturbances import PAPER_EQ46, Constant, Push, PushSum, Ramp, Sinusoid, Step, Sum

EDGE = 1e-9
"""A time just beside an edge [s]: far below any input's time scale, far above rounding."""


def test_paper_eq46_is_the_printed_disturbance() -> None:
    """Eq. (46): d = [0.3 sin(t + π/6) + 0.2, 0.4 sin(2t + π/4) − 0.2] N·m."""
    for t in (0.0, 0.7, 3.3, 19.0):
        expected = [0.3 * math.sin(t + math.pi / 6) + 0.2, 0.4 * math.sin(2 * t + math.pi / 4) - 0.2]
        np.testing.assert_allclose(PAPER_EQ46(t), expected, rtol=0, atol=1e-15)


def test_sinusoid_per_wheel_amplitude_frequency_phase_offset() -> None:
    d = Sinusoid(amplitude=(2.0, 3.0), frequency=(5.0, 7.0), phase=(0.1, -0.2), offset=(0.5, -0.25))
    np.testing.assert_allclose(d(0.3), [2 * math.sin(1.5 + 0.1) + 0.5, 3 * math.sin(2.1 - 0.2) - 0.25], rtol=0, atol=1e-15)
    np.testing.assert_allclose(Sinusoid((1.0, 1.0), (1.0, 1.0))(math.pi / 2), [1.0, 1.0], rtol=0, atol=1e-15)


def test_constant() -> None:
    np.testing.assert_array_equal(Constant((0.1, -0.2))(123.0), [0.1, -0.2])


def test_step_acts_on_the_half_open_interval() -> None:
    d = Step((0.2, -0.1), t_on=1.0, t_off=2.0)
    np.testing.assert_array_equal(d(1.0 - EDGE), [0.0, 0.0])
    np.testing.assert_array_equal(d(1.0), [0.2, -0.1])
    np.testing.assert_array_equal(d(2.0 - EDGE), [0.2, -0.1])
    np.testing.assert_array_equal(d(2.0), [0.0, 0.0])
    np.testing.assert_array_equal(Step((1.0, 1.0))(1e6), [1.0, 1.0])  # t_off = ∞ by default


def test_ramp_rises_linearly_then_holds_then_stops() -> None:
    d = Ramp((0.4, -0.8), t_on=1.0, rise_time=2.0, t_off=5.0)
    np.testing.assert_array_equal(d(1.0 - EDGE), [0.0, 0.0])
    np.testing.assert_array_equal(d(1.0), [0.0, 0.0])
    np.testing.assert_allclose(d(1.5), [0.1, -0.2], rtol=0, atol=1e-15)  # a quarter of the rise
    np.testing.assert_allclose(d(3.0), [0.4, -0.8], rtol=0, atol=1e-15)
    np.testing.assert_allclose(d(4.0), [0.4, -0.8], rtol=0, atol=1e-15)  # held, not rising further
    np.testing.assert_array_equal(d(5.0), [0.0, 0.0])
    np.testing.assert_allclose(Ramp((1.0, 1.0))(0.25), [0.25, 0.25], rtol=0, atol=1e-15)  # defaults: t_on 0, 1 s


def test_push_acts_for_its_duration() -> None:
    p = Push((3.0, -4.0), t_on=0.5, duration=0.1)
    np.testing.assert_array_equal(p(0.5 - EDGE), [0.0, 0.0])
    np.testing.assert_array_equal(p(0.5), [3.0, -4.0])
    np.testing.assert_array_equal(p(0.6 - EDGE), [3.0, -4.0])
    np.testing.assert_array_equal(p(0.6 + EDGE), [0.0, 0.0])
    np.testing.assert_array_equal(Push((1.0, 0.0))(0.05 - EDGE), [1.0, 0.0])  # defaults: from 0 for 50 ms
    np.testing.assert_array_equal(Push((1.0, 0.0))(0.05 + EDGE), [0.0, 0.0])


@pytest.mark.parametrize("t", [0.0, 0.55, 1.5, 2.5])
def test_sums_add_their_parts_and_are_zero_when_empty(t: float) -> None:
    parts = (Constant((0.1, 0.2)), Step((1.0, -1.0), t_on=1.0, t_off=2.0), PAPER_EQ46)
    expected = sum(np.asarray(p(t)) for p in parts)
    np.testing.assert_allclose(Sum(parts)(t), expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(Sum()(t), [0.0, 0.0])
    pushes = (Push((1.0, 2.0), t_on=0.5, duration=0.1), Push((-3.0, 0.5), t_on=0.0, duration=3.0))
    np.testing.assert_allclose(PushSum(pushes)(t), sum(np.asarray(p(t)) for p in pushes), rtol=0, atol=0)
    np.testing.assert_array_equal(PushSum()(t), [0.0, 0.0])


def test_values_are_floats_even_when_the_scenario_wrote_integers() -> None:
    """The schema lets `value: [1, 0]` through as ints; every torque and force is float64 (an int
    array would truncate what is added to it in place)."""
    for d in (Constant((1, 0)), Step((1, 0)), Ramp((1, 0), rise_time=1.0), Push((1, 0))):
        out = d(0.5 if not isinstance(d, Push) else 0.01)
        assert out.dtype == np.float64, type(d).__name__
