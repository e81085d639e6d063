"""Layer 1 of :mod:`heli_common`: the graph's contract as plain data (no rclpy, no messages)."""
