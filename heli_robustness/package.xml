<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_robustness</name>
  <version>0.1.0</version>
  <description>Monte-Carlo robustness studies and fault-magnitude sweeps of the heli-ftc laws on the pure closed loop (no ROS).</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>heli_common</exec_depend>
  <exec_depend>heli_model</exec_depend>
  <exec_depend>heli_sim_node</exec_depend>
  <exec_depend>heli_fdi</exec_depend>
  <exec_depend>heli_smc_controller</exec_depend>
  <exec_depend>heli_fault_injector</exec_depend>
  <exec_depend>heli_score</exec_depend>
  <exec_depend>heli_campaign</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
