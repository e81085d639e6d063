# heli_tune: tuned gains of reaching_law (meets every constraint).
# Objective J = 210.665 (default 2404.17), trial 113 of study heli_tune-reaching_law-seed1-5a98e3dbfb.
# Load: heli_smc_controller --ros-args --params-file config/gains/reaching_law.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: reaching_law
    surface:
      c: [22.950264930759204, 2.3344897821200097]
    reaching_law:
      xi: [25.66765386437618, 9.324141077686408]
