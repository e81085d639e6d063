# Overlay: the paper's Table 1 value of K_yy, for reproducing the paper's printed parameters.
#   heli_sim_node --ros-args --params-file $(share)/config/paper_table1_kyy.yaml
# (given after the defaults it overrides only model.k_yy).
#
# Why it fails (SPEC 7.1): Table 1 prints K_yy = 0.0072 N·m/V, a tenth of the manufacturer's
# 0.072. Holding the helicopter at rest at θ = 1 rad needs K u = [m g l_cm cos θ, 0] (eqs 9-14),
# i.e. V_y = −K_yp m g l_cm cos θ / (K_pp K_yy − K_py K_yp): −2.06 V with 0.072 but −22.7 V with
# 0.0072, beyond the ±15 V yaw limit. With this overlay the yaw axis saturates and cannot hold the
# paper's own setpoint [1, 2] rad; use it only to show that.
heli_sim_node:
  ros__parameters:
    model:
      k_yy: 0.0072     # N·m/V, as printed in the paper's Table 1 (manufacturer: 0.072)
