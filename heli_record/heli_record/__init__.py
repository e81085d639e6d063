"""rosbag2 recorder of every /heli topic and /clock, written with rosbags."""
