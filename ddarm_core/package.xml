<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ddarm_core</name>
  <version>0.1.0</version>
  <description>DDArm's compiled core: the plant's tick (RK4 over Pinocchio's ABA, drives, friction, end stops, encoders) and the servo law's tick, as the Python module ddarm_core.</description>
  <maintainer email="ddarm-dev@example.com">DDArm developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <!-- Pinocchio and Eigen: the pin and cmeel-eigen wheels in the venv, or a ROS install's
       pinocchio; nanobind: pip (requirements.lock) -->
  <build_depend>pinocchio</build_depend>
  <build_depend>eigen</build_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
