# heli_tune: tuned gains of boundary_layer (meets every constraint on the envelope and on the validation set).
# Objective J = 137.731 (default 2387.62), trial 115 of study heli_tune-boundary_layer-seed1-8a9b1ba8cf.
# Load: heli_smc_controller --ros-args --params-file config/gains/boundary_layer.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: boundary_layer
    surface:
      c: [25.385907548220572, 14.100667212117092]
    boundary_layer:
      xi: [48.43546881221347, 12.463827654495345]
      phi: [0.9627372697357105, 0.19038239715935748]
