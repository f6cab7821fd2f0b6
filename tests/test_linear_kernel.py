"""The C kernel of the paper's observer and laws (`twir_mj.kernels._linear`, bound to numpy's BLAS
by `controllers.blas`) against the numpy expressions it replaced, written out below: the same bits.

References: eq. (16)/(24) z = A_d x_{k−1} + B_d u, d̂ = (B_dᵀB_d)⁻¹B_dᵀ(x − z); eq. (31) u = −K(x − x_d);
eq. (33) u = −K(x − x_d) − (BᵀB)⁻¹Bᵀ(A x_d − ẋ_d), each product np.dot. Inputs: random matrices and
states across magnitudes, on the paper's model and on random ones, lists and strided views (which the
controllers turn into arrays first), NaNs.
"""

from __future__ import annotations

import numpy as np
import pytest

from twir_mj.controllers.blas import kernel
from twir_mj.controllers.paper import CompoundDisturbanceObserver, RefSample, StateFeedbackLaw, TrackingLaw
from twir_mj.model.equations import linear_ab
from twir_mj.model.params import PAPER

TS = 1e-3
CASES = 300


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _random(rng: np.random.Generator, *shape: int) -> np.ndarray:
    return rng.standard_normal(shape) * 10.0 ** rng.integers(-3, 3, shape)


@pytest.mark.parametrize("model", ["paper", "random"])
def test_the_observer_gives_the_numpy_expressions_bits(model):
    rng = np.random.default_rng(1)
    A, B = linear_ab(PAPER) if model == "paper" else (_random(rng, 6, 6), _random(rng, 6, 2))
    obs = CompoundDisturbanceObserver(A, B, TS)
    x_prev = _random(rng, 6)
    obs.reset(x_prev)
    for _ in range(CASES):
        x, u = _random(rng, 6), _random(rng, 2)
        z = np.dot(obs.Ad, x_prev) + np.dot(obs.Bd, u)
        want = np.dot(np.linalg.solve(obs.Bd.T @ obs.Bd, obs.Bd.T), x - z)
        got = obs.update(x, u)
        assert np.array_equal(_bits(got), _bits(want))
        x_prev = x.copy()
    assert np.array_equal(obs._x_prev, x_prev)  # z_k = x_k kept for the next update


def test_the_laws_give_the_numpy_expressions_bits():
    rng = np.random.default_rng(2)
    A, B = linear_ab(PAPER)
    K = _random(rng, 2, 6)
    fb, tr = StateFeedbackLaw(K), TrackingLaw(K, A, B)
    pinv_b = np.linalg.solve(B.T @ B, B.T)
    for _ in range(CASES):
        x, ref = _random(rng, 6), RefSample(_random(rng, 6), _random(rng, 6))
        assert np.array_equal(_bits(fb.command(0.0, x, ref)), _bits(np.dot(-K, x - ref.x)))
        want = np.dot(-K, x - ref.x) - np.dot(pinv_b, np.dot(A, ref.x) - ref.dx)
        assert np.array_equal(_bits(tr.command(0.0, x, ref)), _bits(want))
        ff = np.dot(pinv_b, np.dot(A, ref.x) - ref.dx)
        assert np.array_equal(_bits(tr.feedforward(ref)), _bits(ff))


def test_lists_views_and_nans_are_taken_as_numpy_takes_them():
    rng = np.random.default_rng(3)
    A, B = linear_ab(PAPER)
    K = _random(rng, 2, 6)
    law = StateFeedbackLaw(K)
    block = _random(rng, 6, 3)
    x = block[:, 1]  # a strided view
    ref = RefSample(list(_random(rng, 6)), np.zeros(6))
    assert np.array_equal(_bits(law.command(0.0, x, ref)), _bits(np.dot(-K, x - np.array(ref.x))))
    obs = CompoundDisturbanceObserver(A, B, TS)
    obs.reset(np.zeros(6))
    got = obs.update([np.nan, 0, 0, 0, 0, 0], [0.0, 0.0])
    assert np.isnan(got).all()


def test_wrong_shapes_are_refused_with_what_was_expected():
    out = np.empty(2)
    with pytest.raises(ValueError, match="x: expected length 6, got 5"):
        kernel.product(np.zeros((2, 6)), np.zeros(5), out)
    with pytest.raises(ValueError, match="A: expected a contiguous float64 matrix"):
        kernel.product(np.zeros(6), np.zeros(6), out)
    with pytest.raises(ValueError, match="u: expected length 2, got 3"):
        kernel.feedback(np.zeros((2, 6)), np.zeros(6), np.zeros(6), np.empty(3))
    law = StateFeedbackLaw(np.zeros((2, 6)))
    with pytest.raises(ValueError, match="x: expected length 6, got 4"):
        law.command(0.0, np.zeros(4), RefSample(np.zeros(6), np.zeros(6)))


def test_rows_are_computed_as_one_robot_each():
    """The batch's form (m, n) rows: each row the single robot's bits (controllers.batched uses it)."""
    rng = np.random.default_rng(4)
    A, B = linear_ab(PAPER)
    K = _random(rng, 2, 6)
    law, obs = TrackingLaw(K, A, B), CompoundDisturbanceObserver(A, B, TS)
    x, xr, dxr, u_prev, x_prev = (_random(rng, 16, 6), _random(rng, 16, 6), _random(rng, 16, 6),
                                  _random(rng, 16, 2), _random(rng, 16, 6))
    u = np.empty((16, 2))
    kernel.tracking(-K, law._pinv_b, law.A, x, xr, dxr, u)
    d_hat, xp = np.empty((16, 2)), x_prev.copy()
    kernel.observe(obs.Ad, obs.Bd, obs._pinv, xp, u_prev, x, d_hat)
    for i in range(16):
        assert np.array_equal(_bits(u[i]), _bits(law.command(0.0, x[i], RefSample(xr[i], dxr[i]))))
        obs.reset(x_prev[i])
        assert np.array_equal(_bits(d_hat[i]), _bits(obs.update(x[i], u_prev[i])))
    assert np.array_equal(xp, x)
    with pytest.raises(ValueError, match="expected the same rows in every vector"):
        kernel.feedback(-K, x, xr[:3], u)
