# Figure-eight at 0.5 m/s: ψ_d = 2.4048 sin(2π t / 20 s) (closes after one period; 3.75 m × 1.39 m),
# tracking law (39) + observer on the nominal plant, starting on the reference's velocity.
description: "Figure-eight, 0.5 m/s, tracking law (39) + compound observer"
duration: 20.0
initial_state: {dx: 0.5, dpsi: 0.7554}
reference: {kind: figure_eight, speed: 0.5, period: 20.0}
controller: {kind: tracking_dob}
