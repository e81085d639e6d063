"""sensor_msgs/Imu conversions now live in :mod:`heli_sim_node.imu_msg`; re-exported here."""
from heli_sim_node.imu_msg import *  # noqa: F401,F403
from heli_sim_node.imu_msg import __all__  # noqa: F401
