<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_robot</name>
  <version>0.1.0</version>
  <description>
    Robot controllers of the distributed cohesive swarm (Krupke et al., IROS 2015): turn
    each robot's local view into a desired motion and a broadcast.
  </description>
  <maintainer email="swarm@example.com">Swarm Project</maintainer>
  <license>MIT</license>

  <depend>rclpy</depend>
  <depend>swarm_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>builtin_interfaces</depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
