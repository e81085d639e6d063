"""heli_bag: the rosbag2 formats of heli-ftc bags (MCAP, sqlite3); pure, no rclpy."""
