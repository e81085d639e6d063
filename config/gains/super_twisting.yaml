# heli_tune: tuned gains of super_twisting (meets every constraint on the envelope and on the validation set).
# Objective J = 126.23 (default 127), trial 79 of study heli_tune-super_twisting-seed1-1bb4f4ad7a.
# Load: heli_smc_controller --ros-args --params-file config/gains/super_twisting.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: super_twisting
    surface:
      c: [10.348588442273432, 14.20810913414257]
    super_twisting:
      k1: [7.872980098386335, 3.648983019013245]
      k2: [22.560663851321724, 7.4895900367796155]
      z_max: [63.973098876605064, 49.0536784795289]
