<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_world</name>
  <version>0.1.0</version>
  <description>
    Simulated world of the swarm: robot motion and physics, the radio medium that delivers
    local views, failures, ground truth and sim time.
  </description>
  <maintainer email="swarm@example.com">Swarm Project</maintainer>
  <license>MIT</license>

  <depend>rclpy</depend>
  <depend>swarm_msgs</depend>
  <depend>swarm_robot</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>visualization_msgs</depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-pymunk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
