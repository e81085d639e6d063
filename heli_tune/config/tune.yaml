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
      runs: 16             # perturbed plants per fault, the same draws for every candidate: what
                           # the search fits (objective and constraints)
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

    # Validation: the constraints above on plants the search was not tuned on. Rule: in the
    # search, a candidate meeting the envelope with a lower J than every candidate screened so
    # far is screened on the `screen` (fault, delay) groups likeliest to fail; failing is its
    # fourth constraint (the sampler learns where the envelope's optimum does not carry over).
    # After it, the candidates meeting the envelope are validated on every group in the order
    # of J: the tuned gains are the first that passes (at most `candidates` tried; none
    # passing: the one with the highest share, and the report says the law cannot).
    validation:
      runs: 400            # plants per fault and delay (0 = no validation)
      rule: interval       # a group meets constraints.min_within when the lower end of its share's
                           # Wilson 95 % interval does: 400 of 400 -> [99.05, 100] % (none out at
                           # 400 plants; >= 381 plants needed); share: the bare share (<= 4 of 400)
      seed: 11             # seed of the draw: neither the envelope's (7) nor the Monte-Carlo's (1)
      screen: 1            # groups a candidate is screened on in the search
      candidates: 8        # most candidates validated in full after the search, per law

    montecarlo:
      runs: 400            # plants of the default-vs-tuned Monte-Carlo shares (0 = skip), the
                           # study's seed (heli_robustness/config/robustness.yaml)
      bootstrap: 2000      # resamples of the paired comparisons of claims (b) and (c)
      bootstrap_seed: 1    # seed of the resampling

    # Sensitivity of the verdicts on the paper's claims: recomputed at other budgets (the
    # first candidates of the same studies: what a run with that budget gives), other envelope
    # sizes (a study each, for `laws`), and with the tuned gains' command `constraints.delay`
    # samples late; a verdict that changes is marked fragile in the report.
    sensitivity:
      enable: true
      budgets: [60]        # other budgets (<= search.budget)
      envelope_runs: [8]   # other envelope sizes
      delay: true          # the delay variant (also the delayed Monte-Carlo table)
      laws: [reaching_law, paper_super_twisting, super_twisting]   # the laws of the claims

    plots:
      enable: true
      dpi: 110
