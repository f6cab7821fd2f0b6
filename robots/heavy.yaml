# A heavier research platform (the size of a lab balancing robot carrying a computer and a
# 4-cell battery): a 3.5 kg body, 0.08 m wheels, 0.30 m track. Its inertias are not the paper's
# formulas but those of its parts, given explicitly:
# - the body as a uniform box 0.12 m deep (x) × 0.26 m wide (y) × 0.40 m tall (z), its centre of
#   mass 0.12 m above the axle (the battery sits low): I1 = M (0.26² + 0.40²)/12,
#   I2 = M (0.12² + 0.40²)/12, I3 = M (0.26² + 0.12²)/12;
# - each wheel a 0.25 kg disc of radius 0.08 m and width 0.03 m: J = m r²/2, K = m r²/4 + m w²/12.
# C: a geared hub motor's viscous loss at the wheel, 0.02 N·m·s/rad.
name: heavy
description: "a heavier research platform: 3.5 kg body, 0.08 m wheels, 0.30 m track, inertias of its parts"
M: 3.5
m: 0.25
l: 0.12
d: 0.30
r: 0.08
C: 0.02
I1: 0.066383   # 3.5 (0.26² + 0.40²)/12 [kg·m²]
I2: 0.050867   # 3.5 (0.12² + 0.40²)/12
I3: 0.023917   # 3.5 (0.26² + 0.12²)/12
J: 0.0008      # 0.25 · 0.08²/2
K: 0.00041875  # 0.25 · 0.08²/4 + 0.25 · 0.03²/12
