<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_fault_injector</name>
  <version>0.1.0</version>
  <description>Sensor, actuator and component fault injection between plant and controller.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>heli_interfaces</exec_depend>
  <exec_depend>heli_model</exec_depend>
  <exec_depend>heli_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
