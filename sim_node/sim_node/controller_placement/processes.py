"""``process`` placement: each controller in a process of its own, started and restarted by the manager."""

from __future__ import annotations

import sys
import time

from lss_ros import ros_graph
from sim_node.controller_placement.base import Placement


class ControllerProcesses(Placement):
    """One ``controller_nodes.controller_node`` process per substructure (``processes`` keyed by substructure)."""

    def start(self, i: int) -> None:
        if not self.manager.plan.controller.enabled:
            return
        child = self.spawn(i, self.command(i), f"controller_{i}.log")
        self.manager.get_logger().info(f"started controller {i} (pid {child.pid})")

    def command(self, i: int) -> list[str]:
        """The command line of controller i's process."""
        args = self.node_arguments(ros_graph.controller_node_name(i), self.controller_parameters(i))
        return [sys.executable, "-m", "controller_nodes.controller_node", *args]

    def tick(self) -> None:
        """A controller process that exited is started again at once with ``respawn`` (the plant waits for it)."""
        log = self.manager.get_logger()
        for i, child in list(self.processes.items()):
            code = child.poll()
            if code is None:
                continue
            log.warning(f"controller {i} exited with code {code}")
            if not self.manager.finished and child.schedule_restart(time.monotonic()):
                child.respawn_at = None
                self.start_child(child, f"controller_{i}.log")
                log.info(f"started controller {i} (pid {child.pid})")
            else:
                del self.processes[i]
