<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypefile="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hcs_can</name>
  <version>0.1.0</version>
  <description>CAN for hcs: the codec over config/hcs.dbc, bus opening and supervision; under sim/ the loopback relay (python-can-remote server) and its python-can plugins, simulation only.</description>
  <maintainer email="hcs@example.org">hcs developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>hcs_common</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
