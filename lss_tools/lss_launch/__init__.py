"""``lss launch``: run ROS 2 YAML launch files without the ``launch`` / ``launch_ros`` packages.

* :mod:`.launch_file` parses and resolves a launch file into process descriptions (the entry
  point over :mod:`.parser`, :mod:`.entity`, :mod:`.actions` (one module per action) and
  :mod:`.context`);
* :mod:`.substitutions` implements ``$(var ...)``, ``$(env ...)`` and the other substitutions;
* :mod:`.executables` finds executables and package share directories;
* :mod:`.supervisor` starts and supervises the processes.

ROS-free: nothing here imports rclpy; only the launched processes use ROS.
"""
