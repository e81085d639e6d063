# heli_tune: tuned gains of reaching_law (meets every constraint on the envelope and on the validation set).
# Objective J = 220.434 (default 2404.17), trial 89 of study heli_tune-reaching_law-seed1-7587623b4c.
# Load: heli_smc_controller --ros-args --params-file config/gains/reaching_law.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: reaching_law
    surface:
      c: [14.218458370041885, 4.0227261172713815]
    reaching_law:
      xi: [28.59560697581421, 10.335122399747862]
