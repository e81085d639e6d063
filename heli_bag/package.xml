<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_bag</name>
  <version>0.1.0</version>
  <description>The rosbag2 formats of heli-ftc bags (MCAP and sqlite3): writing with durable flushes, reading (fast columnar readers and playback sources), repairing after a crash, the typestore of the graph's types; one error root; pure Python, no rclpy.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>heli_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <!-- no rosdep key: rosbags (none in rosdistro's rosdep/python.yaml; from PyPI, pinned in requirements.txt) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
