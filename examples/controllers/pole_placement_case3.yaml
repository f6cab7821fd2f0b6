# The paper's case 3 (perturbed robot, eq. 46's unknown input disturbance) with the pole-placement
# law of pole_placement.py, designed on the nominal A, B that twir_mj hands the factory, and the
# paper's compound disturbance observer (eq. 16, 24) added by twir_mj (observer: paper).
# This scenario names Python code: running it runs pole_placement.py.
description: "Case 3 with a pole-placement law (python-control place) + the paper's observer"
duration: 20.0
control_period: 0.001
plant: {perturbation: case3}
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller:
  kind: python
  factory: pole_placement.py:make      # relative to this file's folder
  options: {speed: 1.0}                # keyword arguments of make(); poles: [6 numbers] too
  observer: paper
disturbances:
  - kind: sinusoid                     # eq. (46)
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
