# heli_tune: tuned gains of paper_super_twisting (meets every constraint).
# Objective J = 201.824 (default 269.612), trial 103 of study heli_tune-paper_super_twisting-seed1-92616cff01.
# Load: heli_smc_controller --ros-args --params-file config/gains/paper_super_twisting.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: paper_super_twisting
    surface:
      c: [9.758387007952425, 3.9640018961559433]
    paper_super_twisting:
      xi: [19.40614376931454, 7.434103629606542]
