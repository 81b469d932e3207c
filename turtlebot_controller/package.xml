<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>turtlebot_controller</name>
  <version>0.1.0</version>
  <description>Policy runtime on a real or simulated TurtleBot 4 with a hardware protection layer</description>
  <maintainer email="swarmgail@example.org">SwarmGAIL developers</maintainer>
  <license>MIT</license>
  <exec_depend>swarm_interface</exec_depend>
  <exec_depend>swarm_robot</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- irobot_create_msgs (hazard_detection) is imported when installed, as on every TurtleBot 4 -->
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
