# heli_tune: tuned gains of boundary_layer (meets every constraint).
# Objective J = 136.807 (default 2387.62), trial 119 of study heli_tune-boundary_layer-seed1-cb9eb1fef3.
# Load: heli_smc_controller --ros-args --params-file config/gains/boundary_layer.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: boundary_layer
    surface:
      c: [29.797324945925734, 18.741162758579645]
    boundary_layer:
      xi: [38.507244622307226, 11.331767176834344]
      phi: [0.7856452569018674, 0.2559209462736999]
