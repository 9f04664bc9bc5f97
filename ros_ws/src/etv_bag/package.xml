<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>etv_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP bags without rclpy (writer, reader) and the etv-record recorder node</description>
  <maintainer email="etv@example.org">ETV suite maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>etv_core</exec_depend>
  <exec_depend>etv_ros</exec_depend>
  <exec_depend>python3-foxglove-sdk</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-mcap-ros2-support</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags</test_depend>
  <test_depend>std_msgs</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
