<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypefile="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hcs_sim_tools</name>
  <version>0.1.0</version>
  <description>Simulation and test tools of hcs: the graph runner and graph specification, device emulators, probes, synthetic bags, offline evaluation, the scenario mode sequencer.</description>
  <maintainer email="hcs@example.org">hcs developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>hcs_msgs</exec_depend>
  <exec_depend>hcs_common</exec_depend>
  <exec_depend>hcs_can</exec_depend>
  <exec_depend>hcs_controller</exec_depend>
  <exec_depend>hcs_plant_sim</exec_depend>
  <exec_depend>hcs_bag</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
