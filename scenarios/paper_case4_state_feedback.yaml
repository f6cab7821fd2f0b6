# Paper case 4 comparator: the same circle and conditions, with the state feedback law (31)
# (u = −K(x − x_d) − d̂, no feedforward) that the paper says the tracking law beats.
description: "Case 4 comparator: circle on the perturbed plant + eq. (46), state feedback (31) + observer"
duration: 20.0
control_period: 0.001
seed: 0
plant: {perturbation: case3}
# Initial state: the paper does not print case 4's. From rest (θ = 0 or 0.3 rad, ψ = 0 or π/2)
# the paper's own model asks the floor to pull the robot down (normal force −35 N at 7 ms for
# θ = 0.3, ψ = π/2): a real robot, and the MuJoCo one, would jump and the loop runs away. So the
# run starts on the circle's velocity (ẋ = 1.125 m/s, ψ̇ = 0.25 rad/s, ψ = π/2), tilted 0.1 rad.
initial_state: {x: 0.0, theta: 0.1, psi: 1.5707963267948966, dx: 1.125, dpsi: 0.25}
# ψ_d = 0.25 t + π/2, θ_d = 0, x_d = 1.125 t (a circle of radius 4.5 m)
reference: {kind: circle, speed: 1.125, yaw_rate: 0.25, psi0: 1.5707963267948966}
controller: {kind: lqr_dob, gain: paper_eq45}
disturbances:
  # eq. (46): d = [0.3 sin(t + π/6) + 0.2, 0.4 sin(2t + π/4) − 0.2] N·m, unknown to the controller
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
