# Realistic case 3 (docs/realistic.md: μ = 0.8, DC motors, one period of latency, an IMU and
# encoders) with the pole-placement law and the robust observer (the same wrapping as
# lqr_dob_robust, its options under observer_options).
# This scenario names Python code: running it runs pole_placement.py.
description: "Realistic case 3 with a pole-placement law + the robust observer"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: case3, friction: 0.8}
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller:
  kind: python
  factory: pole_placement.py:make
  observer: robust
  # lqr_dob_robust's Q-filter (100 rad/s) makes this law fall at 4.8 s here; without it, it completes
  observer_options: {q_bandwidth: null}
disturbances:
  - kind: sinusoid                     # eq. (46)
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
actuator:
  latency_periods: 1
  motor: {stall_torque: 1.5, no_load_speed: 50.0}
sensor: {model: imu}
