<?xml version="1.0"?>
<package format="3">
  <name>bond</name>
  <version>4.1.2</version>
  <description>
    The messages of bond_core's bond package (msg/Status, msg/Constants), the heartbeat that
    nav2's lifecycle manager keeps with each node it manages, generated locally for sievemcl's
    ROS 2 tests (bond is not on PyPI). The definitions are the public ones, so the type hashes
    match those of a ROS 2 Jazzy install.
  </description>
  <maintainer email="sievemcl@example.invalid">sievemcl</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
