# heli_tune: tuned gains of super_twisting (meets every constraint).
# Objective J = 126.083 (default 127), trial 92 of study heli_tune-super_twisting-seed1-6c9378235f.
# Load: heli_smc_controller --ros-args --params-file config/gains/super_twisting.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: super_twisting
    surface:
      c: [8.769202386241657, 1.072348901583341]
    super_twisting:
      k1: [6.231817658997432, 5.961860678632638]
      k2: [19.509962894076555, 15.906684387473]
      z_max: [79.69363993590675, 26.550762465385628]
