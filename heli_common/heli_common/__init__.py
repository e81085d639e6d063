"""Shared pieces of heli-ftc, by layer. A layer imports only the layers above it in this list:

1. :mod:`heli_common.contract`: the graph's public contract as plain data (topics, types, QoS
   data, names: SPEC section 2), params-file YAML, the shared errors, JSON-safe results.
   Standard library, NumPy and PyYAML only.
2. :mod:`heli_common.wire`: the messages' wire formats: CDR bytes of the loop's messages and the
   rosidl message <-> NumPy conversions. May import the message packages (``sensor_msgs``,
   ``heli_interfaces``), never rclpy.
3. :mod:`heli_common.system`: the operating system: stop signals, child processes, ROS domain
   leases and environments, atomic files, realtime scheduling and periodic threads, the DDS
   profile files. Standard library only (and :mod:`.contract`); never rclpy.
4. :mod:`heli_common.runtime`: the rclpy side: nodes' described parameters and ``main()``, the
   QoS profiles. The only layer that imports rclpy.

The pure cores of the other packages use layers 1-3 freely; only node adapters use layer 4.
``test/workspace/test_common_layers.py`` checks the rule.
"""
