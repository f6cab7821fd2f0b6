# Paper case 3 (§4, item iii): uncertain model (ΔM = 1.235, Δm = 0.01, Δl = 0.1, Δd = 0.105,
# Δr = 0.017: the plant is built from the perturbed parameters, the controller keeps the
# nominal ones) and the unknown input disturbance of eq. (46); controller (31) with the
# compound disturbance observer and the printed gain of eq. (45).
description: "Case 3: perturbed plant + eq. (46) disturbance, LQR (45) + compound observer (31)"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: case3}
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
