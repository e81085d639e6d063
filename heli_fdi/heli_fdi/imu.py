"""The IMU model now lives in :mod:`heli_sim_node.imu` (the sim publishes it; one definition, no
build cycle). Re-exported here so ``from heli_fdi.imu import ImuModel`` keeps working."""
from heli_sim_node.imu import *  # noqa: F401,F403
from heli_sim_node.imu import __all__  # noqa: F401
