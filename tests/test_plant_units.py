"""The analytic plant (twir_mj/plants/analytic.py) and `plants.make_plant` at unit level.

Slope, push and payload are checked against the generalized forces of the module docstring
worked out here by hand: at rest the (x, θ) accelerations are M(θ)⁻¹ Q with the mass matrix
[[M + 2m + 2J/r², M l cos θ], [M l cos θ, M l² + I2]] written out from the paper's parameters
(J = m r²/2, I2 = M l²/2), not taken from the plant. The accelerations are read from a short
advance (ẋ(h) ≈ ẍ(0) h, θ̇(h) ≈ θ̈(0) h, error O(h) relative); each run is a few ms of RK4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twir_mj.plants.analytic import AnalyticPlant
from twir_mj.plants.mjcf import NAMES
from twir_mj.model.params import PAPER, Params
from twir_mj.plants.api import ConditionError, zero_disturbance
from twir_mj.plants import PLANTS, make_plant
from twir_mj.model.state import NX, S

G = 9.81
M, m, l, r = 0.765, 0.03, 0.1, 0.033  # the paper's §4 values, typed here
H = 1e-5  # [s] the short advance that reads the accelerations at rest


def mass_matrix(theta: float, M: float = M, l: float = l) -> np.ndarray:
    J = m * r**2 / 2
    I2 = M * l**2 / 2
    return np.array([[M + 2 * m + 2 * J / r**2, M * l * math.cos(theta)], [M * l * math.cos(theta), M * l**2 + I2]])


def state(**kw: float) -> np.ndarray:
    x = np.zeros(NX)
    for name, v in kw.items():
        x[S[name.upper()]] = v
    return x


def _accel_no_reset(p: AnalyticPlant, x0: np.ndarray, push=None, u=(0.0, 0.0), h: float = H) -> np.ndarray:
    """(ẍ, θ̈) at x0 (the plant's state) from (ẋ(h) − ẋ0, θ̇(h) − θ̇0) / h."""
    p.advance(np.array(u), zero_disturbance, 0.0, h, push=push)
    x = p.sense()
    return np.array([(x[S.DX] - x0[S.DX]) / h, (x[S.DTHETA] - x0[S.DTHETA]) / h])


# flags, unsupported conditions, construction ------------------------------------------------------
def test_the_contact_free_model_says_what_it_cannot_do() -> None:
    p = AnalyticPlant(PAPER)
    assert (p.can_slip, p.measures_contact, p.has_imu) == (False, False, False)
    with pytest.raises(ConditionError, match="^the analytic plant has no contacts: contact forces need --plant mujoco$"):
        p.contact_forces()
    with pytest.raises(ConditionError, match="^the analytic plant has no IMU: sensor.model imu needs --plant mujoco$"):
        p.enable_imu()
    with pytest.raises(ConditionError, match="^the analytic plant has no IMU: sensor.model imu needs --plant mujoco$"):
        p.imu_reading()
    with pytest.raises(ConditionError, match="^the analytic plant rolls without slip: a friction change needs --plant mujoco$"):
        p.set_friction(0.5)


def test_substeps_default_to_two_and_must_be_positive() -> None:
    """Two RK4 steps of 0.5 ms per 1 ms period, MuJoCo's timestep (the mid-period share of
    docs/testing.md's timing section, ≈ 7/12, is that of two steps)."""
    assert AnalyticPlant(PAPER).substeps == 2
    assert AnalyticPlant(PAPER, substeps=1).substeps == 1
    with pytest.raises(ValueError, match="^substeps must be ≥ 1$"):
        AnalyticPlant(PAPER, substeps=0)


def test_make_plant_by_name() -> None:
    assert PLANTS == ("mujoco", "analytic")
    a = make_plant("analytic", PAPER, friction=0.3)
    assert isinstance(a, AnalyticPlant) and a.params is PAPER
    mj = make_plant("mujoco", Params(M=0.8), friction=0.7)
    assert type(mj).__name__ == "MujocoPlant" and mj.params == Params(M=0.8)
    floor = mj.model.geom(NAMES.floor).id
    assert mj.model.geom_friction[floor, 0] == pytest.approx(0.7)  # the friction it was asked for
    with pytest.raises(ValueError, match=r"^unknown plant 'bogus'; expected one of mujoco, analytic$"):
        make_plant("bogus", PAPER)


def test_the_mujoco_plant_is_reached_lazily_through_plants() -> None:
    from twir_mj import plants
    from twir_mj.plants.mujoco_plant import MujocoPlant, rest_height

    assert plants.MujocoPlant is MujocoPlant and plants.rest_height is rest_height
    with pytest.raises(AttributeError, match="module 'twir_mj.plants' has no attribute 'bogus'"):
        plants.bogus  # noqa: B018


# reset, sense, position ------------------------------------------------------------------------------
def test_reset_places_the_axle_at_x_along_the_heading_and_sense_returns_copies() -> None:
    p = AnalyticPlant(PAPER)
    x0 = state(x=2.0, theta=0.1, psi=0.5, dx=0.3)
    p.reset(x0)
    np.testing.assert_allclose(p.position_xy(), [2 * math.cos(0.5), 2 * math.sin(0.5)], rtol=1e-15)
    np.testing.assert_array_equal(p.sense(), x0)
    p.sense()[S.THETA] = 9.0
    p.position_xy()[0] = 9.0
    x0[S.X] = 7.0  # the plant keeps its own copy
    assert p.sense()[S.THETA] == 0.1 and p.sense()[S.X] == 2.0 and p.position_xy()[0] == pytest.approx(2 * math.cos(0.5))
    assert p.sense().dtype == np.float64


def test_a_new_plant_is_upright_at_rest_at_the_origin_on_a_level_floor() -> None:
    """Before any reset: the state (6,) and position (2,) are zeros, finite, so failure_reason is ""
    (plant_api: "" while the state is finite); with no torque it stays there exactly (level floor)."""
    p = AnalyticPlant(PAPER)
    assert p.failure_reason == ""
    np.testing.assert_array_equal(p.sense(), np.zeros(6))
    np.testing.assert_array_equal(p.position_xy(), np.zeros(2))
    p.advance(np.zeros(2), zero_disturbance, 0.0, 1e-3)
    np.testing.assert_array_equal(p.sense(), np.zeros(6))
    np.testing.assert_array_equal(p.position_xy(), np.zeros(2))
    assert p.failure_reason == ""


def test_reset_takes_an_integer_state_as_floats() -> None:
    p = AnalyticPlant(PAPER)
    p.reset(np.array([1, 0, 0, 0, 0, 0]))
    assert p.sense().dtype == np.float64  # the paper state is float, whatever it was given as
    p.advance(np.array([0.01, 0.01]), zero_disturbance, 0.0, 1e-3)
    assert p.sense()[S.DX] != 0.0 and p.sense()[S.X] != 1.0


# slope -------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "alpha, direction, psi",
    [(0.1, 0.0, 0.0), (0.1, 0.0, math.pi), (0.2, 1.0, 0.3), (-0.15, 0.4, 2.0), (1.0, -0.5, 0.1)],
    ids=["uphill", "downhill", "oblique", "negative", "1-rad"],
)
def test_slope_at_rest_pulls_along_the_floor(alpha: float, direction: float, psi: float) -> None:
    """Upright at rest: a_t = −g sin α cos(ψ − direction) along the heading, generalized forces
    ((M + 2m) a_t, M l a_t) (θ = 0); the wheel friction C = 0 so ẋ(h) is ẍ(0) h to O(h²)."""
    a_t = -G * math.sin(alpha) * math.cos(psi - direction)
    want = np.linalg.solve(mass_matrix(0.0), [(M + 2 * m) * a_t, M * l * a_t])
    p = AnalyticPlant(Params(C=0.0))
    p.reset(state(psi=psi))
    p.set_slope(alpha, direction)
    np.testing.assert_allclose(_accel_no_reset(p, state(psi=psi)), want, rtol=1e-4)


