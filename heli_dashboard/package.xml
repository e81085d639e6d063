<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_dashboard</name>
  <version>0.1.0</version>
  <description>Live web view of the running graph (angles, voltages, sliding variables, the rig, loop health, FDI, a fault panel through the injector's services) and /heli/markers for RViz and Foxglove.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>heli_interfaces</exec_depend>
  <exec_depend>heli_common</exec_depend>
  <exec_depend>heli_fault_injector</exec_depend>
  <exec_depend>python3-tornado</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
