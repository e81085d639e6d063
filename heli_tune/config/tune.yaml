# heli_tune defaults (ROS 2 params-file form; the command is pure Python, no ROS node).
# SI units, angles in rad, times in s. Every key can be overridden on the command line
# (heli_tune --help) or by a copy of this file given with --config.
# Not here: the plant (heli_sim_node/config/sim.yaml), the default gains and everything else of
# the controller (heli_smc_controller/config/controller.yaml), the faults (the scenario file),
# the tracking criterion and the perturbed parameters (heli_robustness/config/robustness.yaml:
# criterion.*, study.spread, study.perturbed), the search ranges (ranges.yaml beside this file).
heli_tune:
  ros__parameters:
    scenario: config/scenarios/paper.yaml   # fault definitions (the paper's six, at t = 25 s)
    out: runs/tune                          # report, plots, study storage
    gains_dir: config/gains                 # params-file overlays, one per law (<law>.yaml)
    tuned_scenario: config/scenarios/paper_tuned.yaml  # the scenario's cases at the overlays' gains ('' = none)
    laws: [reaching_law, paper_super_twisting, super_twisting, boundary_layer, pid]

    search:
      budget: 120          # candidates (Optuna trials) per law, the default start included
      seed: 1              # seed of the TPE sampler: same seed + budget -> same gains
      parallel: 2          # candidates asked per round and evaluated side by side; it fixes the
                           # sampler's sequence, so the result does not depend on the workers
      startup: 16          # random candidates before TPE models the results
      workers: 2           # processes of the local Dask cluster (this machine has 2 cores)
      storage: ''          # '' = a journal file <out>/<law>/study.journal; or an SQLAlchemy URL

    envelope:
      runs: 16             # perturbed plants per fault, the same draws for every candidate
      seed: 7              # seed of the draw (not the Monte-Carlo study's: tuned on other plants)
      duration: 50.0       # s per run (the paper's 10 000 samples)
      faults: [none, sensor_additive, sensor_multiplicative, actuator_additive,
               actuator_multiplicative, component_additive, component_multiplicative]

    objective:
      # J = mean over faults of the median over plants of (ITAE_θ + ITAE_ψ) on the true angles
      #     + lambda_tv * the same of the command's total variation (TV_p + TV_y)
      lambda_tv: 0.001     # rad·s² per V: 1000 V of total variation weigh as 1 rad·s² of ITAE

    constraints:
      min_within: 0.99     # share of runs within criterion.bound after the fault transient, per
                           # fault (measured error for sensor faults, SPEC 7.4), at delay 0 and delay
      max_saturation: 0.05 # mean share of samples with a saturated command (either axis)
      delay: 2             # samples: the candidate must also hold with its command 2 periods late

    montecarlo:
      runs: 200            # plants of the default-vs-tuned Monte-Carlo shares (0 = skip)

    plots:
      enable: true
      dpi: 110
