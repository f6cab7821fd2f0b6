# Seeded Monte-Carlo over the conditions a real robot meets: floor friction, actuator latency,
# pitch-sensor noise and the initial tilt, on the case-3 robot with the paper's observer.
# twir sweep scenarios/sweeps/monte_carlo.yaml --out runs/sweep_mc --workers 2
base: ../paper_case3.yaml
description: "Case 3 under random friction, latency, sensor noise and initial tilt (Latin hypercube)"
set:
  duration: 3.0
grid:
  actuator.latency_periods: [0, 1]
random:
  n: 20
  seed: 0
  method: latin_hypercube
  ranges:
    plant.friction: [5.0, 20.0]
    sensor.noise_std.theta: [0.0, 0.002]
    initial_state.theta: [0.2, 0.35]
