"""References against the paper and against geometry, not against themselves.

Each reference x_d(t), ẋ_d(t) is compared with its closed form written out here (the paper's
case-4 circle ψ_d = 0.25 t + π/2, x_d = 1.125 t, §4 (iv); the speed profile's trapezoid and
triangle; the figure-eight's heading), and each trajectory's floor path, integrated here from
ẋ_d (cos ψ_d, sin ψ_d), is compared with its geometry: where it is at known instants, which way
it turns, that it closes, its radius or corners. Closed-form values use only math/scipy.special.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.special import jn_zeros, struve

from twir_mj.signals.references import J0_FIRST_ZERO, Circle, FigureEight, RoundedSquare, Setpoint, SpeedProfile
from twir_mj.scenario.schema import load_scenario, parse_scenario
from twir_mj.sim.loop import simulate
from twir_mj.model.state import S

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
CASE4 = SCENARIOS / "paper_case4_tracking.yaml"


def floor_path(ref, T: float, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """(t, p): the floor path p(t) = ∫₀ᵗ ẋ_d (cos ψ_d, sin ψ_d) dτ from p(0) = 0, trapezoid rule
    (error ~ dt² per unit length: < 1e-6 m here, kinks included)."""
    n = math.ceil(T / dt)
    dt = T / n  # so that the last sample is at T
    t = np.arange(n + 1) * dt
    xd = np.array([ref(ti).x for ti in t])
    v = xd[:, S.DX][:, None] * np.stack([np.cos(xd[:, S.PSI]), np.sin(xd[:, S.PSI])], axis=1)
    p = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * (v[1:] + v[:-1]) * dt, axis=0)])
    return t, p


def at(t: np.ndarray, p: np.ndarray, ti: float) -> np.ndarray:
    """p(ti), linearly interpolated between samples."""
    return np.array([np.interp(ti, t, p[:, 0]), np.interp(ti, t, p[:, 1])])


def signed_area(p: np.ndarray) -> float:
    """Shoelace area of a closed polygon: > 0 when it is traversed counter-clockwise (turning left)."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# The paper's case 4 ------------------------------------------------------------------------------
def test_case4_scenario_is_the_papers_circle() -> None:
    """§4 (iv): ψ_d = 0.25 t + π/2, θ_d = 0, x_d = 1.125 t; so ẋ_d = 1.125 m/s, ψ̇_d = 0.25 rad/s,
    and ẋ_d(state) = (1.125, 0, 0.25, 0, 0, 0)."""
    ref = load_scenario(CASE4).reference.build()
    for t in (0.0, 0.001, 0.5, 3.0, 7.25, 20.0):
        s = ref(t)
        np.testing.assert_allclose(s.x, [1.125 * t, 0.0, 0.25 * t + math.pi / 2, 1.125, 0.0, 0.25], rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.dx, [1.125, 0.0, 0.25, 0.0, 0.0, 0.0], rtol=0, atol=1e-12)


def test_case4_starts_on_the_circles_velocity() -> None:
    """The paper prints no initial state for case 4; the scenario starts on the circle's velocity
    (ẋ = 1.125, ψ = π/2, ψ̇ = 0.25), tilted 0.1 rad (see its header)."""
    sc = load_scenario(CASE4)
    np.testing.assert_allclose(sc.initial_state.vector(), [0.0, 0.1, math.pi / 2, 1.125, 0.0, 0.25], rtol=0, atol=1e-15)
    assert sc.plant.perturbation == "case3" and sc.controller.kind == "tracking_dob"


