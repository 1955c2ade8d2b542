<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nav_subgoal</name>
  <version>0.1.0</version>
  <description>
    Sensor-based subgoal planner for a disc robot with a 2D laser (Zuo and Chen):
    obstacle point field, obstacle boundary field, Bug-style navigation to a goal
    with no map. Includes a SICK-like fake laser simulator and MCAP bag tools.
  </description>
  <maintainer email="dev@nav-subgoal.invalid">nav_subgoal developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <!-- The bag tools (nav_subgoal.storage, nav_subgoal.bag) also need the pip packages mcap,
       mcap-ros2-support and rosbags, pinned in requirements.txt (pip install -r
       requirements.txt); they have no rosdep key that resolves on every platform. The nodes
       do not import them unless a bag is replayed or recorded. rviz2 is not a dependency:
       launch/sim.launch.py starts it only with rviz:=true. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
