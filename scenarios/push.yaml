# Push: a 20 N forward shove on the body's CoM for 50 ms at t = 1 s (1 N·s impulse; MuJoCo:
# xfrc_applied per physics step; analytic: generalized forces along the heading). The robot
# must recover balance and return to x = 0.
description: "Impulsive push 20 N × 50 ms on the body at 1 s, LQR (45) + compound observer"
duration: 5.0
reference: {kind: setpoint}
controller: {kind: lqr_dob}
disturbances:
  - {kind: push, force: [20.0, 0.0], t_on: 1.0, duration: 0.05}
