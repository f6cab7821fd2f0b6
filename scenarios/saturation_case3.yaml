# Saturation: paper case 3 (perturbed plant + eq. 46, LQR 45 + observer) with the wheel torque
# clipped to ±0.5 N·m (per control period; the observer integrates the applied torque). Case 3
# needs about 1.3 N·m at start: the robot falls (status 'fell'); with ±1 N·m it still balances.
description: "Case 3 with actuator limit ±0.5 N·m: falls"
duration: 4.0
plant: {perturbation: case3}
initial_state: {theta: 0.3}
reference: {kind: setpoint, x: 1.5, psi: 0.4}
controller: {kind: lqr_dob, gain: paper_eq45}
actuator: {torque_limit: 0.5}
disturbances:
  - kind: sinusoid
    amplitude: [0.3, 0.4]
    frequency: [1.0, 2.0]
    phase: [0.5235987755982988, 0.7853981633974483]
    offset: [0.2, -0.2]
