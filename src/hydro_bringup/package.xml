<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hydro_bringup</name>
  <version>0.1.0</version>
  <description>Scenarios, launch files, an open-loop valve signal node and the `hydro` command line tool (run, launch, topic, bag, report, view) for the hydro suite.</description>
  <maintainer email="hydro@example.org">hydro developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hydro_common</exec_depend>
  <exec_depend>hydro_dynamics</exec_depend>
  <exec_depend>hydro_sim</exec_depend>
  <exec_depend>hydro_control</exec_depend>
  <exec_depend>hydro_vision</exec_depend>
  <exec_depend>hydro_studies</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>            <!-- state_publisher: /tf, /tf_static (built by make venv) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>          <!-- hydro view: the URDF visuals placed by the robot model -->
  <exec_depend>python3-viser-pip</exec_depend>   <!-- hydro view: the web page's 3D scene and charts (PyPI viser) -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