def test_slope_direction_defaults_to_uphill_along_world_x() -> None:
    """set_slope(α): uphill towards heading 0, so a robot heading ψ = 0 is pulled back by g sin α."""
    a_t = -G * math.sin(0.1)
    want = np.linalg.solve(mass_matrix(0.0), [(M + 2 * m) * a_t, M * l * a_t])
    p = AnalyticPlant(Params(C=0.0))
    p.reset(np.zeros(NX))
    p.set_slope(0.1)
    np.testing.assert_allclose(_accel_no_reset(p, np.zeros(NX)), want, rtol=1e-4)


def test_slope_across_the_heading_only_scales_gravity_by_cos_alpha() -> None:
    """Heading across the slope (ψ − direction = π/2): no pull along the floor; the pitch sees
    g cos α, i.e. the level-floor plant with g → 9.81 cos α, over 20 ms from a 0.1 rad tilt."""
    alpha, direction = 0.3, 0.7
    x0 = state(theta=0.1, psi=direction + math.pi / 2)
    sloped = AnalyticPlant(PAPER)
    sloped.reset(x0)
    sloped.set_slope(alpha, direction)
    level = AnalyticPlant(Params(g=G * math.cos(alpha)))
    level.reset(x0)
    for k in range(20):
        sloped.advance(np.zeros(2), zero_disturbance, k * 1e-3, 1e-3)
        level.advance(np.zeros(2), zero_disturbance, k * 1e-3, 1e-3)
    np.testing.assert_allclose(sloped.sense(), level.sense(), rtol=1e-9, atol=1e-13)
    assert sloped.sense()[S.THETA] > 0.102  # it did fall forward


