<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypefile="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hcs_cli</name>
  <version>0.1.0</version>
  <description>hcs: one console command whose verbs mirror ros2cli (run, node, topic, param, service, bag, mode).</description>
  <maintainer email="hcs@example.org">hcs developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>hcs_msgs</exec_depend>
  <exec_depend>hcs_common</exec_depend>
  <exec_depend>hcs_bag</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
