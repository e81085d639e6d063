# heli_sim_node defaults (ROS 2 params file). Units SI, angles in rad.
# Model values: Quanser 2-DOF helicopter, manufacturer's data (SPEC section 3).
heli_sim_node:
  ros__parameters:
    model:
      k_pp: 0.204      # N·m/V
      # The paper's Table 1 prints 0.0072; the manufacturer's value is 0.072 (SPEC 7.1).
      # With 0.0072 holding θ = 1 rad needs V_y ≈ −22.7 V, beyond ±15 V. See config/overlays/paper_table1_kyy.yaml.
      k_yy: 0.072      # N·m/V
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
