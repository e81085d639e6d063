# heli_montecarlo defaults (ROS 2 params-file form; the command is pure Python, no ROS node).
# SI units, angles in rad, times in s. Every key can be overridden on the command line
# (see `heli_montecarlo --help`) or by a copy of this file given with --config.
# The plant, controller and faults themselves are NOT here: they come from
# heli_sim_node/config/sim.yaml (true plant, substeps, encoders), heli_smc_controller/config/
# controller.yaml (gains, differentiator, reference) and the scenario file's `faults:` section.
heli_montecarlo:
  ros__parameters:
    scenario: config/scenarios/paper.yaml   # fault definitions; relative paths: cwd, then $HELI_FTC_ROOT
    out: runs/robustness                    # output folder (JSON, Markdown, PNG)

    study:
      runs: 1000           # perturbed plants per (law, fault); the same draws for every law and fault
      spread: 0.20         # each perturbed parameter drawn uniformly in nominal * [1 - spread, 1 + spread]
      seed: 1              # seed of the draw (numpy default_rng)
      duration: 50.0       # s of plant time (the paper: 10 000 samples at 200 Hz)
      laws: [reaching_law, paper_super_twisting, super_twisting, boundary_layer, pid]
      faults: [none, sensor_additive, sensor_multiplicative, actuator_additive,
               actuator_multiplicative, component_additive, component_multiplicative]
      # Plant parameters perturbed (HeliParams field names; g and the voltage limits stay nominal:
      # they are physics and the amplifier, not the helicopter).
      perturbed: [k_pp, k_yy, k_py, k_yp, b_p, b_y, m_heli, l_cm, j_eq_p, j_eq_y]
      # Runs stepped together in one batched closed loop: the faults of one law are packed into
      # batches of at most this many runs (memory ~0.5 MB per run for 50 s, ~2 GB per batch of
      # 4000). The loop's per-sample cost is mostly per-call overhead, so bigger batches cost less
      # per run (CPU per run-step measured here: 1.0 us at 1000 rows, 0.6 us at 4000, 0.54 us at
      # 7000, benchmarks/results-montecarlo.md): 4000 packs each law's seven faults in two
      # batches (4 + 3 faults), ten batches for the two workers.
      max_batch_runs: 4000
      jobs: 2              # worker processes (this machine has 2 cores), one batch or one law's sweeps each
      delay: 0             # samples: every command applied this many periods late (0: at once)

    criterion:
      bound: 0.1           # rad, |e| < bound on both axes for the whole window = "within the bound"
      window_start: 30.0   # s, start of the check window (after the 25 s fault's transient)
      window_end: 0.0      # s, end of the window; 0 = end of the run
      divergence: 6.2832   # rad, |e| beyond this at any time = diverged (one full turn)

    sweep:
      enable: true
      points: 21           # magnitudes per grid (coarse grid, then one refinement grid)
      refine: true         # a second grid between the last tolerated and the first failed magnitude
      # Largest magnitude swept per fault model (the grid runs from 0 to it, magnitude [m, m]).
      max:
        sensor_additive: 1.0          # rad (SPEC 4: [0, 1])
        sensor_multiplicative: 1.0
        actuator_additive: 1.0        # fraction of V_max
        actuator_multiplicative: 1.0  # l = 1: total loss
        component_additive: 5.0       # N·m·s/rad added to the damping
        component_multiplicative: 1.0 # phi = 1: no damping left

    plots:
      enable: true
      dpi: 110
