# boxbot (robots/boxbot.yaml: a hand-written MJCF, box chassis with battery and head, cylinder
# wheels, facing +y) from a 0.1 rad tilt to x = 1 m, ψ = 0.4 rad. Its parameters are extracted
# from the MJCF (`twir validate --robot boxbot` states them and where each came from); the MuJoCo
# plant is its own model, the analytic plant and the controller use the extracted numbers. The
# gain is an LQR designed on them (poles about −125, −79, −9.7, −3.1, −1.4 /s) with the compound
# disturbance observer (eq. 16, 24, 31).
description: "boxbot (a user's MJCF): setpoint from a tilt, LQR designed on its extracted parameters + observer"
duration: 10.0
control_period: 0.001
robot: boxbot
initial_state: {theta: 0.1}
reference: {kind: setpoint, x: 1.0, psi: 0.4}
controller:
  kind: lqr_dob
  gain: {lqr: {Q: [1.0, 10.0, 1.0, 0.1, 0.1, 0.1], R: [10.0, 10.0]}}
