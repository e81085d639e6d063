# heli_sim_node defaults (ROS 2 params file). Units SI, angles in rad, times in s.
# Every parameter is described (unit, range) in `heli_sim_node --help` and heli_sim_node/README.md.
# Live: everything except mode, rate_hz and initial_state can be set while the node runs
# (e.g. the fault injector's component faults set damping.pitch / damping.yaw).
heli_sim_node:
  ros__parameters:
    mode: realtime          # realtime (200 Hz wall-clock timer) | lockstep (publishes /clock, steps on the answering command)
    rate_hz: 200.0          # sample/control rate, Hz (T_s = 0.005 s)
    substeps: 2             # RK4 steps per sample period (integration step T_s / substeps)
    encoder:
      counts_pitch: 4096    # counts/rev, pitch encoder (resolution 2π/4096 rad)
      counts_yaw: 8192      # counts/rev, yaw encoder
    end_stops:
      enable: false         # off: the paper starts at the origin and asks for θ = 1 rad
      pitch_min: -0.7069    # rad (−40.5°, where the real rig rests)
      pitch_max: 0.7069     # rad (+40.5°)
    initial_state: [0.0, 0.0, 0.0, 0.0]   # [θ, ψ, θ̇, ψ̇] at t = 0, rad and rad/s
    damping:                # B_p, B_y of eqs 13-14 (the one source of the true damping), N·m·s/rad
      pitch: 0.800
      yaw: 0.318
    command_timeout: 0.5    # s without /heli/motor_voltages before safe_voltages apply; 0 = never
    safe_voltages: [0.0, 0.0]   # [V_m,p, V_m,y] applied on command timeout (motors off), V
    disturbance:
      max_torque: 20.0      # N·m per axis: larger /heli/disturbance torques are dropped (motors give <= 4.9 N·m); 0 = no limit
    lockstep:
      timeout: 1.0          # wall s to wait for the command answering the latest sample
      min_subscribers: 0    # first sample waits for this many subscribers on joint_states and ground_truth
    stop_time: 0.0          # plant time at which the sim stops stepping, s; 0 = never
    exit_at_stop: false     # exit with code 0 at stop_time
    # Body IMU (heli_sim_node/imu.py; frames FRD, docs/fdi.md): published on /heli/imu_raw each sample
    # with the sample's stamp; heli_fault_injector relays it to /heli/imu (IMU faults applied).
    imu:
      enable: true                       # publish /heli/imu_raw (sensor_msgs/Imu) each sample
      gyro_noise: [0.002, 0.002, 0.002]  # rad/s, white-noise std per sample (200 Hz)
      accel_noise: [0.05, 0.05, 0.05]    # m/s², white-noise std per sample
      gyro_bias: [0.0, 0.0, 0.0]         # rad/s, constant
      accel_bias: [0.0, 0.0, 0.0]        # m/s², constant
      lever_arm: [0.0, 0.0, 0.0]         # m, IMU position from the pivot (body frame)
      centripetal: false                 # add tangential/centripetal terms of the lever arm
      g: 9.81                            # m/s² (gravity the accelerometer reads)
      seed: 7                            # noise generator seed (0 <= seed < 2**32)
    # realtime mode: SCHED_FIFO priority of the loop's threads (the tick, the executor thread, DDS
    # user-data reception; never DDS housekeeping; 1-99, below threaded IRQs at 50), so
    # the 200 Hz loop keeps its period on a busy machine; 0 = normal scheduling. Needs root,
    # CAP_SYS_NICE or an rtprio limit; without it the node warns and runs normally.
    realtime:
      priority: 30
      # DDS housekeeping and discovery threads (normal scheduling) at this nice value: they
      # hold locks the loop's threads wait for (-20..0; 0 = leave them; benchmarks/results.md 0.3c)
      housekeeping_nice: -15
    paused: false           # true: hold the plant until set false (heli_experiment starts the sim paused)
    # Model values: Quanser 2-DOF helicopter, manufacturer's data (SPEC section 3).
    model:
      k_pp: 0.204      # N·m/V
      # The paper's Table 1 prints 0.0072; the manufacturer's value is 0.072 (SPEC 7.1).
      # With 0.0072 holding θ = 1 rad needs V_y ≈ −22.7 V, beyond ±15 V. See config/paper_table1_kyy.yaml.
      k_yy: 0.072      # N·m/V
      k_py: 0.0068     # N·m/V
      k_yp: 0.0219     # N·m/V
      m_heli: 1.3872   # kg
      l_cm: 0.186      # m
      j_eq_p: 0.0384   # kg·m²
      j_eq_y: 0.0432   # kg·m²
      g: 9.81          # m/s²
      v_max_p: 24.0    # V
      v_max_y: 15.0    # V
