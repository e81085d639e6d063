# heli_tune: tuned gains of paper_super_twisting (meets every constraint on the envelope and on the validation set).
# Objective J = 204.049 (default 269.612), trial 118 of study heli_tune-paper_super_twisting-seed1-11bdaf410e.
# Load: heli_smc_controller --ros-args --params-file config/gains/paper_super_twisting.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: paper_super_twisting
    surface:
      c: [22.70004548531344, 4.839608092210987]
    paper_super_twisting:
      xi: [21.51463052732156, 7.2066190544748165]
