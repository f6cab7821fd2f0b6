# The paper's robot (§4, Table 1): the default of every scenario (`robot: paper`).
# Inertias are not given: the paper's formulas J = m r²/2, K = m r²/4, I1 = I3 = M d²/2, I2 = M l²/2.
name: paper
description: "the paper's TWIR (§4): 0.765 kg body, 0.033 m wheels, 0.195 m track"
M: 0.765   # body mass [kg]
m: 0.03    # mass of one wheel [kg]
l: 0.1     # axle to the body's centre of mass [m]
d: 0.195   # track width [m]
r: 0.033   # wheel radius [m]
C: 0.005   # viscous friction of each axle, relative to the body [N·m·s/rad]
g: 9.81    # [m/s²]