def test_reset_levels_the_floor_and_removes_the_payload() -> None:
    x0 = state(theta=0.05, dx=0.1)
    p = AnalyticPlant(PAPER)
    p.reset(x0)
    p.set_slope(0.2, 0.0)
    p.add_payload(0.3, 0.2)
    p.advance(np.zeros(2), zero_disturbance, 0.0, 1e-3)
    p.reset(x0)
    assert p.params is PAPER
    fresh = AnalyticPlant(PAPER)
    fresh.reset(x0)
    for plant in (p, fresh):
        for k in range(5):
            plant.advance(np.array([0.01, -0.01]), zero_disturbance, k * 1e-3, 1e-3)
    np.testing.assert_array_equal(p.sense(), fresh.sense())
    np.testing.assert_array_equal(p.position_xy(), fresh.position_xy())


# payload -----------------------------------------------------------------------------------------------
def test_payload_makes_the_body_of_mass_M_plus_mp_with_the_combined_centre_of_mass() -> None:
    """0.2 kg at 0.15 m: M' = 0.965 kg, l' = (0.765 · 0.1 + 0.2 · 0.15)/0.965 m; afterwards the
    plant evolves as one built on those parameters (on the slope it was on)."""
    M2, l2 = 0.965, (0.765 * 0.1 + 0.2 * 0.15) / 0.965
    x0 = state(theta=0.08, dx=0.2, dpsi=0.3)
    p = AnalyticPlant(PAPER)
    p.reset(x0)
    p.set_slope(0.1, 0.5)
    p.add_payload(0.2, 0.15)
    assert p.params.M == pytest.approx(M2, rel=1e-15) and p.params.l == pytest.approx(l2, rel=1e-15)
    built = AnalyticPlant(Params(M=M2, l=l2))
    built.reset(x0)
    built.set_slope(0.1, 0.5)
    for plant in (p, built):
        for k in range(10):
            plant.advance(np.array([0.02, 0.01]), zero_disturbance, k * 1e-3, 1e-3)
    np.testing.assert_allclose(p.sense(), built.sense(), rtol=1e-12, atol=1e-15)


