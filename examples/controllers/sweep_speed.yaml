# A sweep over an option of a python controller: the pole-placement law's speed factor, crossed
# with the body's mass. `twir sweep examples/controllers/sweep_speed.yaml --out runs/speed`
base: pole_placement_case3.yaml
set: {duration: 10.0}
grid:
  controller.options.speed: [0.5, 1.0, 2.0]
  plant.perturbation_scale.M: [0.0, 0.5, 1.0]
