# Sensor noise: Gaussian noise on the measured rates (σ_θ̇ = 0.01 rad/s, σ_ẋ = 1 mm/s) and a small
# pitch bias (2 mrad), drawn once per control period from default_rng(seed). The observer
# differentiates the state, so its estimate's noise grows as 1/T_s (tests/test_scenarios_library).
description: "Gaussian rate noise + pitch bias, LQR (45) + compound observer"
duration: 3.0
seed: 7
reference: {kind: setpoint}
controller: {kind: lqr_dob}
sensor:
  noise_std: {dtheta: 0.01, dx: 0.001}
  bias: {theta: 0.002}
