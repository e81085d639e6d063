# heli_fdi_node defaults (ROS 2 params file). SI units, angles in rad, times in s (message stamps).
# Residuals, decision rule, isolation and the false-alarm bound: docs/fdi.md.
heli_fdi_node:
  ros__parameters:
    fdi:
      rate_hz: 200.0               # Hz, sample rate (one test per channel per sample)
      complementary_tau: 1.0       # s, pitch complementary filter: gyro short-term, accelerometer long-term
      yaw_reference_tau: 5.0       # s, slow reference of the yaw residual (absorbs gyro drift; frozen on detection)
      rate_filter_tau: 0.05        # s, low-pass of encoder and gyro rates in the rate residual
      observer_gain: 20.0          # 1/s, momentum observer bandwidth K_O
      window: 0.05                 # s, moving-mean window of the test
      false_alarms_per_hour: 0.01  # FA budget of the union bound (expected false alarms per hour)
      sigma_margin: 1.0            # factor on sigma below (>= 1 is more conservative)
      sigma:                       # per channel: heli_fdi_eval --calibrate (max(std, max|m|/(h/2)) of
                                   # fault-free window means, 2 x 8 loops x 40 s), rounded up ~25 %
        angle_pitch: 0.0025         # rad
        angle_yaw: 0.0004           # rad
        rate_pitch: 0.0065           # rad/s
        rate_yaw: 0.003             # rad/s
        model_pitch: 0.004          # N·m
        model_yaw: 0.0013            # N·m
      arm_time: 0.5                # s after the first sample before alarms may be raised
      isolation_window: 0.05       # s after the first alarm to collect the channels that fired
      estimate_tau: 2.0            # s, forgetting time of the actuator/component regression
      estimate_min_time: 0.3       # s after detection before actuator/component estimates are used
      bias_tau: 0.1                # s, low-pass of the sensor residual (the compensation's bias)
      tie_tolerance: 0.05          # relative RSS difference under which two hypotheses tie
      min_loss: 0.03               # smallest actuator loss reported as a faulty axis
      min_damping: 0.05            # N·m·s/rad, smallest damping change reported as a faulty axis
      max_loss: 0.8                # the compensation uses at most this loss (u/(1-l) bounded)
    topics:
      measured: /heli/measured_joint_states
      imu: /heli/imu
      command: /heli/voltage_cmd
      controller_state: /heli/controller_state
      state: /heli/fdi_state
    sync:
      max_pending: 50              # samples kept while waiting for the matching IMU / command
    # Nominal model (eqs 7-14), same names as heli_sim_node/config/sim.yaml.
    model:
      k_pp: 0.204      # N·m/V
      k_yy: 0.072      # N·m/V (manufacturer's; Table 1's 0.0072 is a misprint, SPEC 7.1)
      k_py: 0.0068     # N·m/V
      k_yp: 0.0219     # N·m/V
      b_p: 0.800       # N·m·s/rad
      b_y: 0.318       # N·m·s/rad
      m_heli: 1.3872   # kg
      l_cm: 0.186      # m
      j_eq_p: 0.0384   # kg·m²
      j_eq_y: 0.0432   # kg·m²
      g: 9.81          # m/s²
      v_max_p: 24.0    # V
      v_max_y: 15.0    # V
