"""Layer 4 of :mod:`heli_common`: the rclpy runtime of the nodes (the only layer with rclpy)."""
