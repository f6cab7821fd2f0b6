# Realistic case 4 (docs/realistic.md): the paper's case 4 (perturbed robot, eq. 46 disturbance,
# the circle ψ_d = 0.25 t + π/2, x_d = 1.125 t, from the shipped case 4's initial state on the
# circle's velocity, tilted 0.1 rad) on rubber on a hard floor (μ = 0.8), with geared DC motors
# sized for the case-3 robot, one control period of latency and the robust tracking kind.
description: "Realistic case 4: circle, perturbed robot + eq. (46), mu 0.8, DC motors, 1 period latency, IMU + encoders, tracking (39) + robust observer"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: case3, friction: 0.8}
initial_state: {x: 0.0, theta: 0.1, psi: 1.5707963267948966, dx: 1.125, dpsi: 0.25}
reference: {kind: circle, speed: 1.125, yaw_rate: 0.25, psi0: 1.5707963267948966}
controller: {kind: tracking_dob_robust, gain: paper_eq45}
disturbances:
  # eq. (46): d = [0.3 sin(t + π/6) + 0.2, 0.4 sin(2t + π/4) − 0.2] N·m, unknown to the controller
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
actuator:
  latency_periods: 1
  # case-3 robot's motor (docs/realistic.md, "Motors"): 1.5 N·m stall, 50 rad/s no load
  motor: {stall_torque: 1.5, no_load_speed: 50.0}
# the robot's own sensors (docs/realistic.md, "Sensors"): MEMS accelerometer and gyro on the axle,
# 12-bit magnetic wheel encoders, attitude and heading estimated on board
sensor: {model: imu}
