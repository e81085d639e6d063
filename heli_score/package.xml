<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>heli_score</name>
  <version>0.1.0</version>
  <description>Offline scoring of heli-ftc bags: ISE/IAE/ITSE/ITAE, step metrics, chattering, tables and plots.</description>
  <maintainer email="heli-ftc@example.com">heli-ftc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>heli_bag</exec_depend>
  <exec_depend>heli_common</exec_depend>
  <exec_depend>heli_fdi</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
