"""The planted bugs of benchmarks/mutation_score.py `planted`: one hand-written edit of the library
per bug of a class the tests must catch, and the tests that must fail with it (docs/testing.md)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Planted", "PLANTED"]


@dataclass(frozen=True)
class Planted:
    key: str
    what: str
    edits: tuple[tuple[str, str, str], ...]  # (file, old text, new text); old must occur exactly once
    tests: tuple[str, ...]  # node ids that must fail with the bug


T = "tests/test_timing.py::"
PLANTED: tuple[Planted, ...] = (
    # Timing inside a control period -----------------------------------------------------------------
    Planted(
        "P1",
        "d_true logged one period late",
        (
            ("twir_mj/sim/environment.py", "T.t_d[kb, 0], T.t_push[kb, 0]", "T.t_d[max(kb - 1, 0), 0], T.t_push[kb, 0]"),
        ),
        (
            T + "test_step_torque_is_logged_on_the_rows_of_its_half_open_interval",
            "tests/test_cli.py::test_run_writes_log_and_summary_by_the_contract",
        ),
    ),
    Planted(
        "P2",
        "plant integrates over the next period's d(t), pushes (t0 shifted by T_s)",
        (
            (
                "twir_mj/sim/environment.py",
                "inputs = (T.t_in[kb, 0], None if T.t_in_push is None else T.t_in_push[kb, 0])",
                "inputs = (T.t_in[min(kb + 1, len(T.t_in) - 1), 0], None if T.t_in_push is None else T.t_in_push[kb, 0])",
            ),
        ),
        (
            T + "test_an_input_switched_on_mid_period_acts_within_that_period",
        ),
    ),
    Planted(
        "P3",
        "MuJoCo samples d(t) one physics step late",
        (
            ("twir_mj/sim/tables.py", "np.arange(substeps)[None, :] * h  # t0 + i h", "(np.arange(substeps) + 1)[None, :] * h"),
        ),
        (
            T + "test_an_input_switched_on_at_a_control_instant_acts_from_that_instant",
        ),
    ),
    Planted(
        "P4",
        "MuJoCo samples d(t) one physics step early",
        (
            ("twir_mj/sim/tables.py", "np.arange(substeps)[None, :] * h  # t0 + i h", "(np.arange(substeps) - 1)[None, :] * h"),
        ),
        (
            T + "test_an_input_switched_on_mid_period_acts_within_that_period",
        ),
    ),
    Planted(
        "P5",
        "analytic RK4 stages start one substep late",
        (
            ("twir_mj/plants/analytic.py", "t = t0 + j * h", "t = t0 + (j + 1) * h"),
        ),
        (
            T + "test_an_input_switched_off_at_a_control_instant_acts_until_that_instant",
        ),
    ),
    Planted(
        "P6",
        "d̂ logged from the previous instant",
        (
            (
                "twir_mj/sim/period.py",
                "        c0 = time.perf_counter()\n        u = controller.step(obs.t, obs.x, obs.ref)\n",
                "        d_prev = controller.d_hat.copy()\n        c0 = time.perf_counter()\n        u = controller.step(obs.t, obs.x, obs.ref)\n",
            ),
            ("twir_mj/sim/period.py", "run_log.command(obs.k, u, controller.d_hat,", "run_log.command(obs.k, u, d_prev,"),
        ),
        (
            T + "test_observer_estimate_reacts_to_a_step_in_the_row_after_it_acts",
            "tests/test_cli.py::test_run_writes_log_and_summary_by_the_contract",
        ),
    ),
    Planted(
        "P7",
        "controller compensates with the previous instant's d̂",
        (
            (
                "twir_mj/controllers/paper.py",
                "        if not self._first:\n            self.d_hat = self.observer.update(x, self._u)",
                "        d_prev = self.d_hat\n        if not self._first:\n            self.d_hat = self.observer.update(x, self._u)",
            ),
            (
                "twir_mj/controllers/paper.py",
                "self._u = self.law.command(t, x, ref) - self.d_hat",
                "self._u = self.law.command(t, x, ref) - d_prev",
            ),
        ),
        (
            T + "test_observer_estimate_reacts_to_a_step_in_the_row_after_it_acts",
            "tests/test_control.py::test_observer_sees_a_disturbance_in_the_instant_after_the_period_it_acts_in",
        ),
    ),
    Planted(
        "P8",
        "latency one period too long",
        (
            (
                "twir_mj/sim/conditions.py",
                "for _ in range(self.latency_periods))",
                "for _ in range(self.latency_periods + 1))",
            ),
        ),
        (
            T + "test_latency_holds_the_command_whole_periods_and_the_plant_and_observer_get_what_is_held",
        ),
    ),
    Planted(
        "P9",
        "plant holds the command, not the applied torque",
        (
            ("twir_mj/sim/period.py", "self.fleet.obs[0] = env.advance(u_applied)", "self.fleet.obs[0] = env.advance(u)"),
        ),
        (
            T + "test_torque_limit_clips_what_the_plant_holds_not_what_is_logged_as_commanded",
            T + "test_latency_holds_the_command_whole_periods_and_the_plant_and_observer_get_what_is_held",
        ),
    ),
    Planted(
        "P10",
        "controller not told the applied torque (run_loop skips note_applied)",
        (
            (
                "twir_mj/sim/period.py",
                "        controller.note_applied(u_applied)\n        return u_applied\n",
                "        pass  # controller.note_applied(u_applied)\n        return u_applied\n",
            ),
        ),
        (
            "tests/test_scenarios_library.py::test_observer_integrates_the_applied_not_the_commanded_torque",
            T + "test_torque_limit_clips_what_the_plant_holds_not_what_is_logged_as_commanded",
            T + "test_latency_holds_the_command_whole_periods_and_the_plant_and_observer_get_what_is_held",
        ),
    ),
    Planted(
        "P11",
        "u_applied logged one row late",
        (
            ("twir_mj/sim/period.py", "run_log.u_applied[k] = u_applied", "run_log.u_applied[min(k + 1, run_log.n_rows - 1)] = u_applied"),
        ),
        (
            T + "test_torque_limit_clips_what_the_plant_holds_not_what_is_logged_as_commanded",
        ),
    ),
    Planted(
        "P12",
        "payload from the first t_k > t (not ≥)",
        (
            ("twir_mj/sim/conditions.py", "t >= self.payload.t - EVENT_TIME_TOL", "t > self.payload.t + EVENT_TIME_TOL"),
        ),
        (
            T + "test_payload_acts_from_the_first_control_instant_at_or_after_its_time",
        ),
    ),
    Planted(
        "P13",
        "friction change from the first t_k > t (not ≥)",
        (
            ("twir_mj/sim/conditions.py", "t >= fc.t - EVENT_TIME_TOL", "t > fc.t + EVENT_TIME_TOL"),
        ),
        (
            T + "test_friction_change_acts_from_the_first_control_instant_at_or_after_its_time",
        ),
    ),
    Planted(
        "P14",
        "push over (t_on, t_on + duration]",
        (
            (  # the tables every tabled run reads (signals.sampling), and the scalar call the others make
                "twir_mj/signals/sampling.py",
                "on = (part.t_on <= t) & (t < part.t_on + part.duration)",
                "on = (part.t_on < t) & (t <= part.t_on + part.duration)",
            ),
            (
                "twir_mj/signals/disturbances.py",
                "on = self.t_on <= t < self.t_on + self.duration",
                "on = self.t_on < t <= self.t_on + self.duration",
            ),
        ),
        (
            T + "test_push_is_logged_on_the_rows_of_its_half_open_interval",
        ),
    ),
    Planted(
        "P15",
        "step torque over (t_on, t_off]",
        (
            ("twir_mj/signals/sampling.py", "on = (part.t_on <= t) & (t < part.t_off)", "on = (part.t_on < t) & (t <= part.t_off)"),
            ("twir_mj/signals/disturbances.py", "on = self.t_on <= t < self.t_off", "on = self.t_on < t <= self.t_off"),
        ),
        (
            T + "test_step_torque_is_logged_on_the_rows_of_its_half_open_interval",
        ),
    ),
    Planted(
        "P16",
        "reference sampled at t_{k+1}",
        (
            ("twir_mj/sim/environment.py", "ref, d_true = self.reference(t), self._d_true(t)",
             "ref, d_true = self.reference(t + self.control_period), self._d_true(t)"),
        ),
        (
            T + "test_a_speed_ramp_reference_is_logged_at_t_k_and_acted_on_in_the_same_row",
        ),
    ),
    # References -------------------------------------------------------------------------------------
    Planted(
        "R1",
        "circle turns the other way (consistently: ψ_d, ψ̇_d, ẋ_d)",
        (
            (
                "twir_mj/scenario/signal_specs.py",
                "references.Circle(self.speed, self.yaw_rate,",
                "references.Circle(self.speed, -self.yaw_rate,",
            ),
        ),
        (
            "tests/test_references.py::test_case4_scenario_is_the_papers_circle",
            "tests/test_references.py::test_circle_floor_path_turns_left_and_closes_with_radius_v_over_omega",
            "tests/test_references.py::test_case4_run_logs_the_papers_reference_and_drives_left_on_the_circle",
        ),
    ),
    Planted(
        "R2",
        "circle: ψ_d = ψ0 − ω t",
        (
            (
                "twir_mj/signals/references.py",
                "xd[S.PSI] = self.psi0 + self.yaw_rate * t",
                "xd[S.PSI] = self.psi0 - self.yaw_rate * t",
            ),
        ),
        (
            "tests/test_references.py::test_case4_scenario_is_the_papers_circle",
            "tests/test_references.py::test_circle_of_any_sign_has_its_centre_on_the_side_it_turns_to",
        ),
    ),
    Planted(
        "R3",
        "speed profile: triangle peaks at max_speed",
        (
            (
                "twir_mj/signals/references.py",
                "return min(self.max_speed, float(np.sqrt(self.distance * self.max_accel)))",
                "return self.max_speed",
            ),
        ),
        (
            "tests/test_references.py::test_triangular_speed_profile_peaks_at_sqrt_distance_times_accel_and_stops_at_the_distance",
        ),
    ),
    Planted(
        "R4",
        "speed profile: triangle peak √(2 d a)",
        (
            (
                "twir_mj/signals/references.py",
                "float(np.sqrt(self.distance * self.max_accel))",
                "float(np.sqrt(2 * self.distance * self.max_accel))",
            ),
        ),
        (
            "tests/test_references.py::test_triangular_speed_profile_peaks_at_sqrt_distance_times_accel_and_stops_at_the_distance",
        ),
    ),
    Planted(
        "R5",
        "speed profile: deceleration ½ a → a",
        (
            (
                "twir_mj/signals/references.py",
                "s, v, acc = self.distance - 0.5 * a * rem**2, a * rem, -a",
                "s, v, acc = self.distance - a * rem**2, a * rem, -a",
            ),
        ),
        (
            "tests/test_references.py::test_trapezoidal_speed_profile_matches_its_closed_form",
        ),
    ),
    Planted(
        "R6",
        "rounded square turns right (consistently)",
        (
            ("twir_mj/signals/references.py", "psi = self.psi0 + 0.5 * np.pi * n", "psi = self.psi0 - 0.5 * np.pi * n"),
            (
                "twir_mj/signals/references.py",
                "            w = v / self.radius\n            psi += (r - self.side) / self.radius",
                "            w = -v / self.radius\n            psi -= (r - self.side) / self.radius",
            ),
        ),
        (
            "tests/test_references.py::test_rounded_square_is_a_closed_left_turning_path_with_corners_of_its_radius",
        ),
    ),
    Planted(
        "R7",
        "figure-eight amplitude 2.4 (not the zero of J0)",
        (
            ("twir_mj/signals/references.py", "J0_FIRST_ZERO = 2.404825557695773", "J0_FIRST_ZERO = 2.4"),
        ),
        (
            "tests/test_references.py::test_figure_eight_heading_and_its_closing_amplitude",
        ),
    ),
    # Metrics ----------------------------------------------------------------------------------------
    Planted(
        "M1",
        "final window 2 s",
        (
            ("twir_mj/output/metrics.py", "FINAL_WINDOW = 1.0", "FINAL_WINDOW = 2.0"),
        ),
        (
            "tests/test_metrics.py::test_tracking_errors_rms_max_and_final_second",
        ),
    ),
    Planted(
        "M2",
        "final window excludes t_end − 1 s",
        (
            (
                "twir_mj/output/metrics.py",
                "tail = result.t >= result.t_end - window",
                "tail = result.t > result.t_end - window",
            ),
        ),
        (
            "tests/test_metrics.py::test_tracking_errors_rms_max_and_final_second",
        ),
    ),
    Planted(
        "M3",
        "torque rate not divided by T_s",
        (
            (
                "twir_mj/output/metrics.py",
                "du = np.diff(result.u, axis=0) / sc.control_period",
                "du = np.diff(result.u, axis=0)",
            ),
        ),
        (
            "tests/test_metrics.py::test_torque_figures",
        ),
    ),
    Planted(
        "M4",
        "d̂ error from t > 2 s",
        (
            ("twir_mj/output/metrics.py", "after = result.t >= t_from", "after = result.t > t_from"),
        ),
        (
            "tests/test_metrics.py::test_observer_error_counts_rows_from_2_s_on_over_both_wheels",
        ),
    ),
    Planted(
        "M5",
        "settling one row early",
        (
            ("twir_mj/output/metrics.py", "return float(t[outside[-1] + 1])", "return float(t[outside[-1]])"),
        ),
        (
            "tests/test_metrics.py::test_settling_times_of_known_errors",
        ),
    ),
    Planted(
        "M6",
        "θ settling band 0.02 rad",
        (
            (
                "twir_mj/output/metrics.py",
                '"theta": settling_time(result.t, e[:, S.THETA], 0.01)',
                '"theta": settling_time(result.t, e[:, S.THETA], 0.02)',
            ),
        ),
        (
            "tests/test_metrics.py::test_settling_times_of_known_errors",
        ),
    ),
    Planted(
        "M7",
        "NaN figures written as NaN",
        (
            ("twir_mj/output/metrics.py", "return float(v) if math.isfinite(v) else None", "return float(v)"),
        ),
        (
            "tests/test_metrics.py::test_non_finite_figures_are_null_and_the_rest_stay",
        ),
    ),
    Planted(
        "M8",
        "max torque without abs",
        (
            (
                "twir_mj/output/metrics.py",
                '"max_abs_torque": finite(np.max(np.abs(result.u)))',
                '"max_abs_torque": finite(np.max(result.u))',
            ),
        ),
        (
            "tests/test_metrics.py::test_torque_figures",
        ),
    ),
    # Weak tests rewritten ---------------------------------------------------------------------------
    Planted(
        "W1",
        "observer A_d = I + T_s Aᵀ",
        (
            ("twir_mj/controllers/paper.py", "self.Ad = np.eye(NX) + Ts * A", "self.Ad = np.eye(NX) + Ts * A.T"),
        ),
        (
            "tests/test_control.py::test_observer_initialisation_follows_the_algorithm",
        ),
    ),
    Planted(
        "W2",
        "observer B_d = 2 T_s B",
        (
            ("twir_mj/controllers/paper.py", "self.Bd = Ts * B", "self.Bd = 2 * Ts * B"),
        ),
        (
            "tests/test_control.py::test_observer_initialisation_follows_the_algorithm",
        ),
    ),
    Planted(
        "W3",
        "torque force on x scaled by cos θ (invisible at θ = 0 and with u = 0)",
        (
            ("twir_mj/model/equations.py", "f_x = tau_sum / k.r", "f_x = tau_sum * c / k.r"),
        ),
        (
            "tests/test_model.py::test_power_balance_wheel_torques_minus_viscous_friction",
        ),
    ),
    Planted(
        "W4",
        "tracking feedforward halved",
        (
            (
                "twir_mj/controllers/paper.py",
                "self._pinv_b = np.linalg.solve(self.B.T @ self.B, self.B.T)",
                "self._pinv_b = 0.5 * np.linalg.solve(self.B.T @ self.B, self.B.T)",
            ),
        ),
        (
            "tests/test_control.py::test_tracking_feedforward_on_the_case4_circle_is_the_wheel_friction",
        ),
    ),
)
