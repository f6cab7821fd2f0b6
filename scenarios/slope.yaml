# Slope: a 0.05 rad (2.9°) incline, uphill ahead, nominal robot told to hold x = 0 with LQR (45)
# + compound observer. Shows the lean the slope needs (θ_ss = atan-free static balance, 0.068 rad)
# on both plants, and that the slope is (almost) unmatched: the observer's d̂ stays ~1e-4 N·m and
# the position offset (−0.27 m) is the same as plain LQR's. Slope acts for the whole run.
description: "Slope 0.05 rad uphill, hold position, LQR (45) + compound observer"
duration: 6.0
reference: {kind: setpoint}
controller: {kind: lqr_dob}
environment:
  slope: {angle: 0.05, direction: 0.0}
