<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>etv_core</name>
  <version>0.1.0</version>
  <description>ROS-free bottom of the ETV suite: the interface contract, physical parameter sets, errors, the gains file format and the T-S fuzzy model</description>
  <maintainer email="etv@example.org">ETV suite maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
