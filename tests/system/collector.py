"""A test-side node that records every measurement and command of a run."""

import json
import threading
from collections import defaultdict
from pathlib import Path

from waiting import wait_for


class Collector:
    """Subscribes to the measurement and control topics of substructures 1..n in ``domain``.

    ``measurements[(step, i)] = (stage, y, ydot, tip_z)``, ``commands[(step, i)] = (u, law)``.
    ``changed`` (a ``threading.Condition`` on ``lock``) is notified for every message received,
    so a test waits for a message with ``wait_for`` instead of for a fixed time.
    """

    def __init__(self, domain: int, n: int, key=None):
        """``key``: the run's ``lss_core.auth.RunKey``; messages without its MAC are counted in ``foreign``, not kept."""
        import rclpy
        from lss_msgs.msg import AssemblyState, ControlCommand, SubstructureMeasurement
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor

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
        # The plant's step latches; measurements and commands are volatile streams whose writers start
        # only once this collector reads them (the run's wait_for_readers names it).
        deep_latched = QoSProfile(
            history=qos["plant_step"].history,
            depth=100000,
            reliability=qos["plant_step"].reliability,
            durability=qos["plant_step"].durability,
        )
        from lss_core.auth import Signer

        self.signer = Signer(key)
        self.foreign = 0
        self.errors: list[str] = []  # exceptions raised in the collector's callbacks
        #: U applied over step k-1, per substructure, from the plant's (authenticated) step message of step k.
        self.applied = {}
        self.measurements = {}
        self.commands = {}
        self.duplicates = defaultdict(int)
        self.states = []
        self.newest = -1
        self.n = n
        self.lock = threading.RLock()  # re-entrant: wait_for predicates may call the methods below
        self.changed = threading.Condition(self.lock)
        from lss_msgs.msg import PlantStep

        # Raw CDR, decoded by lss_ros.wire (as the run's nodes do): a Python reader that builds message
        # objects falls behind a fast run on two busy cores and loses samples (seen at 420 steps/s).
        self.node.create_subscription(
            PlantStep, ros_graph.PLANT_STEP_TOPIC, self._on_plant_step, deep_latched, raw=True
        )
        for i in range(1, n + 1):
            self.node.create_subscription(
                SubstructureMeasurement, ros_graph.measurement_topic(i), self._on_meas, deep, raw=True
            )
            self.node.create_subscription(ControlCommand, ros_graph.control_topic(i), self._on_cmd, deep, raw=True)
        from lss_ros.authentic_reader import message_check

        self._state_check = message_check(self.signer, AssemblyState)  # on the bytes: ~1 us a forged state
        self.node.create_subscription(
            AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, self._on_state, qos["assembly_state"], raw=True
        )
        from diagnostic_msgs.msg import DiagnosticArray

        self.diagnostics = []
        self.node.create_subscription(DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, self._on_diag, qos["diagnostics"])
        # The EventsExecutor: SingleThreadedExecutor.spin_once rebuilds its wait set for every message
        # (about 0.1 ms with a dozen subscriptions), and on two cores shared with a run of 420 steps/s
        # this reader fell behind by more than the writers' history and lost samples.
        self.executor = EventsExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        from rclpy.executors import ExternalShutdownException
        from rclpy.task import Future

        never = Future()
        while self.ctx.ok():
            try:
                self.executor.spin_until_future_complete(never, timeout_sec=0.05)
            except (ExternalShutdownException, KeyboardInterrupt):
                break
            except Exception as exc:  # a callback failed: keep collecting, and say so in the test's report
                if not self.ctx.ok():
                    break
                self.errors.append(repr(exc))

    def _wire_authentic(self, decode, data):
        """The decoded message if it carries the run's MAC, else None (counted in ``foreign``)."""
        from lss_ros import message_auth, wire

        try:
            m = decode(data)
        except wire.DecodeError:
            m = None
        if m is not None and message_auth.wire_authentic(self.signer, m):
            return m
        with self.lock:
            self.foreign += 1
        return None

    def _on_meas(self, data):
        from lss_ros import wire

        m = self._wire_authentic(wire.decode_measurement, data)
        if m is None:
            return
        with self.lock:
            key = (m.step, m.substructure)
            if key in self.measurements:
                self.duplicates["measurement"] += 1
            self.measurements[key] = (m.stage, m.y, m.ydot, m.tip_z)
            self.newest = max(self.newest, m.step)
            self.changed.notify_all()

    def _on_plant_step(self, data):
        from lss_ros import wire

        s = self._wire_authentic(wire.decode_plant_step, data)
        if s is None:
            return
        with self.lock:
            self.applied[int(s.step)] = list(s.u_applied)
            self.changed.notify_all()

    def _on_cmd(self, data):
        from lss_ros import wire

        c = self._wire_authentic(wire.decode_command, data)
        if c is None:
            return
        with self.lock:
            key = (c.step, c.substructure)
            if key in self.commands:
                self.duplicates["command"] += 1
            self.commands[key] = (c.u, c.law)
            self.changed.notify_all()

    def _on_state(self, data):
        s = self._state_check(data)
        if s is None:
            with self.lock:
                self.foreign += 1
            return
        with self.lock:
            self.states.append(s)
            self.changed.notify_all()

    def _on_diag(self, d):
        with self.lock:
            self.diagnostics.append(d)
            self.changed.notify_all()

    def latest_step(self) -> int:
        """Newest step measured so far (-1 before the first), safe while the spin thread adds."""
        with self.lock:
            return self.newest

    def has_command_from(self, i: int) -> bool:
        with self.lock:
            return any(j == i for _, j in self.commands)

    def wait_for(self, predicate, timeout: float, what: str) -> None:
        """Block until ``predicate()`` holds, checked on every message; AssertionError after ``timeout`` s."""
        wait_for(self.changed, predicate, timeout, what)

    def wait_for_step(self, step: int, timeout: float = 120.0) -> None:
        """Until some measurement of ``step`` or a later one has arrived."""
        self.wait_for(lambda: self.newest >= step, timeout, f"a measurement of step {step} or later")

    def plant_statuses(self) -> list:
        """The messages of the plant's /diagnostics statuses received so far."""
        with self.lock:
            return [st.message for d in self.diagnostics for st in d.status]

    def wait_for_run_end(
        self,
        summary: Path,
        commands: bool = True,
        final_status: bool = False,
        timeout: float = 30.0,
        flooded: tuple = (),
    ) -> None:
        """After a run: until the last step's messages (of the run's ``summary.json``) are in.

        That is the measurement of every substructure 1..n at the last step, with
        ``commands`` their command too, and with ``final_status`` the plant's final
        /diagnostics status ("... at step LAST"). A topic's samples arrive in order,
        so the last one means all the earlier ones that will ever come are in. The
        command topics of ``flooded`` substructures are not waited for: this Python
        reader, behind a flood on them, can lose any of their samples for good (its
        history overflows before it takes them), the last one too.
        """
        last = json.loads(Path(summary).read_text())["steps"]  # integration steps: the last step index
        keys = [(last, i) for i in range(1, self.n + 1)]
        command_keys = [k for k in keys if k[1] not in flooded]

        def arrived():
            return (
                all(k in self.measurements for k in keys)
                and (not commands or all(k in self.commands for k in command_keys))
                and (not final_status or any(m.endswith(f" at step {last}") for m in self.plant_statuses()))
            )

        parts = ["measurements" + (" and commands" if commands else "") + f" of step {last} for 1..{self.n}"]
        if final_status:
            parts.append(f"the plant's final status 'at step {last}'")

        def missing():
            with self.lock:
                meas = [k for k in keys if k not in self.measurements]
                cmds = [k for k in command_keys if commands and k not in self.commands]
                return (
                    f"missing measurements {meas}, commands {cmds}; newest step measured {self.newest}, "
                    f"{len(self.measurements)} measurements, {len(self.commands)} commands; "
                    f"plant statuses {self.plant_statuses()[-3:]}; {self.foreign} refused as foreign, "
                    f"callback errors {self.errors[:3]}"
                )

        wait_for(self.changed, arrived, timeout, " and ".join(parts), detail=missing)

    def close(self):
        import rclpy

        self.ctx.try_shutdown()
        self.thread.join(2)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
