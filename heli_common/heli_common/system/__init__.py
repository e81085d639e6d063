"""Layer 3 of :mod:`heli_common`: signals, processes, domains, files, scheduling; never rclpy."""
