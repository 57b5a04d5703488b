<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mep_ros</name>
  <version>0.1.0</version>
  <description>Markov Encapsulation Process: learn high-level skills from how the world responds to primitive actions, and serve them as ROS 2 services.</description>
  <maintainer email="mep-ros@example.com">mep_ros maintainers</maintainer>
  <license>MIT</license>

  <!-- colcon builds mep_ros with CMakeLists.txt, which also builds the nested interface package
       mep_msgs/ into the same install prefix (docs/ros.md, "Why this layout"). So mep_ros declares
       what building mep_msgs needs, and not mep_msgs itself: rosdep, like colcon, does not look
       below a folder that is a package, and would look mep_msgs up as a system package. -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <buildtool_depend>python3-setuptools</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-graphviz</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <!-- on the package index only: rosdep's pip form -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>sensor_msgs</test_depend>  <!-- the demo robot, examples/tabletop_robot.py -->
  <test_depend>test_msgs</test_depend>
  <test_depend>python3-py-trees</test_depend>  <!-- examples/py_trees_skill.py -->

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
