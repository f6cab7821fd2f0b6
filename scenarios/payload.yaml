# Payload: 0.3 kg fixed 0.15 m above the axle at t = 1 s (the body becomes M = 1.065 kg, CoM
# 0.114 m) while it drives from θ = 0.1 rad to x = 1 m; the controller keeps the nominal model.
description: "Payload 0.3 kg at 0.15 m added at 1 s, LQR (45) + compound observer"
duration: 5.0
initial_state: {theta: 0.1}
reference: {kind: setpoint, x: 1.0}
controller: {kind: lqr_dob}
environment:
  payload: {t: 1.0, mass: 0.3, height: 0.15}