def test_circle_floor_path_turns_left_and_closes_with_radius_v_over_omega() -> None:
    """ψ̇_d = ω > 0 turns left (counter-clockwise): from the origin heading north (ψ0 = π/2) the
    centre is R = v/ω = 4.5 m to the west, p(t) = R (cos ωt − 1, sin ωt); a quarter lap (t = 2π s)
    ends at (−4.5, 4.5) heading west; the lap closes at 2π/ω = 8π s."""
    ref = load_scenario(CASE4).reference.build()
    T = 2 * math.pi / 0.25
    t, p = floor_path(ref, T, dt=2e-3)
    R = 1.125 / 0.25
    closed = R * np.stack([np.cos(0.25 * t) - 1, np.sin(0.25 * t)], axis=1)
    np.testing.assert_allclose(p, closed, rtol=0, atol=1e-5)
    np.testing.assert_allclose(at(t, p, 2 * math.pi), [-4.5, 4.5], atol=1e-5)
    assert ref(2 * math.pi).x[S.PSI] == pytest.approx(math.pi)
    np.testing.assert_allclose(np.linalg.norm(p - [-R, 0.0], axis=1), R, atol=1e-5)
    np.testing.assert_allclose(p[-1], [0.0, 0.0], atol=1e-5)
    assert signed_area(p) == pytest.approx(math.pi * R**2, rel=1e-4)  # > 0: counter-clockwise


@pytest.mark.parametrize("speed, yaw_rate, psi0", [(0.8, -0.5, 0.3), (0.5, 2.0, -1.0)])
def test_circle_of_any_sign_has_its_centre_on_the_side_it_turns_to(speed: float, yaw_rate: float, psi0: float) -> None:
    """Centre at (v/ω)(−sin ψ0, cos ψ0): left of the start for ω > 0, right for ω < 0."""
    ref = Circle(speed=speed, yaw_rate=yaw_rate, psi0=psi0)
    t, p = floor_path(ref, 2 * math.pi / abs(yaw_rate), dt=1e-3)
    centre = speed / yaw_rate * np.array([-math.sin(psi0), math.cos(psi0)])
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), abs(speed / yaw_rate), atol=1e-5)
    assert math.copysign(1.0, signed_area(p)) == math.copysign(1.0, yaw_rate)
    for ti in (0.0, 1.3):
        s = ref(ti)
        assert s.x[S.PSI] == pytest.approx(psi0 + yaw_rate * ti, abs=1e-12)
        assert s.x[S.X] == pytest.approx(speed * ti, abs=1e-12)


def _case4(duration: float):
    data = yaml.safe_load(CASE4.read_text())
    assert data["duration"] == 20.0  # the key edited below exists (a dict edit cannot miss silently)
    return parse_scenario(data | {"duration": duration}, str(CASE4), default_name="paper_case4_tracking")


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_case4_run_logs_the_papers_reference_and_drives_left_on_the_circle(plant: str) -> None:
    """1 s of case 4: x_ref is the paper's reference at every t_k; the robot's floor path stays
    within 6 cm of the reference circle R (cos 0.25 t − 1, sin 0.25 t) (the tracking error while
    it recovers from the 0.1 rad tilt is ~4 cm) and ends left of its start (x_w ≈ −0.14 m, where a
    right turn would give +0.14 m)."""
    r = simulate(_case4(1.0), plant)
    assert r.status == "completed" and len(r.t) == 1001
    t = r.t
    np.testing.assert_allclose(r.x_ref[:, S.PSI], 0.25 * t + math.pi / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.x_ref[:, S.X], 1.125 * t, rtol=0, atol=1e-12)
    circle = 4.5 * np.stack([np.cos(0.25 * t) - 1, np.sin(0.25 * t)], axis=1)
    assert np.linalg.norm(r.pos_xy - circle, axis=1).max() < 0.06
    assert r.pos_xy[-1, 0] < -0.1


# Speed profile -----------------------------------------------------------------------------------
def _trapezoid(t: float, d: float, vmax: float, a: float) -> tuple[float, float, float]:
    """(s, v, acc) of the trapezoid from rest at t = 0, written out by hand (vmax² < d a)."""
    ta = vmax / a
    tc = (d - vmax**2 / a) / vmax
    T = 2 * ta + tc
    if t <= 0:
        return 0.0, 0.0, 0.0
    if t < ta:
        return 0.5 * a * t * t, a * t, a
    if t < ta + tc:
        return 0.5 * vmax * ta + vmax * (t - ta), vmax, 0.0
    if t < T:
        return d - 0.5 * a * (T - t) ** 2, a * (T - t), -a
    return d, 0.0, 0.0


