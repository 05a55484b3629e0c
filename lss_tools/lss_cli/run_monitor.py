"""``lss run``'s view of the live graph: the plant's counters and lost controllers, and the live line.

:class:`GraphMonitor` follows /lss/assembly_state and /diagnostics from its own rclpy context, in a thread
of lss run.
"""

from __future__ import annotations

import contextlib
import re
import sys
import threading
import time

from lss_ros import ros_graph

#: The node lss run watches the run with (its live line and the summary's counters).
MONITOR_NODE = "lss_run_monitor"


class GraphMonitor:
    """Follows the run from /lss/assembly_state and /diagnostics (its own rclpy context).

    Keeps the plant's last diagnostics (its counters and lost controllers),
    every controller that was ever lost and how often each was lost. Shows a
    live line on a terminal. The simulated time comes from the plant's status
    (every ``status_period``, 1 s of wall time), not from /clock: a reader of
    /clock gets every step, and its CPU would come off a graph that is bound by
    CPU.
    """

    _LOST = re.compile(r"no command from controller (\d+) for step (\d+)")

    def __init__(self, domain: int, n_total: int, stream=sys.stderr, start: bool = True):
        self.stream = stream
        try:
            self.show = stream.isatty()
        except (AttributeError, ValueError):
            self.show = False
        self.n_total = n_total
        self.t = None
        self.stage = 0
        self.plant = {}  # the plant's last diagnostics values (str -> str)
        self.plant_message = ""
        self.lost_events = {}  # substructure -> times it was lost (timeouts that started a loss)
        self.ever_lost = set()
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.stop = threading.Event()
        self.thread = None
        if start:
            self.thread = threading.Thread(target=self._run, args=(domain,), daemon=True)
            self.thread.start()

    def on_diagnostics(self, msg) -> None:
        for st in msg.status:
            if st.hardware_id != "lss_plant":
                continue
            with self.lock:
                self.plant = {kv.key: kv.value for kv in st.values}
                self.plant_message = st.message
                with contextlib.suppress(KeyError, ValueError):
                    self.t = float(self.plant["t"])
                lost = self.plant.get("lost_controllers", "-")
                if lost and lost != "-":
                    self.ever_lost.update(int(x) for x in lost.split(",") if x.strip().isdigit())
                m = self._LOST.search(st.message)
                if m:
                    i = int(m.group(1))
                    self.lost_events[i] = self.lost_events.get(i, 0) + 1
                    self.ever_lost.add(i)

    def _run(self, domain: int) -> None:
        try:
            import rclpy
            from diagnostic_msgs.msg import DiagnosticArray
            from lss_msgs.msg import AssemblyState
            from rclpy.context import Context
            from rclpy.executors import SingleThreadedExecutor
            from rclpy.signals import SignalHandlerOptions

            ctx = Context()
            rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        except Exception:  # no ROS here: no live line, no diagnostics (the summary says so)
            return
        node = rclpy.create_node(MONITOR_NODE, namespace=ros_graph.NAMESPACE, context=ctx)
        node.create_subscription(
            AssemblyState,
            ros_graph.ASSEMBLY_STATE_TOPIC,
            lambda m: setattr(self, "stage", m.stage),
            ros_graph.qos_profiles()["assembly_state"],
        )
        node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        last = 0.0
        try:
            while not self.stop.is_set():
                ex.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if self.show and now - last > 0.2:
                    last = now
                    t = self.t or 0.0
                    rtf = t / max(now - self.t0, 1e-9)
                    with contextlib.suppress(OSError, ValueError):
                        self.stream.write(
                            f"\rstage {self.stage}/{self.n_total}  t = {t:8.2f} s  real-time factor {rtf:6.1f}  "
                        )
                        self.stream.flush()
        finally:
            node.destroy_node()
            ctx.try_shutdown()

    def close(self, linger: float = 0.0) -> None:
        """Stop following (after ``linger`` s for the last diagnostics)."""
        if self.thread is not None:
            if linger > 0:
                time.sleep(linger)
            self.stop.set()
            self.thread.join(2)
            if self.show:
                with contextlib.suppress(OSError, ValueError):
                    self.stream.write("\n")

    def counters(self) -> dict:
        """The plant's counters (ints) from its last diagnostics; {} if none came."""
        from lss_core.lockstep.plant_gate import COUNTERS

        with self.lock:
            out = {}
            for key in COUNTERS:
                with contextlib.suppress(KeyError, ValueError):
                    out[key] = int(self.plant[key])
            for key in ("step", "substructures"):
                with contextlib.suppress(KeyError, ValueError):
                    out[key] = int(self.plant[key])
            return out

    def per_substructure(self) -> dict:
        """{substructure: {counter: count}} from the plant's ``<counter>_<i>`` diagnostics values."""
        from lss_core.lockstep.plant_gate import COUNTERS

        out: dict[int, dict[str, int]] = {}
        with self.lock:
            for key, value in self.plant.items():
                name, _, index = key.rpartition("_")
                if name in COUNTERS and index.isdigit() and value.isdigit():
                    out.setdefault(int(index), {})[name] = int(value)
        return dict(sorted(out.items()))


def counters_of(values: dict) -> dict:
    """The plant's counters (ints) from its /diagnostics values (str -> str)."""
    from lss_core.lockstep.plant_gate import COUNTERS

    out = {}
    for key in (*COUNTERS, "step", "substructures"):
        with contextlib.suppress(KeyError, ValueError):
            out[key] = int(values[key])
    return out
