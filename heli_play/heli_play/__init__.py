"""heli_play: play a rosbag2 bag back onto its topics (``ros2 bag play`` is not on PyPI).

Pure part: :mod:`.source` (the bag's topics and messages in time order, read with rosbags).
Adapter: :mod:`.player` (the rclpy publishers and the ``heli_play`` console script).
"""
