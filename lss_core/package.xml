<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lss_core</name>
  <version>0.1.0</version>
  <description>ROS-free library of the on-orbit assembly simulator: MDMA dynamics, the substructure database (SQLite), assembly plans, control laws, and the rosbag2 MCAP bag format.</description>
  <maintainer email="maintainers@users.noreply.lss.example">lss maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pydantic 2 comes from PyPI (setup.py install_requires): rosdep's python3-pydantic is pydantic 1.10 on Ubuntu noble. -->
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <!-- mcap has no rosdep key: pip installs it (setup.py install_requires, docker/Dockerfile). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
