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
    """Follows the run from /lss/assembly_state, /diagnostics and /rosout (its own rclpy context).

    Keeps the plant's last diagnostics (its counters and lost controllers),
    every controller that was ever lost and how often each was lost, what
    changed the run while it went (:attr:`switches`: a controller's log of a
    law it installed; :attr:`pauses`: the plant's status) and the plant's
    last word (:attr:`plant_end`: "end of run at step k", "stopped by request
    at step k", ...). Shows a live line on a terminal (:meth:`status_line`).
    The simulated time comes from the plant's status (every
    ``status_period``, 1 s of wall time), not from /clock: a reader of /clock
    gets every step, and its CPU would come off a graph that is bound by CPU.

    ``t_end``: the run's simulated end, s (the live line's "t / t_end" and
    time left).
    """

    _LOST = re.compile(r"no command from controller (\d+) for step (\d+)")
    #: The plant's status messages that end its run (sim_node.plant_node._finish: "<why> at step k").
    _END = re.compile(r"^(end of run|stopped by request|aborted: .*) at step (\d+)$")
    #: What a controller logs when it installs a law (controller_nodes.controller_node._on_switch).
    _SWITCH = re.compile(r"^controller (\d+): (\S+) from step (\d+)$")
    _CONTROLLER_LOGGER = re.compile(r"(?:^|\.)controller_(\d+)$")
    _PAUSED = re.compile(r"^paused(?: at step (\d+))?$")
    _RESUMED = re.compile(r"^resumed at step (\d+)$")

    def __init__(self, domain: int, n_total: int, stream=sys.stderr, start: bool = True, t_end: float | None = None):
        self.stream = stream
        try:
            self.show = stream.isatty()
        except (AttributeError, ValueError):
            self.show = False
        self.n_total = n_total
        self.t_end = t_end
        self.t = None
        self.stage = 0
        self.plant = {}  # the plant's last diagnostics values (str -> str)
        self.plant_message = ""
        self.lost_events = {}  # substructure -> times it was lost (timeouts that started a loss)
        self.ever_lost = set()
        #: Laws installed live, as the controllers logged them: {"substructure", "law", "step"} (the
        #: plan's scripted swaps among them; the report tells them apart with the manager's summary).
        self.switches: list[dict] = []
        #: Pauses of the plant: {"step", "resumed_at_step" (None: not resumed), "wall_s"}.
        self.pauses: list[dict] = []
        #: The run channels the plant saw a writer on that is not the run's (its ``foreign_writers``), ever.
        self.foreign_writers: set[str] = set()
        #: The plant's status message that ended its run, None before.
        self.plant_end: str | None = None
        self._plant_state = None  # "running", "paused" or None (not started / over)
        self._paused_at = None  # monotonic wall s of the pause going on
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
                foreign = self.plant.get("foreign_writers", "-")
                if foreign and foreign != "-":
                    self.foreign_writers.update(x.strip() for x in foreign.split(",") if x.strip())
                lost = self.plant.get("lost_controllers", "-")
                if lost and lost != "-":
                    self.ever_lost.update(int(x) for x in lost.split(",") if x.strip().isdigit())
                m = self._LOST.search(st.message)
                if m:
                    i = int(m.group(1))
                    self.lost_events[i] = self.lost_events.get(i, 0) + 1
                    self.ever_lost.add(i)
                self._note_plant_state(st.message.strip())

    def _step(self) -> int | None:
        try:
            return int(self.plant["step"])
        except (KeyError, ValueError):
            return None

    def _note_plant_state(self, message: str) -> None:
        """Pauses and the end from the plant's status messages (called with the lock held).

        The plant says "running" every second while it steps and "waiting" while it does not:
        "waiting" after "running" is a pause (as "paused [at step k]" is, which says it at once).
        """
        now = time.monotonic()
        paused = self._PAUSED.match(message)
        if self._END.match(message):
            self.plant_end = message
            self._resume(None, now)
            self._plant_state = None
        elif paused or (message == "waiting" and self._plant_state == "running"):
            if self._plant_state != "paused":
                step = int(paused.group(1)) if paused and paused.group(1) else self._step()
                self.pauses.append({"step": step, "resumed_at_step": None, "wall_s": None})
                self._paused_at = now
            self._plant_state = "paused"
        elif message == "running" or self._RESUMED.match(message):
            resumed = self._RESUMED.match(message)
            if self._plant_state == "paused":
                # A paused plant goes on from the step it paused at (its 1 s status is later than that).
                self._resume(int(resumed.group(1)) if resumed else self.pauses[-1]["step"], now)
            self._plant_state = "running"

    def _resume(self, step, now: float) -> None:
        if self._plant_state == "paused" and self.pauses:
            pause = self.pauses[-1]
            pause["resumed_at_step"] = step
            pause["wall_s"] = round(now - self._paused_at, 3) if self._paused_at is not None else None
        self._paused_at = None

    def on_rosout(self, msg) -> None:
        """A /rosout record (rcl_interfaces/Log): a controller's log of a law it installed is a switch."""
        who = self._CONTROLLER_LOGGER.search(str(msg.name))
        m = self._SWITCH.match(str(msg.msg).strip())
        if who is None or m is None or int(m.group(1)) != int(who.group(1)):
            return
        switch = {"substructure": int(m.group(1)), "law": m.group(2), "step": int(m.group(3))}
        with self.lock:
            if switch not in self.switches:
                self.switches.append(switch)

    def status_line(self, now: float | None = None) -> str:
        """The live line: stage, t / t_end, the real-time factor and, once the run moves, the wall time left."""
        now = time.monotonic() if now is None else now
        t = self.t or 0.0
        wall = max(now - self.t0, 1e-9)
        rtf = t / wall
        end = f" / {self.t_end:g}" if self.t_end else ""
        line = f"stage {self.stage}/{self.n_total}  t = {t:8.2f}{end} s  real-time factor {rtf:6.1f}"
        if self.t_end and t > 0:
            left = max(self.t_end - t, 0.0)
            line += f"  {left:g} s to go, about {_clock(left / rtf)} left"
        return line + "  "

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
        with contextlib.suppress(Exception):  # a live switch is seen in the controller's log (rcl's /rosout)
            from rcl_interfaces.msg import Log
            from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

            # rcl's /rosout writers are transient-local (depth 1000, lifespan 10 s): reading it so, a switch
            # logged before this reader matched a newly started controller's writer still arrives.
            rosout = QoSProfile(
                depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
            )
            node.create_subscription(Log, "/rosout", self.on_rosout, rosout)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        last = 0.0
        try:
            while not self.stop.is_set():
                ex.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if self.show and now - last > 0.2:
                    last = now
                    with contextlib.suppress(OSError, ValueError):
                        self.stream.write("\r" + self.status_line(now))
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


def _clock(seconds: float) -> str:
    """Wall seconds as ``S s`` under a minute, else ``M:SS`` or ``H:MM:SS``."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


def counters_of(values: dict) -> dict:
    """The plant's counters (ints) from its /diagnostics values (str -> str)."""
    from lss_core.lockstep.plant_gate import COUNTERS

    out = {}
    for key in (*COUNTERS, "step", "substructures"):
        with contextlib.suppress(KeyError, ValueError):
            out[key] = int(values[key])
    return out
