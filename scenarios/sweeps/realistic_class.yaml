# The realistic class of issue 20 (docs/realistic.md, "The class"): realistic case 3's conditions
# (eq. 46's disturbance, DC motors of 1.5 N·m and 50 rad/s, one period of latency) with the robust
# tracking kind at its default options, on the nominal and the case-3 robot, μ 0.6 and 1.0, the
# exact state and the IMU, starts upright and tilted 0.35 rad, from rest onto references of 0,
# 0.4 and 0.8 m/s turning at 0, ±0.4 and ±0.8 rad/s (both directions; radii 0.5, 1 and 2 m; speed 0
# with a yaw rate turns on the spot, speed 0 and yaw rate 0 holds the start): 15 × 16 = 240 runs
# of 6 s (at 3 s the nominal robot's +ψ̇ circles at 0.8 m/s fell at 2.4-2.9 s, where eq. 46's right
# trough meets the outer wheel's motor line; the next trough is at 5.1 s). Every cell must complete: the largest
# lateral acceleration, v ω = 0.64 m/s², is 11 % of what the lowest floor carries (μ g = 5.9 m/s²),
# so no cell is excluded on principle. Accelerating references (speed profile, figure-eight,
# rounded square) and the shipped realistic cases are in `python benchmarks/realistic.py class`.
# twir sweep scenarios/sweeps/realistic_class.yaml --out runs/realistic_class --workers 2
base: ../realistic/case3.yaml
description: "Realistic class: robust tracking kind, defaults; circles 0-0.8 m/s, both directions, 2 robots, mu 0.6/1.0, ideal/imu, tilt 0/0.35; every cell must complete"
set:
  duration: 6.0
  controller: {kind: tracking_dob_robust, gain: paper_eq45}
  reference: {kind: circle, speed: 0.0, yaw_rate: 0.0, psi0: 0.0}
grid:
  reference.speed: [0.0, 0.4, 0.8]
  reference.yaw_rate: [-0.8, -0.4, 0.0, 0.4, 0.8]
  plant.perturbation: [none, case3]
  plant.friction: [0.6, 1.0]
  sensor.model: [ideal, imu]
  initial_state.theta: [0.0, 0.35]
