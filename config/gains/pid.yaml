# heli_tune: tuned gains of pid (meets every constraint).
# Objective J = 124.156 (default 129.724), trial 111 of study heli_tune-pid-seed1-fe9409ea55.
# Load: heli_smc_controller --ros-args --params-file config/gains/pid.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: pid
    pid:
      kp: [135.55391115872305, 46.07515823963565]
      ki: [97.94707401552515, 73.50255020848772]
      kd: [2.631018221830595, 2.7757690764293366]
