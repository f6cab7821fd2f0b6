# Model uncertainty: each of the case-3 Δ on the body mass M, the CoM height l, the wheel radius r
# and the track d (ΔM = 1.235 kg, Δl = 0.1 m, Δr = 0.017 m, Δd = 0.105 m) scaled 0, 75 and 150 %,
# with the paper's law with and without the observer: 3⁴ × 2 = 162 runs of 5 s. The map is over
# M and l; each of its cells holds the 9 runs of r × d. (case3_mass_com.yaml: M and l alone, to 300 %.)
# twir sweep scenarios/sweeps/case3_uncertainty.yaml --out runs/sweep_uncertainty --workers 2
base: ../paper_case3.yaml
description: "Case 3 with the perturbation's M, l, r and d each scaled 0-150 %, lqr_dob against lqr"
set:
  duration: 5.0
controllers: [lqr_dob, lqr]
grid:
  plant.perturbation_scale.M: [0.0, 0.75, 1.5]
  plant.perturbation_scale.l: [0.0, 0.75, 1.5]
  plant.perturbation_scale.r: [0.0, 0.75, 1.5]
  plant.perturbation_scale.d: [0.0, 0.75, 1.5]
