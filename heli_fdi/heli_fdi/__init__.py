"""heli_fdi: active fault-tolerant control for the 2-DOF helicopter.

Pure cores (no rclpy): :mod:`.fdi` (residuals, decision rule, isolation, estimation),
:mod:`.compensation` (what the controller applies in active mode), :mod:`.metrics`.
Adapters: :mod:`.fdi_msg` (heli_interfaces/FdiState), :mod:`.fdi_node` (heli_fdi_node).
Built on :mod:`heli_model` (the model, the IMU model); the controller imports this package, and
the closed-loop study (``heli_fdi_eval``) is :mod:`heli_robustness.fdi_loop` and
:mod:`heli_robustness.fdi_eval`.
"""
