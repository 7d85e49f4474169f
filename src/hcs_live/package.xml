<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypefile="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hcs_live</name>
  <version>0.1.0</version>
  <description>hcs live view: a Foxglove WebSocket bridge (foxglove.websocket.v1, raw CDR with ros2msg schemas) and the operator's local web page.</description>
  <maintainer email="hcs@example.org">hcs developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>hcs_msgs</exec_depend>
  <exec_depend>hcs_common</exec_depend>
  <exec_depend>hcs_bag</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
