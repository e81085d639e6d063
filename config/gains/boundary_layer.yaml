# heli_tune: tuned gains of boundary_layer (meets every constraint).
# Objective J = 141.908 (default 2387.62), trial 100 of study heli_tune-boundary_layer-seed1-c95f7313fb.
# Load: heli_smc_controller --ros-args --params-file config/gains/boundary_layer.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: boundary_layer
    surface:
      c: [9.85537888646943, 6.606046658684363]
    boundary_layer:
      xi: [52.35889700349826, 16.257975905624974]
      phi: [0.7750010090919498, 0.2822532695872083]
