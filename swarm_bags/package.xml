<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_bags</name>
  <version>0.1.0</version>
  <description>Demonstration bags: MCAP rosbag2 writer, reader, recovery, info, session record, replay into trajectories, the recorder and script-player nodes</description>
  <maintainer email="swarmgail@example.org">SwarmGAIL developers</maintainer>
  <license>MIT</license>
  <exec_depend>swarm_interface</exec_depend>
  <exec_depend>swarm_robot</exec_depend>
  <exec_depend>swarm_sim_node</exec_depend>
  <exec_depend>swarm_behaviors</exec_depend>
  <exec_depend>feature_aggregator</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- pip only, no rosdep key: mcap (MCAP reading and writing), imitation (trajectories) -->
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
