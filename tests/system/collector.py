"""A test-side node that records every measurement and command of a run."""

import threading
from collections import defaultdict


class Collector:
    """Subscribes to the measurement and control topics of substructures 1..n in ``domain``.

    ``measurements[(step, i)] = (stage, y, ydot, tip_z)``, ``commands[(step, i)] = (u, law)``.
    """

    def __init__(self, domain: int, n: int):
        import rclpy
        from lss_msgs.msg import AssemblyState, ControlCommand, SubstructureMeasurement
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        from lss_ros import ros_graph

        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("test_collector", context=self.ctx)
        qos = ros_graph.qos_profiles()
        from rclpy.qos import QoSProfile

        deep = QoSProfile(
            history=qos["measurement"].history,
            depth=100000,
            reliability=qos["measurement"].reliability,
            durability=qos["measurement"].durability,
        )
        self.measurements = {}
        self.commands = {}
        self.duplicates = defaultdict(int)
        self.states = []
        self.lock = threading.Lock()
        for i in range(1, n + 1):
            self.node.create_subscription(SubstructureMeasurement, ros_graph.measurement_topic(i), self._on_meas, deep)
            self.node.create_subscription(ControlCommand, ros_graph.control_topic(i), self._on_cmd, deep)
        self.node.create_subscription(
            AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, self.states.append, qos["assembly_state"]
        )
        from diagnostic_msgs.msg import DiagnosticArray

        self.diagnostics = []
        self.node.create_subscription(
            DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, self.diagnostics.append, qos["diagnostics"]
        )
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:
                break

    def _on_meas(self, m):
        with self.lock:
            key = (m.step, m.substructure)
            if key in self.measurements:
                self.duplicates["measurement"] += 1
            self.measurements[key] = (m.stage, m.y, m.ydot, m.tip_z)

    def _on_cmd(self, c):
        with self.lock:
            key = (c.step, c.substructure)
            if key in self.commands:
                self.duplicates["command"] += 1
            self.commands[key] = (c.u, c.law)

    def latest_step(self) -> int:
        """Newest step measured so far (-1 before the first), safe while the spin thread adds."""
        with self.lock:
            return max((k for k, _ in self.measurements), default=-1)

    def has_command_from(self, i: int) -> bool:
        with self.lock:
            return any(j == i for _, j in self.commands)

    def close(self):
        import rclpy

        self.ctx.try_shutdown()
        self.thread.join(2)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
