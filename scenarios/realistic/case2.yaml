# Realistic case 2 (docs/realistic.md): the paper's case 2 (nominal robot, eq. 46 disturbance,
# start θ = 0.3 rad, setpoint x = 1.5 m, ψ = 0.4 rad) on rubber on a hard floor (μ = 0.8), with
# geared DC motors, one control period of latency and the robust observer kind.
description: "Realistic case 2: nominal robot + eq. (46), mu 0.8, DC motors, 1 period latency, IMU + encoders, LQR (45) + robust observer"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: none, friction: 0.8}
initial_state: {x: 0.0, theta: 0.3, psi: 0.0}
reference: {kind: setpoint, x: 1.5, theta: 0.0, psi: 0.4}
controller: {kind: lqr_dob_robust, gain: paper_eq45}
disturbances:
  # eq. (46): d = [0.3 sin(t + π/6) + 0.2, 0.4 sin(2t + π/4) − 0.2] N·m, unknown to the controller
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
actuator:
  latency_periods: 1
  # nominal robot's motor (docs/realistic.md, "Motors"): 1.0 N·m stall, 60 rad/s no load
  motor: {stall_torque: 1.0, no_load_speed: 60.0}
# the robot's own sensors (docs/realistic.md, "Sensors"): MEMS accelerometer and gyro on the axle,
# 12-bit magnetic wheel encoders, attitude and heading estimated on board
sensor: {model: imu}
