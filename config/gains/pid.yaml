# heli_tune: tuned gains of pid (meets every constraint on the envelope and on the validation set).
# Objective J = 123.471 (default 129.724), trial 117 of study heli_tune-pid-seed1-7fb0a2c30a.
# Load: heli_smc_controller --ros-args --params-file config/gains/pid.yaml
# Regenerate: make tune (report: runs/tune/report.md).
heli_smc_controller:
  ros__parameters:
    law: pid
    pid:
      kp: [118.10270149512877, 89.12382605096033]
      ki: [358.8002610560133, 97.0976639507836]
      kd: [1.99610232322684, 0.9972253717508177]
