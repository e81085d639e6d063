"""Layer 2 of :mod:`heli_common`: wire formats (CDR, message conversions); never rclpy."""
