<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_robot</name>
  <version>0.1.0</version>
  <description>The TurtleBot 4-like robot of the swarm, shared by the simulator and the real robot: limits and sizes, the sensor model, observation sets, hardware protection, the arena file format</description>
  <maintainer email="swarmgail@example.org">SwarmGAIL developers</maintainer>
  <license>MIT</license>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
