# Baselines on paper case 2 (nominal plant + eq. 46 disturbance), 10 s: run with
# `twir compare scenarios/baselines_case2.yaml --controllers lqr,lqr_dob,hinf_relin,pd_cascade,pd_cascade_dob`.
description: "Case 2 conditions for comparing controllers"
duration: 10.0
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller: {kind: lqr_dob}
disturbances:
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
