# The shipped heavy robot (robots/heavy.yaml) with the pole-placement law: the factory is given
# that robot's nominal parameters and its own A, B, so the same file designs for it.
# This scenario names Python code: running it runs pole_placement.py.
description: "heavy robot, perturbed, constant disturbance: pole placement + the paper's observer"
duration: 10.0
control_period: 0.001
robot: heavy
plant:
  perturbation: {M: 0.8, l: 0.03, C: 0.01}
initial_state: {theta: 0.1}
reference: {kind: setpoint, x: 1.0, psi: 0.4}
controller: {kind: python, factory: pole_placement.py:make, observer: paper}
disturbances:
  - {kind: step, value: [0.1, 0.1], t_on: 2.0}
