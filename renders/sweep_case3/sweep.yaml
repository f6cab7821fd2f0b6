# Model uncertainty: the case-3 Δ (ΔM = 1.235 kg, Δl = 0.1 m) scaled from 0 to 300 % on the body
# mass M and the CoM height l, with the paper's law with and without the observer: 5 × 5 × 2 = 50
# runs of 5 s. The linear theory (twir_mj.stability) puts the observer loop's stability boundary
# between 150 and 300 % of Δl, whatever ΔM. twir sweep scenarios/sweeps/case3_mass_com.yaml --out runs/sweep_case3 --workers 2
base: ../paper_case3.yaml
description: "Case 3 with the perturbation's mass and CoM height scaled 0-300 %, lqr_dob against lqr"
set:
  duration: 5.0
controllers: [lqr_dob, lqr]
grid:
  plant.perturbation_scale.M: [0.0, 0.75, 1.5, 2.25, 3.0]
  plant.perturbation_scale.l: [0.0, 0.75, 1.5, 2.25, 3.0]
