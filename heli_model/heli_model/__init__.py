"""heli_model: the 2-DOF helicopter's model, pure NumPy (no rclpy, no messages).

:mod:`.model` (paper eqs 7–15: dynamics, input matrix, RK4, saturation, encoder quantisation, and
their scalar kernels), :mod:`.scalar` (NumPy's element-wise functions on one float, for the scalar
kernels of every core), :mod:`.plant` (the plant integrator: RK4 substeps with a zero-order hold,
encoders, damping and disturbance), :mod:`.imu` (the body IMU: gyro and specific force). The
bottom layer: the simulator (heli_sim_node), the controller (heli_smc_controller), the injector's
fault models (heli_fault_injector), the FDI (heli_fdi) and the studies (heli_robustness) all build
on it; it imports nothing of heli-ftc.
"""
