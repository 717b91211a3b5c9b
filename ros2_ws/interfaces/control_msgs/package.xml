<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>control_msgs</name>
  <version>5.8.0</version>
  <description>
    The part of ros-controls/control_msgs (jazzy, 5.8.0) that hydro serves: the FollowJointTrajectory
    action (MoveIt's interface to an arm) with JointTolerance and JointComponentTolerance, and
    JointTrajectoryControllerState. Same package, names and fields as upstream, so the type hashes
    are upstream's; built from the PyPI rosidl wheels by ros2_ws/build_interfaces.py (make venv),
    as no control_msgs wheel exists.
  </description>
  <maintainer email="hydro@example.org">hydro developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
