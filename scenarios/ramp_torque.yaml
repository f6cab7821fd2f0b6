# Ramp input torque: rises from 0 at 1 s to [0.2, −0.1] N·m at 3 s, then held (per physics step).
# Tests the observer's tracking of a slowly varying matched disturbance (lag O(T_s)).
description: "Ramp torque to [0.2, -0.1] N·m over 2 s, LQR (45) + compound observer"
duration: 5.0
reference: {kind: setpoint}
controller: {kind: lqr_dob}
disturbances:
  - {kind: ramp, value: [0.2, -0.1], t_on: 1.0, rise_time: 2.0}
