<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>etv_observer</name>
  <version>0.1.0</version>
  <description>Nonlinear Unknown Input Observer (NUIO) for the T-S fuzzy throttle model</description>
  <maintainer email="etv@example.org">ETV suite maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ros_ws</exec_depend>
  <exec_depend>etv_plant</exec_depend>
  <exec_depend>etv_controller</exec_depend>  <!-- switched-UIO baseline core -->
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
