# Ref. [20] as its authors would run it (issue 20, point 3; docs/baselines.md): hinf_relin's γ and
# state weights tuned on the NOMINAL robot (the paper's parameters, MuJoCo), with case 3's
# setpoint and eq. (46) disturbance and initial tilts 0.2–0.35 rad; never on case 3's perturbed
# robot. The tuned block is then run on scenarios/paper_case3.yaml. R stays 1 (only Q/R and γ²/R
# matter), the gain is re-linearised every period as ref. [20] does.
# twir tune scenarios/sweeps/tunes/hinf_nominal.yaml --out runs/tune_hinf
base: ../../paper_case3.yaml
description: "hinf_relin's gamma and Q tuned on the nominal robot with case 3's reference and disturbance"
set:
  duration: 2.0
  plant.perturbation: none
  controller: {kind: hinf_relin}
random:
  n: 3
  seed: 0
  method: latin_hypercube
  ranges:
    initial_state.theta: [0.2, 0.35]
test_draws: {n: 3, seed: 1}
search:
  controller.gamma: {log: [1.05, 1000.0]}
  controller.Q[0]: {log: [0.1, 100.0]}
  controller.Q[1]: {log: [0.1, 100.0]}
  controller.Q[2]: {log: [0.1, 100.0]}
  controller.Q[3]: {log: [0.01, 10.0]}
  controller.Q[4]: {log: [0.01, 10.0]}
  controller.Q[5]: {log: [0.01, 10.0]}
objective: {metric: rms_error.x, aggregate: mean, direction: minimize}
constraints: {completed: true}
penalty: 100.0
trials: 20
seed: 0
startup_trials: 8
