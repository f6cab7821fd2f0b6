# Speed profile: 2 m straight run from rest, trapezoid with 0.5 m/s² and 0.5 m/s limits (5 s),
# tracking law (39) + observer; ends at rest at x = 2 m.
description: "Trapezoidal speed profile 2 m, 0.5 m/s, 0.5 m/s², tracking law (39) + observer"
duration: 8.0
reference: {kind: speed_profile, distance: 2.0, max_speed: 0.5, max_accel: 0.5}
controller: {kind: tracking_dob}
