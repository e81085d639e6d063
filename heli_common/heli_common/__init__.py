"""Shared helpers of heli-ftc: parameter files, message conversion, ROS environment,
node entry points.

Nothing here imports rclpy at module level except :mod:`heli_common.node_main`, so the pure cores
of the other packages may use :mod:`heli_common.params` and :mod:`heli_common.rosenv` freely.
"""
