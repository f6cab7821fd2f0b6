# The heavier research platform (robots/heavy.yaml: 3.5 kg body, 0.08 m wheels, explicit
# inertias) from a 0.1 rad tilt to x = 1 m, ψ = 0.4 rad. The gain is designed for this robot,
# LQR on its own eq. (13) A, B (poles about −20, −19, −10, −3.2, −1 ± 0.0j /s), with the
# compound disturbance observer (eq. 16, 24, 31); the paper's K (45) was designed for 0.765 kg.
description: "heavy robot: setpoint from a tilt, LQR designed for it + compound observer"
duration: 10.0
control_period: 0.001
robot: heavy
initial_state: {theta: 0.1}
reference: {kind: setpoint, x: 1.0, psi: 0.4}
controller:
  kind: lqr_dob
  gain: {lqr: {Q: [1.0, 10.0, 1.0, 0.1, 0.1, 0.1], R: [1.0, 1.0]}}
