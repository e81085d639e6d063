<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_campaign</name>
  <version>0.1.0</version>
  <description>A simulation campaign, shared by the graph runner and the pure studies: the scenario files (which cases run), the engine that runs work units (this process, a process pool or a Dask cluster), the equal-tuning-effort verdicts on their results; pure Python, no rclpy.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-yaml</exec_depend>
  <!-- no rosdep key: distributed (none in rosdistro's rosdep/python.yaml; from PyPI, pinned in requirements.txt) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
