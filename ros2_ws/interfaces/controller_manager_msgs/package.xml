<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>controller_manager_msgs</name>
  <version>4.46.0</version>
  <description>
    The part of ros-controls/ros2_control's controller_manager_msgs (jazzy, 4.46.0) that the controller
    node serves: ListControllers, LoadController, ConfigureController, SwitchController and
    UnloadController with ControllerState and ChainConnection. The .msg/.srv files are upstream's,
    copied unchanged, so the type hashes are upstream's (tests/test_interfaces.py); built from the PyPI
    rosidl wheels by ros2_ws/build_interfaces.py (make venv), as no controller_manager_msgs wheel exists.
    Left out: the hardware-component and controller-type services and the lifecycle_msgs-based
    messages (NamedLifecycleState, HardwareComponentState, ControllerManagerActivity).
  </description>
  <maintainer email="hydro@example.org">hydro developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
