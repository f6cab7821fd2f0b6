# Friction change: the floor becomes slippery (μ = 0.3, from the default 20) at t = 0.5 s while
# the robot drives to x = 1.5 m from θ = 0.3 rad (paper case 1). MuJoCo only (the analytic model
# never slips). Shows where the paper's high-traction assumption breaks.
description: "Case 1, floor friction drops to 0.3 at 0.5 s (MuJoCo only)"
duration: 4.0
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller: {kind: lqr_dob}
environment:
  friction_change: {t: 0.5, friction: 0.3}
