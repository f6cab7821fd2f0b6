# Step input torque: 0.1 N·m on both wheels from t = 1 s (per physics step), LQR (45) + observer.
# A constant input torque is matched: the observer cancels it and x returns to the setpoint,
# which plain LQR (`--controllers lqr,lqr_dob`) cannot do.
description: "Step torque 0.1 N·m both wheels at 1 s, LQR (45) + compound observer"
duration: 6.0
reference: {kind: setpoint}
controller: {kind: lqr_dob}
disturbances:
  - {kind: step, value: [0.1, 0.1], t_on: 1.0}
