# Rounded square: 1 m sides joined by 0.3 m radius quarter circles at 0.5 m/s (yaw rate steps
# 0 ↔ 1.67 rad/s at the corner ends), tracking law (39) + observer on the nominal plant.
description: "Rounded square 1 m / 0.3 m corners, 0.5 m/s, tracking law (39) + compound observer"
duration: 12.0
initial_state: {dx: 0.5}
reference: {kind: rounded_square, speed: 0.5, side: 1.0, radius: 0.3}
controller: {kind: tracking_dob}
