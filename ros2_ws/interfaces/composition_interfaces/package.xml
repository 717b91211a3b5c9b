<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>composition_interfaces</name>
  <version>2.0.2</version>
  <description>
    The LoadNode, ListNodes and UnloadNode services of ros2/rcl_interfaces' composition_interfaces
    (jazzy, 2.0.2), unchanged: launch_ros.actions imports them (LoadComposableNodes), so the real
    `ros2 launch` cannot load a Python launch file without them; built from the PyPI rosidl wheels by
    ros2_ws/build_interfaces.py (make venv), as no composition_interfaces wheel exists.
  </description>
  <maintainer email="hydro@example.org">hydro developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>rcl_interfaces</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
