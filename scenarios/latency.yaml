# Latency: the torque reaches the wheels 3 control periods (3 ms) late, paper case 1 otherwise.
# Plain LQR (45) survives 3 periods (falls at 5); the observer law falls at 3: its d̂ differentiates
# the state against a model without the delay (try `--controllers lqr,lqr_dob`).
# Per control period; the observer is told the torque actually applied.
description: "Case 1 with 3 ms actuation latency, LQR (45) + compound observer: falls"
duration: 4.0
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller: {kind: lqr_dob}
actuator: {latency_periods: 3}
