<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gail_trainer</name>
  <version>0.1.0</version>
  <description>Gymnasium env, bag to trajectories, GAIL with a swarm-level discriminator, PPO baseline, evaluation</description>
  <maintainer email="swarmgail@example.org">SwarmGAIL developers</maintainer>
  <license>MIT</license>
  <exec_depend>swarm_interface</exec_depend>
  <exec_depend>swarm_robot</exec_depend>
  <exec_depend>swarm_sim_node</exec_depend>
  <exec_depend>swarm_behaviors</exec_depend>
  <exec_depend>feature_aggregator</exec_depend>
  <exec_depend>swarm_bags</exec_depend>
  <exec_depend>turtlebot_controller</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-gymnasium-pip</exec_depend>
  <exec_depend>python3-stable-baselines3-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip only, no rosdep key: imitation (GAIL, BC, DAgger), ray (experiment grids) -->
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
