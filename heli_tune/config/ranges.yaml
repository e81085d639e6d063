# Search ranges of heli_tune, beside the laws' own parameters: every name below is a parameter
# of heli_smc_controller (heli_smc_controller/config/controller.yaml), per axis [pitch, yaw].
# low/high in the parameter's unit; log: true searches on a log scale. A parameter of the law
# not listed keeps its controller.yaml value. The default gains must lie inside the ranges
# (they are the first candidate). Units: docs/gains.md and controller.yaml.
heli_tune:
  ros__parameters:
    ranges:
      reaching_law:
        surface.c:            {low: [0.3, 0.3], high: [30.0, 20.0], log: true}      # 1/s
        reaching_law.xi:      {low: [2.0, 1.0], high: [60.0, 40.0], log: true}     # rad/s²
      paper_super_twisting:
        surface.c:            {low: [0.3, 0.3], high: [30.0, 20.0], log: true}
        paper_super_twisting.xi: {low: [2.0, 1.0], high: [60.0, 40.0], log: true}  # rad/s²
      super_twisting:
        surface.c:            {low: [0.3, 0.3], high: [30.0, 20.0], log: true}
        super_twisting.k1:    {low: [1.0, 1.0], high: [20.0, 15.0], log: true}     # (rad/s)^0.5/s
        super_twisting.k2:    {low: [2.0, 1.0], high: [120.0, 80.0], log: true}    # rad/s³
        super_twisting.z_max: {low: [10.0, 5.0], high: [200.0, 120.0], log: false}   # rad/s²
      boundary_layer:
        surface.c:            {low: [0.3, 0.3], high: [30.0, 20.0], log: true}
        boundary_layer.xi:    {low: [2.0, 1.0], high: [150.0, 80.0], log: true}     # rad/s²
        boundary_layer.phi:   {low: [0.01, 0.01], high: [1.0, 1.0], log: true}    # rad/s
      pid:
        pid.kp:               {low: [10.0, 5.0], high: [200.0, 150.0], log: true}  # V/rad
        pid.ki:               {low: [1.0, 1.0], high: [400.0, 300.0], log: true}    # V/(rad s)
        pid.kd:               {low: [0.5, 0.5], high: [40.0, 40.0], log: true}     # V s/rad
