<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_play</name>
  <version>0.1.0</version>
  <description>Plays a rosbag2 bag (MCAP or sqlite3) back onto its topics with its original timing, read with rosbags.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>heli_interfaces</exec_depend>
  <exec_depend>heli_bag</exec_depend>
  <exec_depend>heli_common</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
