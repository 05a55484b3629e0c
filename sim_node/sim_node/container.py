"""The whole run in one process: plant, assembly manager and every controller.

The fastest deployment (``lss run --deploy composed``): one EventsExecutor
spins the plant, the manager (with ``deploy: composed``, so it starts no
processes) and a :class:`ControllerHost` named ``/lss/controller_container``,
into which the manager loads one controller node per attached substructure
(``load_controller``, as in the hosts deployment). The plant hands its
measurements to the container and takes the commands from it in-process
(:mod:`lss_ros.intra_process`); every message is also on its topic. Node names, topics, services and parameters are
those of the multi-process deployment, so a parameters file serves both.
"""

from __future__ import annotations

from controller_nodes.host import ControllerHost
from lss_ros import ros_graph
from lss_ros.intra_process import LocalDelivery
from lss_ros.node_runtime import run_node
from sim_node.assembly_manager_node import AssemblyManagerNode
from sim_node.plant_node import PlantNode


class RunComposition:
    """Plant + manager + controller container; done when the manager is done."""

    def __init__(self, executor) -> None:
        # Plant and controllers of this process exchange the lockstep messages directly (lss_ros.intra_process);
        # the topics still carry every message for every other reader. Given at construction, so neither
        # creates the entities of the DDS path (the hosts' plant-step reader and batches).
        self.local = LocalDelivery()
        self.plant = PlantNode(local=self.local)
        self.manager = AssemblyManagerNode()
        self.controllers = ControllerHost(executor, node_name=ros_graph.CONTROLLER_CONTAINER_NODE, local=self.local)
        self.nodes = [self.plant, self.manager, self.controllers]
        self.done = self.manager.done

    def get_logger(self):
        return self.manager.get_logger()

    def poll(self) -> None:
        self.controllers.poll()
        if self.plant.done.done() and not self.manager.done.done() and self.plant.exit_code:
            self.manager.done.set_result(self.plant.exit_code)

    def on_shutdown(self) -> None:
        self.controllers.on_shutdown()
        self.manager.on_shutdown()


def main(args=None) -> int:
    return run_node(RunComposition, "container", args, linger=0.5, pass_executor=True)


if __name__ == "__main__":
    raise SystemExit(main())
