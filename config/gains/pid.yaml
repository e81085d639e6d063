# heli_tune: tuned gains of pid (meets every constraint).
# Objective J = 123.471 (default 129.724), trial 73 of study heli_tune-pid-seed1-5d183b3253.
# Load: heli_smc_controller --ros-args --params-file config/gains/pid.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: pid
    pid:
      kp: [116.01177817174002, 65.64287344395481]
      ki: [221.59827945113037, 91.3650484149012]
      kd: [1.069816568364542, 0.9446432923802434]
