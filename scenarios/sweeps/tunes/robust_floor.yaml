# Worked case of docs/tuning.md: the robust observer kind (lqr_dob_robust, realistic case 1: the
# nominal robot with DC motors, one period of latency and the IMU) tuned for a floor class, μ 0.6–1.0
# and initial tilts 0–0.35 rad, to reach the setpoint (x 1.5 m, ψ 0.4 rad) fast without asking the
# tyres for more than the floor gives (traction ratio below the run's μ after the first 50 ms).
# Scored on 4 drawn floors and tilts, checked on 4 others it never saw. 30 trials × 4 runs of 4 s.
# twir tune scenarios/sweeps/tunes/robust_floor.yaml --out runs/tune_robust
base: ../../realistic/case1.yaml
description: "lqr_dob_robust on realistic case 1 over floors mu 0.6-1.0 and tilts 0-0.35 rad"
set:
  duration: 4.0
random:
  n: 4
  seed: 0
  method: latin_hypercube
  ranges:
    plant.friction: [0.6, 1.0]
    initial_state.theta: [0.0, 0.35]
test_draws: {n: 4, seed: 1}
search:
  controller.q_bandwidth: {log: [20.0, 500.0]}
  controller.estimate_limit: {float: [0.2, 2.0]}
  controller.traction_mu: {float: [0.4, 1.0]}
  controller.position_error_limit: {log: [0.05, 1.0]}
  controller.heading_error_limit: {log: [0.02, 0.5]}
objective: {metric: rms_error.x, aggregate: mean, direction: minimize}
constraints:
  completed: true
  below: {max_traction_ratio_after_50ms: plant.friction}
penalty: 100.0
trials: 30
seed: 0
startup_trials: 10
