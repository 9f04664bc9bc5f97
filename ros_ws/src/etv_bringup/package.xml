<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>etv_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up and analysis on top of the suite: etv-run and scenarios, the closed loop on the pure cores, metrics, plots, the reproduction report, etv-bag, etv-identify and etv-demo</description>
  <maintainer email="etv@example.org">ETV suite maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>etv_bag</exec_depend>
  <exec_depend>etv_controller</exec_depend>
  <exec_depend>etv_core</exec_depend>
  <exec_depend>etv_design</exec_depend>
  <exec_depend>etv_observer</exec_depend>
  <exec_depend>etv_plant</exec_depend>
  <exec_depend>etv_reference</exec_depend>
  <exec_depend>etv_ros</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