def test_trapezoidal_speed_profile_matches_its_closed_form() -> None:
    """2 m at ≤ 0.5 m/s and ±0.5 m/s²: 1 s up to 0.5 m/s (0.25 m), 3 s cruise (1.5 m), 1 s down:
    5 s in all, then at rest at exactly 2 m. Shifted by t_start = 0.5 s, x0 = 1 m, heading 0.7."""
    ref = SpeedProfile(distance=2.0, max_speed=0.5, max_accel=0.5, t_start=0.5, psi0=0.7, x0=1.0)
    assert ref.peak_speed == 0.5 and ref.duration == pytest.approx(5.0, abs=1e-12)
    for t in (0.0, 0.5, 0.9, 1.5, 1.7, 3.0, 4.5, 4.9, 5.5, 6.0, 9.0):
        s, v, acc = _trapezoid(t - 0.5, 2.0, 0.5, 0.5)
        sample = ref(t)
        np.testing.assert_allclose(sample.x, [1.0 + s, 0.0, 0.7, v, 0.0, 0.0], rtol=0, atol=1e-12, err_msg=str(t))
        np.testing.assert_allclose(sample.dx, [v, 0.0, 0.0, acc, 0.0, 0.0], rtol=0, atol=1e-12, err_msg=str(t))
    assert ref(1.5).x[S.X] == pytest.approx(1.25) and ref(4.5).x[S.X] == pytest.approx(2.75)
    assert ref(5.5).x[S.X] == 3.0 and ref(100.0).x[S.X] == 3.0


def test_triangular_speed_profile_peaks_at_sqrt_distance_times_accel_and_stops_at_the_distance() -> None:
    """0.1 m with a = 0.5 m/s² never reaches 0.5 m/s: it accelerates for √(d/a) = 0.4472 s to
    √(d a) = 0.2236 m/s (0.05 m, half the way), decelerates symmetrically and rests at 0.1 m
    after 2√(d/a) = 0.8944 s."""
    d, a = 0.1, 0.5
    ref = SpeedProfile(distance=d, max_speed=0.5, max_accel=a)
    vp, th = math.sqrt(d * a), math.sqrt(d / a)
    assert ref.peak_speed == pytest.approx(vp, abs=1e-15)
    assert ref.duration == pytest.approx(2 * th, abs=1e-12)
    t = np.linspace(0.0, 1.2, 2401)
    x = np.array([ref(ti).x for ti in t])
    dx = np.array([ref(ti).dx for ti in t])
    rem = np.clip(2 * th - t, 0, None)  # time left to rest
    s_closed = np.where(t < th, 0.5 * a * t**2, np.where(t < 2 * th, d - 0.5 * a * rem**2, d))
    v_closed = np.where(t < th, a * t, np.where(t < 2 * th, a * rem, 0.0))
    acc_closed = np.where(t < th, a, np.where(t < 2 * th, -a, 0.0))
    acc_closed[0] = 0.0  # at rest at t_start
    np.testing.assert_allclose(x[:, S.X], s_closed, rtol=0, atol=1e-12)
    np.testing.assert_allclose(x[:, S.DX], v_closed, rtol=0, atol=1e-12)
    np.testing.assert_allclose(dx[:, S.DX], acc_closed, rtol=0, atol=1e-12)
    assert x[:, S.DX].max() == pytest.approx(vp, abs=1e-3)
    assert x[:, S.DX].max() < 0.5  # the cruise speed is never reached
    assert ref(th).x[S.X] == pytest.approx(d / 2, abs=1e-12)
    assert ref(2 * th).x[S.X] == d and ref(5.0).x[S.X] == d and ref(5.0).x[S.DX] == 0.0


def test_speed_profile_at_the_boundary_between_triangle_and_trapezoid() -> None:
    """d = vmax²/a: the peak is exactly vmax, no cruise; 2 vmax/a to rest at d."""
    ref = SpeedProfile(distance=0.5, max_speed=0.5, max_accel=0.5)
    assert ref.peak_speed == pytest.approx(0.5) and ref.duration == pytest.approx(2.0)
    assert ref(1.0).x[S.X] == pytest.approx(0.25) and ref(2.0).x[S.X] == 0.5


