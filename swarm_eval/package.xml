<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>swarm_eval</name>
  <version>0.1.0</version>
  <description>
    Evaluation of swarm runs: disconnection detection, recording, headless simulation,
    parameter sweeps, process launching and rendering.
  </description>
  <maintainer email="swarm@example.com">Swarm Project</maintainer>
  <license>MIT</license>

  <depend>rclpy</depend>
  <depend>swarm_msgs</depend>
  <depend>swarm_robot</depend>
  <depend>swarm_world</depend>
  <depend>ament_index_python</depend>
  <depend>rosidl_adapter</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>visualization_msgs</depend>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-imageio-ffmpeg-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-dask-distributed-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>rosidl_parser</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
