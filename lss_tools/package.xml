<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lss_tools</name>
  <version>0.1.0</version>
  <description>The lss command line, a ROS 2 YAML launch runner, rosbag2 bag tools and the paper's figures.</description>
  <maintainer email="maintainers@users.noreply.lss.example">lss maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lss_core</exec_depend>
  <exec_depend>lss_ros</exec_depend>
  <exec_depend>lss_msgs</exec_depend>
  <exec_depend>sim_node</exec_depend>
  <exec_depend>controller_nodes</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- mcap and rosbags have no rosdep key: pip installs them (setup.py install_requires, docker/Dockerfile). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