def test_slope_pull_uses_the_payload_mass() -> None:
    """Payload first, then the slope: the along-floor pull is ((M' + 2m) a_t, M' l' a_t)."""
    M2, l2 = 0.965, (0.765 * 0.1 + 0.2 * 0.15) / 0.965
    alpha = 0.1
    a_t = -G * math.sin(alpha)
    J, I2 = m * r**2 / 2, M2 * l2**2 / 2
    A = np.array([[M2 + 2 * m + 2 * J / r**2, M2 * l2], [M2 * l2, M2 * l2**2 + I2]])
    want = np.linalg.solve(A, [(M2 + 2 * m) * a_t, M2 * l2 * a_t])
    p = AnalyticPlant(Params(C=0.0))
    p.reset(np.zeros(NX))
    p.add_payload(0.2, 0.15)
    p.set_slope(alpha, 0.0)
    np.testing.assert_allclose(_accel_no_reset(p, np.zeros(NX)), want, rtol=1e-4)


# push ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("theta", [0.0, 0.4])
def test_push_enters_as_the_heading_force_on_the_centre_of_mass(theta: float) -> None:
    """A world force F = (2, 1) N on a robot heading ψ = 0.4: F_h = 2 cos ψ + sin ψ, generalized
    forces (F_h, F_h l cos θ); its effect is the difference from the same plant without it."""
    psi = 0.4
    f_h = 2 * math.cos(psi) + math.sin(psi)
    want = np.linalg.solve(mass_matrix(theta), [f_h, f_h * l * math.cos(theta)])
    x0 = state(theta=theta, psi=psi)
    got = []
    for push in (lambda t: np.array([2.0, 1.0]), None):
        p = AnalyticPlant(Params(C=0.0))
        p.reset(x0)
        got.append(_accel_no_reset(p, x0, push=push, h=1e-6))
    np.testing.assert_allclose(got[0] - got[1], want, rtol=1e-4)


def test_a_push_across_the_heading_does_nothing() -> None:
    psi = 0.9
    x0 = state(theta=0.05, psi=psi, dx=0.1)
    side = np.array([-math.sin(psi), math.cos(psi)]) * 3.0  # to the left
    runs = []
    for push in (lambda t: side, None):
        p = AnalyticPlant(PAPER)
        p.reset(x0)
        for k in range(5):
            p.advance(np.zeros(2), zero_disturbance, k * 1e-3, 1e-3, push=push)
        runs.append(p.sense())
    np.testing.assert_allclose(runs[0], runs[1], rtol=1e-13, atol=1e-16)


def test_a_push_on_a_slope_adds_to_the_pull() -> None:
    """Both at once: Q = (F_h + (M + 2m) a_t, (F_h + M a_t) l) at θ = 0."""
    alpha, f = 0.1, 1.5
    a_t = -G * math.sin(alpha)
    want = np.linalg.solve(mass_matrix(0.0), [f + (M + 2 * m) * a_t, (f + M * a_t) * l])
    p = AnalyticPlant(Params(C=0.0))
    p.reset(np.zeros(NX))
    p.set_slope(alpha, 0.0)
    np.testing.assert_allclose(_accel_no_reset(p, np.zeros(NX), push=lambda t: np.array([f, 0.0])), want, rtol=1e-4)


# the floor path ------------------------------------------------------------------------------------------
def test_the_floor_path_follows_the_heading() -> None:
    """At constant speed v along a constant heading ψ (upright, C = 0, no torque): the axle moves
    v t (cos ψ, sin ψ) from its start."""
    v, psi = 0.4, -2.2
    p = AnalyticPlant(Params(C=0.0))
    p.reset(state(x=0.5, psi=psi, dx=v))
    for k in range(10):
        p.advance(np.zeros(2), zero_disturbance, k * 1e-3, 1e-3)
    want = (0.5 + v * 0.01) * np.array([math.cos(psi), math.sin(psi)])
    np.testing.assert_allclose(p.position_xy(), want, rtol=1e-12)
    assert p.sense()[S.X] == pytest.approx(0.5 + v * 0.01, rel=1e-12)


