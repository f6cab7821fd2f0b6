# The resolved scenario (every key, defaults included), as twir_mj ran it: a scenario file again.
name: paper_case3
description: 'Case 3: perturbed plant + eq. (46) disturbance, LQR (45) + compound observer (31)'
duration: 20.0
control_period: 0.001
seed: 0
plant:
  perturbation: case3
  perturbation_scale: {M: 1.0, m: 1.0, l: 1.0, d: 1.0, r: 1.0, C: 1.0}
  friction: 20.0
initial_state: {x: 0.0, theta: 0.3, psi: 0.0, dx: 0.0, dtheta: 0.0, dpsi: 0.0}
reference: {kind: setpoint, x: 1.5, theta: 0.0, psi: 0.4}
controller: {gain: paper_eq45, kind: lqr_dob}
disturbances:
- kind: sinusoid
  amplitude: [0.3, 0.4]
  frequency: [1.0, 2.0]
  phase: [0.5235987755982988, 0.7853981633974483]
  offset: [0.2, -0.2]
sensor:
  noise_std: {x: 0.0, theta: 0.0, psi: 0.0, dx: 0.0, dtheta: 0.0, dpsi: 0.0}
  bias: {x: 0.0, theta: 0.0, psi: 0.0, dx: 0.0, dtheta: 0.0, dpsi: 0.0}
  model: ideal
  imu:
    gyro_noise_std: 0.0015
    gyro_bias: [0.001, -0.001, 0.001]
    gyro_calibration_time: 1.0
    accel_noise_std: 0.06
    encoder_counts: 4096
    speed_window: 10
    pitch_time_constant: 0.5
    heading_time_constant: 30.0
    accel_time_constant: 0.02
    slip_rate: 0.5
actuator: {torque_limit: null, latency_periods: 0, motor: null}
environment: {slope: null, friction_change: null, payload: null}
