<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sim_node</name>
  <version>0.1.0</version>
  <description>Plant, assembly-manager and recorder nodes of the on-orbit assembly simulator: thin ROS 2 shells over lss_core.</description>
  <maintainer email="maintainers@users.noreply.lss.example">lss maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lss_core</exec_depend>
  <exec_depend>lss_ros</exec_depend>
  <exec_depend>lss_msgs</exec_depend>
  <exec_depend>controller_nodes</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
