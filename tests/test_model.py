"""The analytic model: eq. (43)–(44) to their printed digits, Jacobian = closed forms, energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.model.equations import dynamics, energy, linear_ab, numeric_jacobian
from twir_mj.model.params import PAPER, Params, perturbed
from twir_mj.model.state import S

# Eq. (43)–(44) as printed. The paper truncates some entries (162.07 for 162.078) and rounds
# others (107.159 for 107.1585), so each printed value must lie within one unit of its last
# printed digit of the closed form: |computed − printed| < 10^(−decimals).
PRINTED_A2 = {
    (S.DX, S.THETA): "-14.50",
    (S.DX, S.DX): "-32.47",
    (S.DX, S.DTHETA): "1.07",
    (S.DTHETA, S.THETA): "162.07",
    (S.DTHETA, S.DX): "242.88",
    (S.DTHETA, S.DTHETA): "-8.01",
    (S.DPSI, S.DPSI): "-5.66",
}
PRINTED_B2 = {
    (S.DX, 0): "107.159",
    (S.DX, 1): "107.159",
    (S.DTHETA, 0): "-801.536",
    (S.DTHETA, 1): "-801.536",
    (S.DPSI, 0): "-191.648",
    (S.DPSI, 1): "191.648",
}


def _digits(text: str) -> int:
    return len(text.split(".")[1])


@pytest.mark.parametrize("printed, matrix", [(PRINTED_A2, "A"), (PRINTED_B2, "B")])
def test_closed_forms_match_printed_eq43_44(printed: dict, matrix: str) -> None:
    A, B = linear_ab(PAPER)
    M = A if matrix == "A" else B
    for (i, j), text in printed.items():
        assert abs(M[i, j] - float(text)) < 10.0 ** (-_digits(text)), (i, j, M[i, j], text)


def test_structural_zeros_of_eq13() -> None:
    A, B = linear_ab(PAPER)
    mask = np.zeros_like(A, dtype=bool)
    for i, j in PRINTED_A2:
        mask[i, j] = True
    mask[S.X, S.DX] = mask[S.THETA, S.DTHETA] = mask[S.PSI, S.DPSI] = True
    assert np.all(A[~mask] == 0)
    assert np.all(B[: S.DX] == 0)
    np.testing.assert_array_equal(A[: S.DX, S.DX :], np.eye(3))


@pytest.mark.parametrize("p", [PAPER, perturbed("case3")], ids=["nominal", "case3"])
def test_jacobian_of_f_equals_closed_forms(p: Params) -> None:
    A, B = linear_ab(p)
    An, Bn = numeric_jacobian(p)
    # Central differences with eps = 1e-6 on f of magnitude ~1e3: error ~ eps² f''' + 1e-16/eps.
    np.testing.assert_allclose(An, A, rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(Bn, B, rtol=1e-7, atol=1e-6)


def test_jacobian_at_a_tilted_operating_point_with_torque() -> None:
    """At x0 = (0, θ0, 0, 0, 0, 0), u0 = (−τ, τ): ψ̈ = τ_Δ (d / 2r) / I_ψ(θ) with the yaw inertia
    I_ψ(θ) = I3 + 2K + m d²/2 + J d²/(2r²) + (I1 − I3 + M l²) sin²θ (eq. 3; I1 = I3 here), so
    ∂ψ̈/∂τ_R = −∂ψ̈/∂τ_L = (d / 2r) / I_ψ(θ0) and ∂ψ̈/∂θ = −2τ (d / 2r) · 2 M l² sθ cθ / I_ψ(θ0)²
    (no Coriolis or friction term at rest). Written from the §4 parameters, not from the model."""
    M, m, l, d, r = 0.765, 0.03, 0.1, 0.195, 0.033
    J, K, I3 = m * r**2 / 2, m * r**2 / 4, M * d**2 / 2
    th, tau = 0.6, 0.2
    i_psi = I3 + 2 * K + m * d**2 / 2 + J * d**2 / (2 * r**2) + M * l**2 * math.sin(th) ** 2
    A, B = numeric_jacobian(PAPER, [0, th, 0, 0, 0, 0], [-tau, tau])
    assert B[S.DPSI, 1] == pytest.approx(d / (2 * r) / i_psi, rel=1e-7)
    assert B[S.DPSI, 0] == pytest.approx(-d / (2 * r) / i_psi, rel=1e-7)
    want = -2 * tau * d / (2 * r) * 2 * M * l**2 * math.sin(th) * math.cos(th) / i_psi**2
    assert A[S.DPSI, S.THETA] == pytest.approx(want, rel=1e-6)
    # The operating point matters: at x_e = 0 with u = 0 both are the upright values.
    A0, B0 = numeric_jacobian(PAPER)
    assert A0[S.DPSI, S.THETA] == 0.0 and B0[S.DPSI, 1] == pytest.approx(d / (2 * r) / (i_psi - M * l**2 * math.sin(th) ** 2))


def test_upright_is_an_equilibrium_for_any_position_and_heading() -> None:
    x = np.zeros(6)
    x[S.X], x[S.PSI] = 3.0, -2.0
    np.testing.assert_array_equal(dynamics(x, np.zeros(2), PAPER), np.zeros(6))


def test_energy_is_conserved_without_friction_and_torque() -> None:
    """With C = 0 and u = 0 the corrected eq. (1)–(3) conserve energy; the printed eq. (3),
    without θ̇ cosθ in its Coriolis term, would not."""
    p = Params(C=0.0)
    x = np.array([0.0, 0.4, 0.0, 0.3, -1.0, 2.0])
    e0 = energy(x, p)
    h = 1e-4
    for _ in range(5000):  # 0.5 s of RK4
        k1 = dynamics(x, np.zeros(2), p)
        k2 = dynamics(x + h / 2 * k1, np.zeros(2), p)
        k3 = dynamics(x + h / 2 * k2, np.zeros(2), p)
        k4 = dynamics(x + h * k3, np.zeros(2), p)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    # RK4's local error ~ h⁵ |f⁽⁵⁾|: far below 1e-8 of the energy (about 1 J) over 5000 steps.
    assert abs(energy(x, p) - e0) < 1e-8 * abs(e0)
    assert abs(x[S.THETA] - 0.4) > 0.1  # it did move


def test_positive_torque_drives_forward_and_pitches_back() -> None:
    """Signs of README.md "Conventions": positive wheel torque drives forward; θ̈ < 0; ψ̈ ∝ τ_R − τ_L."""
    f = dynamics(np.zeros(6), np.array([0.1, 0.1]), PAPER)
    assert f[S.DX] > 0 and f[S.DTHETA] < 0 and f[S.DPSI] == 0
    f = dynamics(np.zeros(6), np.array([-0.1, 0.1]), PAPER)
    assert f[S.DPSI] > 0 and abs(f[S.DX]) < 1e-12
    # Gravity: tilted forward, the body falls further forward.
    x = np.zeros(6)
    x[S.THETA] = 0.1
    assert dynamics(x, np.zeros(2), PAPER)[S.DTHETA] > 0


def test_perturbation_changes_derived_inertias() -> None:
    p = perturbed("case3")
    assert (p.M, p.m, p.l, p.d, p.r) == pytest.approx((2.0, 0.04, 0.2, 0.3, 0.05))
    assert p.J == pytest.approx(0.04 * 0.05**2 / 2)
    assert p.I2 == pytest.approx(2.0 * 0.2**2 / 2)
    assert PAPER.M == 0.765  # the nominal set is untouched
    with pytest.raises(KeyError, match="case3"):
        perturbed("case9")
    with pytest.raises(ValueError, match="positive"):
        Params(M=-1.0)
    assert math.isclose(PAPER.I1, PAPER.I3)


@pytest.mark.parametrize("p", [PAPER, perturbed("case3")], ids=["nominal", "case3"])
def test_power_balance_wheel_torques_minus_viscous_friction(p: Params) -> None:
    """Along any motion of eq. (5), dE/dt = Σ τ_i ω_i − C Σ ω_i², where ω_L,R = (ẋ ∓ d ψ̇/2)/r − θ̇
    is each wheel's speed relative to the body: the torques act and C dissipates on the wheel
    hinges only (gravity is in E; the Coriolis and centripetal terms do no work). Checked at
    states far from upright, where the nonlinear terms of eq. (1)–(3) are large; the printed
    eq. (3) (typo 4) or a friction term on the wrong equation (typos 1, 3) break it."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = rng.uniform([-1, -1.2, -3, -2, -4, -3], [1, 1.2, 3, 2, 4, 3])
        u = rng.uniform(-0.5, 0.5, 2)
        f = dynamics(x, u, p)
        h = 1e-6
        dEdt = (energy(x + h * f, p) - energy(x - h * f, p)) / (2 * h)
        w = np.array([(x[S.DX] - p.d * x[S.DPSI] / 2) / p.r, (x[S.DX] + p.d * x[S.DPSI] / 2) / p.r]) - x[S.DTHETA]
        power = float(u @ w - p.C * w @ w)
        assert dEdt == pytest.approx(power, rel=1e-6, abs=1e-6), (x, u)