# Figure-eight ------------------------------------------------------------------------------------
def test_figure_eight_heading_and_its_closing_amplitude() -> None:
    """ψ_d = ψ0 + c sin(2π t/T), ψ̇_d = c (2π/T) cos(2π t/T), speed constant; c = the first zero of
    J0 (scipy.special.jn_zeros), which is what closes the path."""
    assert J0_FIRST_ZERO == pytest.approx(jn_zeros(0, 1)[0], abs=1e-15)
    ref = FigureEight(speed=0.5, period=20.0, psi0=0.4, x0=0.3)
    c, om = jn_zeros(0, 1)[0], 2 * math.pi / 20.0
    for t in (0.0, 1.0, 5.0, 12.5, 19.0):
        s = ref(t)
        expected = [0.3 + 0.5 * t, 0.0, 0.4 + c * math.sin(om * t), 0.5, 0.0, c * om * math.cos(om * t)]
        np.testing.assert_allclose(s.x, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.dx[[S.DX, S.DPSI]], [0.0, -c * om**2 * math.sin(om * t)], rtol=0, atol=1e-12)


def test_figure_eight_floor_path_closes_and_stands_on_its_start_to_the_left() -> None:
    """With ψ0 = 0, ∫₀^{T/2} (cos, sin)(c sin ωτ) dτ = (T/2)(J0(c), H0(c)) (Bessel, Struve): at
    half period the robot is (0, v T H0(c)/2) = (0, 0.3749 v T), straight left of the start — the
    top of the "8", whose height the docstring gives as ≈ 0.375 v T; at T it is back at the start."""
    v, T = 0.5, 20.0
    t, p = floor_path(FigureEight(speed=v, period=T), T)
    height = v * T * struve(0, jn_zeros(0, 1)[0]) / 2
    assert height == pytest.approx(0.375 * v * T, rel=1e-3)
    np.testing.assert_allclose(at(t, p, T / 2), [0.0, height], atol=1e-5)
    np.testing.assert_allclose(p[-1], [0.0, 0.0], atol=1e-5)
    assert p[:, 1].max() == pytest.approx(height, abs=1e-5) and p[:, 1].min() > -1e-9  # all on the left
    # ψ_d is symmetric about T/4, so p(T/4) is the midpoint of p(0) and p(T/2): the crossing at
    # mid-height, passed again at 3T/4. The lower lobe ([0, T/4] ∪ [3T/4, T], ψ̇_d > 0 first) is
    # run counter-clockwise, the upper one ([T/4, 3T/4]) clockwise.
    np.testing.assert_allclose(at(t, p, T / 4), [0.0, height / 2], atol=1e-5)
    np.testing.assert_allclose(at(t, p, 3 * T / 4), [0.0, height / 2], atol=1e-5)
    q1, q3 = np.searchsorted(t, T / 4), np.searchsorted(t, 3 * T / 4)
    assert signed_area(np.concatenate([p[q3:], p[: q1 + 1]])) > 0.1 > -0.1 > signed_area(p[q1 : q3 + 1])


