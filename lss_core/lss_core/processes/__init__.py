"""Child processes, the operating-system side of a run (Linux; ROS-free, so every layer may use it).

- :mod:`.parent`: a child that dies with its parent, the one way the project
  does it (``lss run``, ``lss host``, ``lss bag record``, ``lss launch`` and
  the assembly manager's controller processes);
- :mod:`.supervision`: one child's supervision (start, exit, restart, an
  ordered stop that escalates from SIGINT to SIGTERM and SIGKILL), driven by
  ``lss launch``'s supervisor and by the assembly manager alike.
"""
