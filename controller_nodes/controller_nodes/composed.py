"""All controllers in one process: a container that follows the assembly state.

Node ``/lss/controller_container`` subscribes to the latched
``/lss/assembly_state`` and hosts one :class:`ControllerNode` per attached
substructure, in the same executor (the node names, topics and behaviour
are those of the one-process-per-controller deployment). Each measurement
topic is subscribed once, by the container, and handed to the (up to three)
hosted controllers that read it: a third of the deliveries per step. The law and gains
of every hosted controller come from the container's own parameters
``law`` and ``gains.<position>.<name>``.
"""

from __future__ import annotations

from lss_msgs.msg import AssemblyState, SubstructureMeasurement
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from controller_nodes.controller_node import ControllerNode, controller_parameters
from lss_ros import message_auth, ros_graph
from lss_ros.node_parameters import declare_parameters
from lss_ros.node_runtime import run_node


class ControllerContainer(Node):
    """Creates hosted controllers as substructures appear.

    Nodes are created in :meth:`poll`, between executor spins, never inside
    a callback.
    """

    def __init__(self, executor=None, **kwargs) -> None:
        super().__init__(ros_graph.CONTROLLER_CONTAINER_NODE, namespace=ros_graph.NAMESPACE, **kwargs)
        specs = [s for s in controller_parameters() if s.name != "substructure"]
        self.p = declare_parameters(self, specs)
        self.executor_ref = executor
        self.hosted: dict[int, ControllerNode] = {}
        self.pending: list[int] = []
        self.topic_subs: dict[int, object] = {}
        #: The newest authentic measurement seen on each topic: a controller hosted later (a substructure
        #: just attached) gets it at once, as a node of its own would from the topic's transient-local history.
        self.latest: dict[int, object] = {}
        self.done = Future()
        self.signer = message_auth.node_signer()
        self.create_subscription(
            AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, self._on_state, ros_graph.qos_profiles()["assembly_state"]
        )

    def _on_state(self, msg: AssemblyState) -> None:
        for info in msg.substructures:
            if info.index not in self.hosted and info.index not in self.pending:
                self.pending.append(int(info.index))

    def poll(self) -> None:
        """Create the controllers that the last assembly states asked for."""
        while self.pending:
            i = self.pending.pop(0)
            overrides = [Parameter("substructure", value=i)] + [
                Parameter(name, value=value) for name, value in self.p.items()
            ]
            node = ControllerNode(
                ros_graph.controller_node_name(i), subscribe_measurements=False, parameter_overrides=overrides
            )
            self.hosted[i] = node
            for j in node.reads:
                if j not in self.topic_subs:
                    self.topic_subs[j] = self.create_subscription(
                        SubstructureMeasurement,
                        ros_graph.measurement_topic(j),
                        lambda msg, j=j: self._dispatch(j, msg),
                        ros_graph.qos_profiles()["measurement"],
                    )
            if self.executor_ref is not None:
                self.executor_ref.add_node(node)
            for j in node.reads:
                if j in self.latest:
                    node.on_measurement(j, self.latest[j], checked=True)
            self.get_logger().info(f"hosting controller {i}")

    def _dispatch(self, j: int, msg) -> None:
        """Hand topic j's measurement to the controllers that read it; its MAC is checked once, here."""
        authentic = message_auth.authentic(self.signer, msg)
        if authentic and (j not in self.latest or msg.step >= self.latest[j].step):
            self.latest[j] = msg
        for i in (j - 1, j, j + 1):
            node = self.hosted.get(i)
            if node is not None:
                if authentic:
                    node.on_measurement(j, msg, checked=True)
                else:
                    node._refuse("measurement")

    def on_shutdown(self) -> None:
        for node in self.hosted.values():
            node.destroy_node()
        self.hosted.clear()


def main(args=None) -> int:
    return run_node(ControllerContainer, "controller_container", args, pass_executor=True)


if __name__ == "__main__":
    raise SystemExit(main())
