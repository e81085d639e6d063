# heli_fault_injector defaults (ROS 2 params file). Units SI, angles in rad, times in s.
heli_fault_injector:
  ros__parameters:
    # Voltage limits V_max = [V_p, V_y] scaling the actuator additive fault u_f = u - l*V_max.
    # Must match heli_sim_node's model.v_max_p / model.v_max_y (a test checks they do).
    v_max:
      pitch: 24.0   # V
      yaw: 15.0     # V
    # Component faults are applied through this node's parameter services (set_parameters);
    # the nominal damping is read from it (get_parameters) once it is reachable.
    sim_node: /heli_sim_node
    damping_parameter:
      pitch: damping.pitch   # N*m*s/rad
      yaw: damping.yaw       # N*m*s/rad
    # How often the sim's parameter service is looked for until the nominal damping is read, s.
    sim_poll_period: 0.5
    # Longest wall-clock time a voltage command is held while the sim acknowledges a damping
    # change (lockstep determinism of component faults); after it the command is relayed anyway.
    hold_timeout: 2.0
    # On a message dropped by a sensor dropout fault, republish the last motor voltages with the
    # dropped measurement's stamp (zero-order hold, what the plant sees when the controller misses a
    # sample), so a lockstep sim keeps stepping.
    dropout_hold_last_command: true
    # Wall seconds without /heli/joint_states (the sim) or /heli/voltage_cmd (the controller), once
    # they have flowed, before a warning that the input went silent (0 = never warn).
    input_timeout: 0.5
    # Without use_sim_time (realtime): SCHED_FIFO priority of the node's threads (1-99, below
    # threaded IRQs at 50), so the 200 Hz loop keeps its period on a busy machine; 0 = normal
    # scheduling. Needs root, CAP_SYS_NICE or an rtprio limit; without it the node warns.
    realtime:
      priority: 30
      # DDS housekeeping and discovery threads (normal scheduling) at this nice value: they
      # hold locks the loop's threads wait for (-20..0; 0 = leave them; benchmarks/results.md 0.3c)
      housekeeping_nice: -15
    # Faults scheduled at start: list of strings, "TARGET MODEL PITCH YAW START [DURATION [SEED]]"
    # or a YAML mapping; see config/schedule_example.yaml.
    schedule: []