# Rounded square ----------------------------------------------------------------------------------
@pytest.mark.parametrize("speed, side, radius", [(0.5, 1.0, 0.3), (0.8, 2.0, 0.5)])
def test_rounded_square_is_a_closed_left_turning_path_with_corners_of_its_radius(
    speed: float, side: float, radius: float
) -> None:
    """From the origin heading east: a side to (L, 0), a quarter circle left about (L, r) to
    (L + r, r) heading north, …; the corner centres are (L, r), (L, r + L), (0, r + L), (0, r);
    perimeter 4 L + 2π r, after which it is back at the origin heading east (ψ0 + 2π)."""
    ref = RoundedSquare(speed=speed, side=side, radius=radius)
    L, r = side, radius
    perimeter = 4 * L + 2 * math.pi * r
    lap = perimeter / speed
    t, p = floor_path(ref, lap, dt=1e-3 * 0.5 / speed)
    s = speed * t
    np.testing.assert_allclose(p[-1], [0.0, 0.0], atol=1e-5)
    assert ref(lap).x[S.PSI] == pytest.approx(2 * math.pi, abs=1e-9)
    assert ref(lap).x[S.X] == pytest.approx(perimeter, abs=1e-12)  # x_d is the path length
    np.testing.assert_allclose(at(t, p, L / speed), [L, 0.0], atol=1e-5)
    np.testing.assert_allclose(at(t, p, (L + math.pi * r / 2) / speed), [L + r, r], atol=1e-5)
    centres = [(L, r), (L, r + L), (0.0, r + L), (0.0, r)]
    leg = L + math.pi * r / 2
    for i, centre in enumerate(centres):
        on_corner = (s > i * leg + L + 1e-6) & (s < (i + 1) * leg - 1e-6)
        assert on_corner.sum() > 50
        np.testing.assert_allclose(np.linalg.norm(p[on_corner] - centre, axis=1), r, atol=1e-5)
        yaw = np.array([ref(ti).x[S.DPSI] for ti in t[on_corner][::10]])
        np.testing.assert_allclose(yaw, speed / r, rtol=1e-12)
        on_side = (s > i * leg + 1e-6) & (s < i * leg + L - 1e-6)
        assert all(ref(ti).x[S.DPSI] == 0.0 for ti in t[on_side][::50])
    # bounding box [−r, L + r] × [0, L + 2r], area of the rounded square L² + 4 L r + π r², > 0: left turns
    assert p[:, 0].min() == pytest.approx(-r, abs=1e-5) and p[:, 0].max() == pytest.approx(L + r, abs=1e-5)
    assert p[:, 1].min() == pytest.approx(0.0, abs=1e-5) and p[:, 1].max() == pytest.approx(L + 2 * r, abs=1e-5)
    assert signed_area(p) == pytest.approx(L * L + 4 * L * r + math.pi * r * r, rel=1e-4)


def test_rounded_square_heading_steps_a_quarter_turn_per_corner() -> None:
    """ψ_d on the k-th side is ψ0 + k π/2; on a corner it grows as (s − start)/r."""
    ref = RoundedSquare(speed=0.5, side=1.0, radius=0.3, psi0=-0.2)
    leg = 1.0 + math.pi * 0.3 / 2
    for k in range(5):
        assert ref((k * leg + 0.5) / 0.5).x[S.PSI] == pytest.approx(-0.2 + k * math.pi / 2, abs=1e-12)
        mid_corner = (k * leg + 1.0 + math.pi * 0.3 / 4) / 0.5
        assert ref(mid_corner).x[S.PSI] == pytest.approx(-0.2 + k * math.pi / 2 + math.pi / 4, abs=1e-9)


def test_rounded_square_derivatives_on_sides_and_corners() -> None:
    """ẋ_d = (v, 0, ψ̇_d, 0, 0, 0): constant speed (no acceleration), ψ̇_d = 0 on a side and v/r on
    a corner, ψ̈_d = 0 almost everywhere (the steps at the corner ends are not sampled)."""
    ref = RoundedSquare(speed=0.5, side=1.0, radius=0.3)
    for t, w in ((0.5, 0.0), (2.5, 0.5 / 0.3), (3.5, 0.0)):
        s = ref(t)
        np.testing.assert_allclose(s.dx, [0.5, 0.0, w, 0.0, 0.0, 0.0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.x[S.DX :], [0.5, 0.0, w], rtol=0, atol=1e-12)


def test_setpoint_is_constant_with_zero_rates() -> None:
    ref = Setpoint(x=1.5, theta=0.1, psi=0.4)
    for t in (0.0, 3.0, 1e4):
        s = ref(t)
        np.testing.assert_array_equal(s.x, [1.5, 0.1, 0.4, 0.0, 0.0, 0.0])
        np.testing.assert_array_equal(s.dx, np.zeros(6))


BAD_LIMITS = [
    {"distance": 0.0},
    {"distance": -1.0},
    {"max_speed": 0.0},
    {"max_speed": -0.5},
    {"max_accel": 0.0},
    {"max_accel": -2.0},
]


@pytest.mark.parametrize("bad", BAD_LIMITS)
def test_speed_profile_rejects_non_positive_limits(bad: dict) -> None:
    with pytest.raises(ValueError, match=r"^distance, max_speed and max_accel must be positive$"):
        SpeedProfile(**({"distance": 2.0, "max_speed": 0.5, "max_accel": 0.5} | bad))
