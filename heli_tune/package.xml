<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_tune</name>
  <version>0.1.0</version>
  <description>Equal tuning effort: robust gain search for every heli-ftc control law (Optuna) over an envelope of perturbed plants and faults on the batched pure closed loop (no ROS).</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>heli_common</exec_depend>
  <exec_depend>heli_model</exec_depend>
  <exec_depend>heli_smc_controller</exec_depend>
  <exec_depend>heli_robustness</exec_depend>
  <exec_depend>heli_campaign</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- no rosdep key: optuna (none in rosdistro's rosdep/python.yaml; from PyPI, pinned in requirements.txt) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
