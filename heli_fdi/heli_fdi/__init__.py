"""heli_fdi: active fault-tolerant control for the 2-DOF helicopter.

Pure cores (no rclpy): :mod:`.imu` (simulated IMU), :mod:`.fdi` (residuals, decision rule,
isolation, estimation), :mod:`.compensation` (what the controller applies in active mode),
:mod:`.loop` (closed loop on the pure model), :mod:`.metrics`, :mod:`.evaluate` (heli_fdi_eval).
Adapters: :mod:`.imu_msg` (sensor_msgs/Imu), :mod:`.fdi_msg` (heli_interfaces/FdiState),
:mod:`.fdi_node` (heli_fdi_node).
"""
