<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>etv_design</name>
  <version>0.1.0</version>
  <description>LMI design library: PDC (Theorem 2) and NUIO (Theorems 3-4) synthesis with certificates, the switched and PID baselines' designs, the paper's published numbers, and etv-design</description>
  <maintainer email="etv@example.org">ETV suite maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>etv_core</exec_depend>
  <exec_depend>python3-cvxpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rclpy</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
