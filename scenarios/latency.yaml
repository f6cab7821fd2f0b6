# Latency: the torque reaches the wheels 3 control periods (3 ms) late, paper case 1 otherwise.
# Eq. (45)'s fast closed-loop pole (−625 s⁻¹, 1.6 ms) does not tolerate it: with 2 periods both
# laws behave as without latency; with 3 the observer law falls (0.26 s on the analytic plant) and
# plain LQR oscillates at up to 94 N·m (try `--controllers lqr,lqr_dob --plant analytic`).
# Per control period; the observer is told the torque actually applied.
description: "Case 1 with 3 ms actuation latency, LQR (45) + compound observer: falls"
duration: 4.0
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller: {kind: lqr_dob}
actuator: {latency_periods: 3}
