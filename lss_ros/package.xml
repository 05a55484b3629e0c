<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lss_ros</name>
  <version>0.1.0</version>
  <description>What the simulator's ROS 2 nodes share: graph names and QoS profiles, parameter declaration with descriptors, and the node runtime.</description>
  <maintainer email="maintainers@users.noreply.lss.example">lss maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lss_core</exec_depend>
  <exec_depend>lss_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
