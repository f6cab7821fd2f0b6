# The heavy robot (robots/heavy.yaml) whose true plant is not its description: an explicit
# perturbation (a 0.8 kg battery pack higher up: ΔM = 0.8 kg, Δl = 0.03 m, and worn bearings:
# ΔC = 0.01 N·m·s/rad; its explicit inertias scale with the mass, ×4.3/3.5) and a step input disturbance of
# 0.1 N·m on each wheel from t = 2 s. The controller is designed on the nominal robot, as in the
# paper's case 3; the compound observer (eq. 16, 24, 31) estimates what the model misses.
description: "heavy robot, perturbed plant (mapping of Δ) and a constant disturbance, LQR + observer"
duration: 10.0
control_period: 0.001
robot: heavy
plant:
  perturbation: {M: 0.8, l: 0.03, C: 0.01}
initial_state: {theta: 0.1}
reference: {kind: setpoint, x: 1.0, psi: 0.4}
controller:
  kind: lqr_dob
  gain: {lqr: {Q: [1.0, 10.0, 1.0, 0.1, 0.1, 0.1], R: [1.0, 1.0]}}
disturbances:
  - {kind: step, value: [0.1, 0.1], t_on: 2.0}
