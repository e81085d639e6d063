"""heli_play: play a rosbag2 bag back onto its topics (``ros2 bag play`` is not on PyPI).

The bag's topics and messages in time order come from :mod:`heli_bag.source` (pure);
:mod:`.player` is the rclpy adapter (the publishers and the ``heli_play`` console script).
"""
