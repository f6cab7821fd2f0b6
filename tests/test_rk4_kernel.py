"""The analytic plant's C period (`twir_mj.kernels._rk4`, twir_mj/kernels/_rk4.c) against the Python RK4 it
replaced, written out below on floats: the same bits from random states, inputs, pushes and slopes;
and where Python raised (a sine of ±inf, a division by zero) the kernel stops and says which."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.model.params import PAPER
from twir_mj.kernels import _rk4  # type: ignore[attr-defined]
from twir_mj.plants.analytic import AnalyticPlant


def _reference(y, k, kp, u_l, u_r, d, p, extra, t0, duration):
    """AnalyticPlant._advance as it was written in Python (the stages of eq. 5, RK4)."""
    n = len(d)
    h = duration / n
    h2, h6 = h / 2, h / 6
    X, th, ps, dx, dth, dps, xw, yw = y
    r, two_C, Ml, Mgl, k_i, k_yaw, a, c_, i_psi0, dd, two_r, C_d2, two_r2, a_c, two_k_i = k
    g_sin, direction, M2m, M, l, Mlp, ap, cp, a_cp = kp

    def gen(th, psi, f_h):
        a_t = g_sin * math.cos(psi - direction)
        q_x = f_h + M2m * a_t
        q_th = (f_h + M * a_t) * l * math.cos(th)
        b = Mlp * math.cos(th)
        det = a_cp - b * b
        return (cp * q_x - b * q_th) / det, (ap * q_th - b * q_x) / det

    def stage(th, ps, v, q, pp, ts, td, f):
        s, c = math.sin(th), math.cos(th)
        slip = v / r - q
        f_x = ts / r - two_C * slip / r + Ml * s * (q * q + pp * pp)
        f_th = -ts + two_C * slip + Mgl * s + k_i * s * c * (pp * pp)
        b = Ml * c
        det = a_c - b * b
        acc = (c_ * f_x - b * f_th) / det
        alpha = (a * f_th - b * f_x) / det
        i_psi = i_psi0 + k_yaw * s * s
        cor = (Ml * v + two_k_i * q * c) * pp * s
        w = (td * dd / two_r - cor - C_d2 * pp / two_r2) / i_psi
        if extra:
            ex, eth = gen(th, ps, float(f[0] * math.cos(ps) + f[1] * math.sin(ps)))
            acc += ex
            alpha += eth
        return acc, alpha, w, v * math.cos(ps), v * math.sin(ps)

    zero = (0.0, 0.0)
    for j in range(n):
        (d1l, d1r), (dml, dmr), (d4l, d4r) = d[j]
        f1, fm, f4 = p[j] if p is not None else (zero, zero, zero)
        tl, tr = u_l + d1l, u_r + d1r
        a1, al1, w1, vx1, vy1 = stage(th, ps, dx, dth, dps, tl + tr, tr - tl, f1)
        th2, ps2, v2, q2, p2 = th + h2 * dth, ps + h2 * dps, dx + h2 * a1, dth + h2 * al1, dps + h2 * w1
        tl, tr = u_l + dml, u_r + dmr
        a2, al2, w2, vx2, vy2 = stage(th2, ps2, v2, q2, p2, tl + tr, tr - tl, fm)
        th3, ps3, v3, q3, p3 = th + h2 * q2, ps + h2 * p2, dx + h2 * a2, dth + h2 * al2, dps + h2 * w2
        a3, al3, w3, vx3, vy3 = stage(th3, ps3, v3, q3, p3, tl + tr, tr - tl, fm)
        th4, ps4, v4, q4, p4 = th + h * q3, ps + h * p3, dx + h * a3, dth + h * al3, dps + h * w3
        tl, tr = u_l + d4l, u_r + d4r
        a4, al4, w4, vx4, vy4 = stage(th4, ps4, v4, q4, p4, tl + tr, tr - tl, f4)
        X = X + h6 * (dx + 2 * v2 + 2 * v3 + v4)
        th = th + h6 * (dth + 2 * q2 + 2 * q3 + q4)
        ps = ps + h6 * (dps + 2 * p2 + 2 * p3 + p4)
        dx = dx + h6 * (a1 + 2 * a2 + 2 * a3 + a4)
        dth = dth + h6 * (al1 + 2 * al2 + 2 * al3 + al4)
        dps = dps + h6 * (w1 + 2 * w2 + 2 * w3 + w4)
        xw = xw + h6 * (vx1 + 2 * vx2 + 2 * vx3 + vx4)
        yw = yw + h6 * (vy1 + 2 * vy2 + 2 * vy3 + vy4)
    return [X, th, ps, dx, dth, dps, xw, yw]


@pytest.mark.parametrize("case", ["level", "pushed", "slope"])
def test_the_kernel_gives_the_python_rk4s_bits(case):
    rng = np.random.default_rng({"level": 0, "pushed": 1, "slope": 2}[case])
    plant = AnalyticPlant(PAPER, substeps=2)
    if case == "slope":
        plant.set_slope(0.1, 0.7)
    for _ in range(300):
        y = rng.standard_normal(8) * np.array([1, 0.5, 3, 1, 2, 1, 1, 1])
        d = rng.standard_normal((2, 3, 2)) * 0.1
        p = rng.standard_normal((2, 3, 2)) * 5 if case == "pushed" else None
        extra = case != "level"
        u_l, u_r = rng.standard_normal(2).tolist()
        got = y.copy()
        assert _rk4.advance(got, plant._k, plant._k_push, u_l, u_r, d, p, extra, 0.3, 1e-3) is None
        want = _reference(y.tolist(), plant._k.tolist(), plant._k_push.tolist(), u_l, u_r, d.tolist(),
                          None if p is None else p.tolist(), extra, 0.3, 1e-3)
        assert got.view(np.uint64).tolist() == np.array(want).view(np.uint64).tolist()


def test_where_python_raised_the_kernel_stops_and_says_which():
    plant = AnalyticPlant(PAPER, substeps=2)
    d = np.zeros((2, 3, 2))
    y = np.zeros(8)
    y[1] = math.inf  # θ = inf: math.sin raises "math domain error"
    assert _rk4.advance(y, plant._k, plant._k_push, 0.0, 0.0, d, None, False, 0.5, 1e-3) == (1, 0.5)
    assert np.isnan(y).all()
    k = plant._k.copy()
    k[0] = 0.0  # r = 0: v / r raises "float division by zero"
    assert _rk4.advance(np.zeros(8), k, plant._k_push, 0.0, 0.0, d, None, False, 0.5, 1e-3) == (2, 0.5)
    y = np.zeros(8)
    y[3] = math.nan  # a NaN is no error: it is the state's to report
    assert _rk4.advance(y, plant._k, plant._k_push, 0.0, 0.0, d, None, False, 0.5, 1e-3) is None


def test_bad_arguments_are_refused_with_what_was_expected():
    plant = AnalyticPlant(PAPER, substeps=2)
    with pytest.raises(ValueError, match="d: expected shape"):
        _rk4.advance(np.zeros(8), plant._k, plant._k_push, 0.0, 0.0, np.zeros((2, 2, 2)), None, False, 0.0, 1e-3)
    with pytest.raises(ValueError, match="expected 8, 15 and 9 values"):
        _rk4.advance(np.zeros(7), plant._k, plant._k_push, 0.0, 0.0, np.zeros((2, 3, 2)), None, False, 0.0, 1e-3)
