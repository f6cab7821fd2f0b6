# Friction change: the floor turns to ice (μ = 0.02, from the default 20) at t = 0.5 s while the
# robot drives to x = 1.5 m from θ = 0.3 rad (paper case 1). MuJoCo only (the analytic model never
# slips). The paper's huge traction demand is only at the start: μ = 0.3 or even 0.1 from 0.5 s
# changes nothing, μ = 0.1 from t = 0 falls; μ = 0.02 from 0.5 s slips and falls (odometry error
# of metres).
description: "Case 1, floor friction drops to 0.02 at 0.5 s: slips and falls (MuJoCo only)"
duration: 4.0
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller: {kind: lqr_dob}
environment:
  friction_change: {t: 0.5, friction: 0.02}