# failures ----------------------------------------------------------------------------------------------
def test_a_state_it_cannot_take_fails_with_its_reason_and_stays_failed() -> None:
    p = AnalyticPlant(PAPER)
    p.reset(state(dx=1e308))  # the first stage's x_w overflows into math.cos(inf)
    p.advance(np.zeros(2), zero_disturbance, 0.002, 0.001)
    assert p.failure_reason == "analytic model: state out of range at t = 0.0020 s (math domain error)"
    assert np.all(np.isnan(p.sense())) and np.all(np.isnan(p.position_xy()))
    p.advance(np.zeros(2), zero_disturbance, 0.003, 0.001)  # nothing more happens
    assert p.failure_reason.endswith("t = 0.0020 s (math domain error)")
    p.reset(np.zeros(NX))
    assert p.failure_reason == "" and np.array_equal(p.sense(), np.zeros(NX))


def test_an_input_that_overflows_ends_the_run_without_a_numpy_warning() -> None:
    """d(t) computed with numpy overflows to inf: the state leaves the model's range (reported
    with its reason), and numpy's overflow is not raised as a warning (the plant reports it)."""
    import warnings

    def huge(t: float) -> np.ndarray:
        return np.array([1e308, 1e308]) * 10.0  # inf, with numpy's overflow flag

    p = AnalyticPlant(PAPER)
    p.reset(np.zeros(NX))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p.advance(np.zeros(2), huge, 0.0, 0.001)
    assert p.failure_reason.startswith("analytic model: state out of range at t = 0.0000 s")
    assert np.all(np.isnan(p.sense()))


def test_a_state_that_overflows_to_inf_is_reported_not_finite_at_the_end_of_the_period() -> None:
    p = AnalyticPlant(PAPER)
    p.reset(state(dtheta=1e200))  # θ̇² overflows to inf: no exception, a non-finite state
    p.advance(np.zeros(2), zero_disturbance, 0.002, 0.001)
    assert p.failure_reason == "analytic model: state not finite at t = 0.0030 s"
    assert np.all(np.isnan(p.sense()))
    p.advance(np.zeros(2), zero_disturbance, 0.003, 0.001)
    assert p.failure_reason == "analytic model: state not finite at t = 0.0030 s"


def test_an_analytic_step_is_classical_rk4_on_eq5() -> None:
    """One period of the analytic plant (2 RK4 substeps, constant torques and disturbance) equals
    classical RK4 of `model.accelerations` (eq. 5) written out here, bit for bit: the plant's
    inlined stages do the same operations in the same order."""
    from twir_mj.signals.disturbances import Constant
    from twir_mj.model.equations import accelerations, coefficients

    x0 = np.array([0.1, 0.3, 0.2, 0.4, -0.5, 0.25])
    u, dist = np.array([0.15, -0.05]), (0.2, -0.1)
    plant = AnalyticPlant(PAPER, substeps=2)
    plant.reset(x0)
    plant.advance(u, Constant(dist), 0.0, 1e-3)
    k = coefficients(PAPER)
    tl, tr = float(u[0]) + dist[0], float(u[1]) + dist[1]

    def f(y: list[float]) -> tuple[float, ...]:
        return accelerations(k, y[S.THETA], y[S.DX], y[S.DTHETA], y[S.DPSI], tl, tr)

    y, h = x0.tolist(), 1e-3 / 2
    for _ in range(2):
        k1 = f(y)
        k2 = f([yi + h / 2 * ki for yi, ki in zip(y, k1)])
        k3 = f([yi + h / 2 * ki for yi, ki in zip(y, k2)])
        k4 = f([yi + h * ki for yi, ki in zip(y, k3)])
        y = [yi + h / 6 * (a + 2 * b + 2 * c + d) for yi, a, b, c, d in zip(y, k1, k2, k3, k4)]
    np.testing.assert_array_equal(plant.sense(), np.array(y))
