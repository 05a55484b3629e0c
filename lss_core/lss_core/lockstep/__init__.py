"""ROS-free state machines that the nodes drive (README "Architecture").

- :mod:`.plant_gate`: what the plant accepts for step k, what it rejects and
  counts, timeouts and lost controllers, the hold between control steps;
- :mod:`.controller_sync`: a controller's step synchroniser (which step's
  measurements are complete) and its law schedule (switches at a step);
- :mod:`.run_state`: the assembly manager's run, an explicit enum of states
  whose events return the actions the node carries out.

Each has unit tests that run in milliseconds, without ROS
(``tests/lockstep/``); the nodes only turn messages, timers and services into
calls on them.
"""
