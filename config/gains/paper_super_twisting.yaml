# heli_tune: tuned gains of paper_super_twisting (meets every constraint).
# Objective J = 199.045 (default 269.612), trial 41 of study heli_tune-paper_super_twisting-seed1-7eabbf2049.
# Load: heli_smc_controller --ros-args --params-file config/gains/paper_super_twisting.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: paper_super_twisting
    surface:
      c: [27.60141848841718, 2.7928943027078357]
    paper_super_twisting:
      xi: [17.384435531650755, 8.136977857268239]
