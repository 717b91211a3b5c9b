<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydro_common</name>
  <version>0.1.0</version>
  <description>Shared infrastructure of the hydro suite, free of dynamics: the labelled Float64MultiArray layouts of the topic contract (readers and writers), where configuration lives (ament index or source tree) and how descriptions are read, the declared schemas of the config YAMLs (pydantic) and the ModelError of bad descriptions, and the node runner (the only module here importing rclpy).</description>
  <maintainer email="hydro@example.org">hydro developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
