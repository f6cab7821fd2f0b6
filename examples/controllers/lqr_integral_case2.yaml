# The paper's case 2 (nominal robot, eq. 46's disturbance) with the LQR + integral action
# controller of lqr_integral.py: a full controller (reset, step, note_applied) that needs no
# observer; its integrals on x and ψ remove the disturbance's constant part.
# This scenario names Python code: running it runs lqr_integral.py.
description: "Case 2 with LQR + integral action on x and psi (a full controller, no observer)"
duration: 20.0
control_period: 0.001
plant: {perturbation: none}
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller:
  kind: python
  factory: lqr_integral.py:make
  options: {Qi: [0.5, 2.0], integral_limit: 2.0}
disturbances:
  - kind: sinusoid                     # eq. (46)
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
