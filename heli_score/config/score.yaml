# heli_score defaults (ROS 2 params-file form; read by the scorer, which is no ROS node). SI units.
heli_score:
  ros__parameters:
    hf_cutoff: 10.0              # Hz: chattering "high-frequency share" = FFT energy above this
    settling_threshold: 0.02     # 2 % band of the step size for the settling time
    rise_limits: [0.1, 0.9]      # 10-90 % rise time
    v_max_p: 24.0                # V, pitch limit, for saturated_fraction when no controller_state
    v_max_y: 15.0                # V, yaw limit
    align_min_fraction: 0.5      # below this share of exactly matching stamps, align zero-order hold
    plot_max_points: 20000       # figures decimate longer series
