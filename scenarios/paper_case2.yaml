# Paper case 2 (§4, item ii): certain model with the unknown input disturbance of eq. (46);
# controller (31) = LQR of eq. (45) with the compound disturbance observer.
description: "Case 2: nominal plant + eq. (46) disturbance, LQR (45) + compound observer (31)"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: none}
initial_state: {x: 0.0, theta: 0.3, psi: 0.0}
reference: {kind: setpoint, x: 1.5, theta: 0.0, psi: 0.4}
controller: {kind: lqr_dob, gain: paper_eq45}
disturbances:
  # eq. (46): d = [0.3 sin(t + π/6) + 0.2, 0.4 sin(2t + π/4) − 0.2] N·m, unknown to the controller
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
