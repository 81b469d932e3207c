<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>irobot_create_msgs</name>
  <version>0.0.0</version>
  <description>Test fixture: the two hazard messages of iRobot Create 3 (irobot_create_msgs), from their documented definitions, so that tests meet the real type name over DDS. Not installed on robots (they have the real package).</description>
  <maintainer email="swarmgail@example.org">SwarmGAIL developers</maintainer>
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
