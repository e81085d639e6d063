# heli_tune: tuned gains of reaching_law (meets every constraint).
# Objective J = 212.903 (default 2404.17), trial 109 of study heli_tune-reaching_law-seed1-f77aafe004.
# Load: heli_smc_controller --ros-args --params-file config/gains/reaching_law.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: reaching_law
    surface:
      c: [9.73365597890751, 2.8941059707075656]
    reaching_law:
      xi: [25.06454617311281, 9.748584874142376]
