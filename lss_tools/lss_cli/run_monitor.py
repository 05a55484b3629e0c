"""``lss run``'s view of the live graph: the plant's counters and lost controllers, and the live line.

:class:`GraphMonitor` follows /lss/assembly_state, /diagnostics and /rosout through a process of its
own (``python -m lss_cli.run_monitor DOMAIN``, :func:`monitor_main`), which sends what it reads as
one JSON object a line on its stdout; a thread of lss run reads them. lss run itself never calls
into rclpy: a monitor whose DDS teardown blocks (seen: ``destroy_node`` blocked in Fast DDS holding
the GIL, so lss run ignored SIGTERM and never printed its summary) is killed, and lss run ends with
its summary. The same process first looks at the domain for another run (``--check-domain``:
:mod:`lss_ros.run_domain`), so lss run starts one DDS participant, not two.

On long start-ups the monitor process counts the controller nodes on the graph every
:data:`CONTROLLERS_UP_PERIOD` s (one graph query, not a message per controller) until the plant
steps, and lss run shows ``start-up: 412 of 1000 controllers up, 8.2 s``.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
import time
from types import SimpleNamespace

from lss_core.lockstep.host_ranges import parse_substructures
from lss_ros import ros_graph

#: The node lss run watches the run with (its live line and the summary's counters).
MONITOR_NODE = "lss_run_monitor"
#: Wall s between two counts of the controller nodes on the graph during start-up (monitor process).
CONTROLLERS_UP_PERIOD = 2.0
#: Wall s between two start-up lines when lss run's output is not a terminal (and the first one).
STARTUP_LINE_PERIOD = 5.0
#: Wall s lss run waits for the monitor process to end when asked, before SIGKILL.
END_WAIT = 0.3
#: Wall s lss run waits for the monitor process's look at the domain (rclpy import, init, 1 s look).
DOMAIN_CHECK_WAIT = 20.0
#: The controller nodes' names (lss_ros.ros_graph: /lss/controller_<i>).
_CONTROLLER_NODE = re.compile(r"^controller_\d+$")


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

    #: The plant's word for controllers newly lost at a step ("controller 3", "controllers 501-1000").
    _LOST = re.compile(r"no command from controllers? ([0-9][0-9,-]*) for step (\d+)")
    #: The plant's status messages that end its run (sim_node.plant_node._finish: "<why> at step k").
    _END = re.compile(r"^(end of run|stopped by request|aborted: .*) at step (\d+)$")
    #: What a controller logs when it installs a law (controller_nodes.controller_node._on_switch).
    _SWITCH = re.compile(r"^controller (\d+): (\S+) from step (\d+)$")
    _CONTROLLER_LOGGER = re.compile(r"(?:^|\.)controller_(\d+)$")
    _PAUSED = re.compile(r"^paused(?: at step (\d+))?$")
    _RESUMED = re.compile(r"^resumed at step (\d+)$")

    def __init__(
        self,
        domain: int,
        n_total: int,
        stream=sys.stderr,
        start: bool = True,
        t_end: float | None = None,
        controllers: int = 0,
        check_domain: bool = False,
    ):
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
        #: Statuses on /diagnostics that claimed to be the plant's and did not verify (forged, replayed, of
        #: another run), dropped by the monitor process (lss_ros.message_auth.DiagnosticsReader).
        self.forged_diagnostics = 0
        #: Controllers the run starts (0: controllers off; no start-up progress then).
        self.controllers = controllers
        #: Controller nodes the monitor process last saw on the graph before the plant stepped (None: not counted).
        self.controllers_up: int | None = None
        #: The start-up progress in words ("412 of 1000 controllers up after 8.2 s"), None before a count.
        self.startup_progress: str | None = None
        #: The run nodes (lss_ros.run_domain.RUN_NODES) seen on the domain before the monitor started.
        self.domain_runs: list[str] = []
        self.domain_checked = threading.Event()
        self._last_startup_line = 0.0
        self.lock = threading.Lock()
        self.t0 = time.monotonic()
        self.stop = threading.Event()
        self.thread = None
        self.proc = None
        self._closed = False
        self._asked_at = 0.0
        if start:
            self._start_process(domain, check_domain)
        else:
            self.domain_checked.set()

    def on_diagnostics(self, msg) -> None:
        """A diagnostic_msgs/DiagnosticArray: the plant's status in it (hardware_id lss_plant)."""
        for st in msg.status:
            if st.hardware_id == "lss_plant":
                self.on_plant_status(st.message, {kv.key: kv.value for kv in st.values})

    def on_plant_status(self, message: str, values: dict) -> None:
        """The plant's status: its message and its values (str -> str)."""
        with self.lock:
            self.plant = dict(values)
            self.plant_message = message
            with contextlib.suppress(KeyError, ValueError):
                self.t = float(self.plant["t"])
            with contextlib.suppress(KeyError, ValueError):  # the stage: the substructures the plant holds
                self.stage = int(self.plant["substructures"])
            foreign = self.plant.get("foreign_writers", "-")
            if foreign and foreign != "-":
                self.foreign_writers.update(x.strip() for x in foreign.split(",") if x.strip())
            lost = self.plant.get("lost_controllers", "-")
            if lost and lost != "-":
                self.ever_lost.update(int(x) for x in lost.split(",") if x.strip().isdigit())
            m = self._LOST.search(message)
            if m:
                for i in parse_substructures(m.group(1)):
                    self.lost_events[i] = self.lost_events.get(i, 0) + 1
                    self.ever_lost.add(i)
            self._note_plant_state(message.strip())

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

    # -- the monitor process ---------------------------------------------------------------
    def _start_process(self, domain: int, check_domain: bool) -> None:
        """Start the monitor process (:func:`monitor_main`) and the thread that reads what it sends."""
        import subprocess

        from lss_core.processes.parent import die_with_parent

        cmd = [sys.executable, "-m", "lss_cli.run_monitor", str(domain)]
        if check_domain:
            cmd.append("--check-domain")
        try:
            self.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                start_new_session=True,  # a Ctrl-C on the terminal reaches lss run only; close() ends it
                preexec_fn=die_with_parent(signal.SIGKILL),
            )
        except OSError:  # no monitor: no live line, no diagnostics (the summary says so)
            self.proc = None
            self.domain_checked.set()
            return
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        """Read the monitor process's records (one JSON object a line) and show the live line."""
        import json
        import select

        fd = self.proc.stdout.fileno()
        buf = b""
        last = 0.0
        try:
            while not self.stop.is_set():
                ready, _, _ = select.select([fd], [], [], 0.2)
                if ready:
                    data = os.read(fd, 65536)
                    if not data:
                        break  # the monitor process ended
                    buf += data
                    *lines, buf = buf.split(b"\n")
                    for line in lines:
                        with contextlib.suppress(ValueError, KeyError, TypeError):
                            self._record(json.loads(line))
                now = time.monotonic()
                if now - last > 0.2:
                    last = now
                    self._show(now)
        except OSError:
            pass
        finally:
            self.domain_checked.set()

    def _record(self, rec: dict) -> None:
        kind = rec["k"]
        if kind == "diag":
            self.on_plant_status(rec["m"], rec["v"])
        elif kind == "log":
            self.on_rosout(SimpleNamespace(name=rec["name"], msg=rec["msg"]))
        elif kind == "up":
            self.on_controllers_up(int(rec["up"]))
        elif kind == "domain":
            self.domain_runs = list(rec["nodes"])
            self.domain_checked.set()
        elif kind == "forged":
            self.forged_diagnostics = int(rec["n"])
        elif kind == "noros":
            self.domain_checked.set()

    def on_controllers_up(self, up: int, now: float | None = None) -> None:
        """The monitor process counted ``up`` controller nodes on the graph (one graph query)."""
        with self.lock:
            if self.stepping:
                return
            now = time.monotonic() if now is None else now
            self.controllers_up = up
            self.startup_progress = f"{up} of {self.controllers} controllers up after {now - self.t0:.1f} s"

    @property
    def stepping(self) -> bool:
        """Whether the plant has been seen stepping (its status: step >= 1)."""
        step = self._step()
        return step is not None and step >= 1

    def startup_line(self, now: float | None = None) -> str | None:
        """The start-up progress (``start-up: 412 of 1000 controllers up, 8.2 s``) before the plant steps."""
        if self.stepping or not self.controllers or self.controllers_up is None:
            return None
        now = time.monotonic() if now is None else now
        return f"start-up: {self.controllers_up} of {self.controllers} controllers up, {now - self.t0:.1f} s"

    def _show(self, now: float) -> None:
        """The live line on a terminal; elsewhere a start-up line every :data:`STARTUP_LINE_PERIOD` s of a long start."""
        with contextlib.suppress(OSError, ValueError):
            if self.show:
                start = self.startup_line(now)
                self.stream.write("\r" + (start + "  " if start else self.status_line(now)))
                self.stream.flush()
            elif now - self._last_startup_line >= STARTUP_LINE_PERIOD and now - self.t0 >= STARTUP_LINE_PERIOD:
                start = self.startup_line(now)
                if start:
                    self._last_startup_line = now
                    self.stream.write(f"lss run: {start}\n")
                    self.stream.flush()

    def follow(self, key_file: str | None, run_id: str | None) -> None:
        """Let the monitor process follow the run: its key file and id (what it checks the run's messages with).

        The process waits for this after its look at the domain: the key and the id exist only then.
        """
        import json

        if self.proc is None or self.proc.stdin is None:
            return
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdin.write((json.dumps({"key_file": key_file, "run_id": run_id}) + "\n").encode())
            self.proc.stdin.flush()

    def wait_for_domain_check(self, timeout: float = DOMAIN_CHECK_WAIT) -> list[str]:
        """The run nodes the monitor process saw on the domain before its own node started ([] none, or unknown)."""
        self.domain_checked.wait(timeout)
        return list(self.domain_runs)

    def close(self, linger: float = 0.0) -> None:
        """Stop following (after ``linger`` s for the last diagnostics) and tell the monitor process to end.

        What it read is here already, so lss run does not wait for its end here: it is asked (SIGTERM)
        and :meth:`reap` (after the summary) gives it what is left of :data:`END_WAIT` s, then kills it.
        Its rclpy teardown can block in Fast DDS (seen: ``destroy_node`` holding the GIL for good), and
        lss run must end with its summary whatever the monitor does; a monitor killed so leaves its
        shared-memory files, which the next run removes.
        """
        if self.proc is None or self._closed:
            return
        self._closed = True
        if linger > 0:
            time.sleep(linger)
        self.stop.set()
        self._asked_at = time.monotonic()
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                self.proc.terminate()
        if self.thread is not None:
            self.thread.join(0.3)
        if self.show:
            with contextlib.suppress(OSError, ValueError):
                self.stream.write("\n")

    def reap(self) -> None:
        """End the monitor process: :meth:`close`, then wait until :data:`END_WAIT` s after it was asked, then SIGKILL."""
        import subprocess

        self.close()
        if self.proc is None:
            return
        try:
            self.proc.wait(max(0.0, self._asked_at + END_WAIT - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                self.proc.kill()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(1.0)
        for pipe in (self.proc.stdin, self.proc.stdout):
            with contextlib.suppress(OSError, ValueError, AttributeError):
                pipe.close()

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


# -- the monitor process (python -m lss_cli.run_monitor DOMAIN [--check-domain]) ---------------------


def _send(rec: dict) -> None:
    import json

    sys.stdout.write(json.dumps(rec, separators=(",", ":")) + "\n")
    sys.stdout.flush()


def _wait_for_follow(ending: threading.Event) -> dict | None:
    """The line lss run sends on stdin once the run's key and id exist (:meth:`GraphMonitor.follow`), or None."""
    import json
    import select

    buf = b""
    while not ending.is_set():
        ready, _, _ = select.select([sys.stdin.fileno()], [], [], 0.1)
        if not ready:
            continue
        data = os.read(sys.stdin.fileno(), 4096)
        if not data:
            return None  # lss run is gone, or closed the pipe
        buf += data
        if b"\n" in buf:
            try:
                return json.loads(buf.split(b"\n", 1)[0])
            except ValueError:
                return {}
    return None


def monitor_main(argv=None) -> int:
    """The monitor process: follow the run on ROS domain ``argv[0]``, one JSON record a line on stdout.

    Records: ``{"k": "domain", "nodes": [...]}`` (with ``--check-domain``, first: the run nodes already
    on the domain), ``{"k": "diag", "m": message, "v": {key: value}}`` (the plant's authentic status),
    ``{"k": "forged", "n": total}`` (statuses claiming to be the plant's that did not verify, so far),
    ``{"k": "log", "name": logger, "msg": text}`` (a controller's log of
    a law it installed) and ``{"k": "up", "up": n}`` (controller nodes on the graph, every
    :data:`CONTROLLERS_UP_PERIOD` s until the plant steps); ``{"k": "noros"}`` without ROS. After its look
    at the domain it waits for one JSON line on stdin, ``{"key_file": ..., "run_id": ...}``
    (:meth:`GraphMonitor.follow`), before its node starts. Ends on
    SIGTERM or SIGINT, or when lss run is gone (stdout closed, or PR_SET_PDEATHSIG). It does not read
    ``/lss/assembly_state``: the stage is the plant's ``substructures`` (its status, with the time), and a
    flood of forged states cost this process 0.58 of the 2 cores that the run's own processes share.
    """
    argv = sys.argv[1:] if argv is None else argv
    domain = int(argv[0])
    ending = threading.Event()
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, lambda *_: ending.set())
    try:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
    except Exception:  # no ROS here: no live line, no diagnostics (the summary says so)
        _send({"k": "noros"})
        return 0
    if "--check-domain" in argv:
        from lss_ros.run_domain import run_nodes_on_domain

        _send({"k": "domain", "nodes": run_nodes_on_domain(domain)})
    follow = _wait_for_follow(ending)
    if follow is None:  # lss run ended (or was refused) before the run started
        return 0
    from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV
    from lss_ros import message_auth

    for name, value in ((KEY_FILE_ENV, follow.get("key_file")), (RUN_ID_ENV, follow.get("run_id"))):
        if value:
            os.environ[name] = str(value)
    signer = message_auth.node_signer()

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(MONITOR_NODE, namespace=ros_graph.NAMESPACE, context=ctx)

    # The plant signs each status (message_auth.signed_diagnostics): what does not verify is dropped and counted.
    diagnostics = message_auth.DiagnosticsReader(signer)

    def on_diagnostics(msg) -> None:
        refused = diagnostics.refused
        claimed = SimpleNamespace(header=msg.header, status=[st for st in msg.status if st.hardware_id == "lss_plant"])
        for st in diagnostics.statuses(claimed):
            _send({"k": "diag", "m": st.message, "v": {kv.key: kv.value for kv in st.values}})
            with contextlib.suppress(StopIteration, ValueError):
                plant["step"] = int(next(kv.value for kv in st.values if kv.key == "step"))
        if diagnostics.refused != refused:
            _send({"k": "forged", "n": diagnostics.refused})

    def on_rosout(msg) -> None:
        # Only what GraphMonitor.on_rosout can use: a controller's log of a law it installed.
        if GraphMonitor._CONTROLLER_LOGGER.search(str(msg.name)) and GraphMonitor._SWITCH.match(str(msg.msg).strip()):
            _send({"k": "log", "name": str(msg.name), "msg": str(msg.msg)})

    plant = {"step": None}
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 50)
    with contextlib.suppress(Exception):  # a live switch is seen in the controller's log (rcl's /rosout)
        from rcl_interfaces.msg import Log
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        # rcl's /rosout writers are transient-local (depth 1000, lifespan 10 s): reading it so, a switch
        # logged before this reader matched a newly started controller's writer still arrives.
        rosout = QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        node.create_subscription(Log, "/rosout", on_rosout, rosout)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    counted = 0.0
    try:
        while not ending.is_set():
            ex.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if (plant["step"] is None or plant["step"] < 1) and now - counted >= CONTROLLERS_UP_PERIOD:
                counted = now
                names = node.get_node_names_and_namespaces()
                up = sum(1 for name, ns in names if ns == ros_graph.NAMESPACE and _CONTROLLER_NODE.match(name))
                _send({"k": "up", "up": up})
    except (BrokenPipeError, OSError):  # lss run is gone
        pass
    # An orderly end, which lss run bounds (GraphMonitor.close kills this process after END_WAIT s).
    with contextlib.suppress(Exception):
        node.destroy_node()
        ctx.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(monitor_main())
