# Paper case 1 (§4, item i): certain model, no input disturbance; controller (31) = LQR of
# eq. (45) with the compound disturbance observer. Start x = 0, θ = 0.3 rad, ψ = 0; setpoint
# x = 1.5 m, θ = 0, ψ = 0.4 rad. The observer's estimate is the Taylor remainder Δ of eq. (8).
description: "Case 1: nominal plant, no disturbance, LQR (45) + compound observer (31)"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: none}
initial_state: {x: 0.0, theta: 0.3, psi: 0.0}
reference: {kind: setpoint, x: 1.5, theta: 0.0, psi: 0.4}
controller: {kind: lqr_dob, gain: paper_eq45}
