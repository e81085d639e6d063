<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_experiment</name>
  <version>0.1.0</version>
  <description>Experiment runner: starts the node graph, records, injects the scenario faults, scores, reports.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>heli_interfaces</exec_depend>
  <exec_depend>heli_bag</exec_depend>
  <exec_depend>heli_campaign</exec_depend>
  <exec_depend>heli_common</exec_depend>
  <exec_depend>heli_sim_node</exec_depend>
  <exec_depend>heli_smc_controller</exec_depend>
  <exec_depend>heli_fault_injector</exec_depend>
  <exec_depend>heli_record</exec_depend>
  <exec_depend>heli_score</exec_depend>
  <exec_depend>heli_fdi</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
