"""The assembly manager: follows an assembly plan and grows the structure.

It appends the plan's first substructures through the plant's
``append_substructure`` service, starts a controller for each (one process
per controller, or none when a container hosts them), publishes the latched
``/lss/assembly_state`` and starts the plant. Every step it reads the
measurements, lets :class:`AssemblySchedule` decide (the same decisions as
the offline loop), asks the plant to append the next substructure at the
step boundary when a stage ends, and acknowledges the step on
``/lss/assembly_manager/step_ack``; the plant does not advance before the
ack, and not past an append before the new controller answers. After the
last stage it ends the run and writes a summary.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from lss_msgs.msg import AssemblyState, ControllerHostAnnouncement, PlantStep, StepAck, SubstructureInfo
from lss_msgs.srv import AppendSubstructure, LoadController, ManagerControl, SwitchControlLaw
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from lss_core import defaults
from lss_core.auth import NO_MAC
from lss_core.control.registry import law_params_text
from lss_core.durable_files import write_json_atomically
from lss_core.lockstep.host_ranges import contiguous_ranges, format_ranges
from lss_core.lockstep.host_registry import HostRegistry
from lss_core.lockstep.run_state import (
    Ack,
    AppendType,
    EndRun,
    Log,
    PublishState,
    RunState,
    RunStateMachine,
    SendSwaps,
    StartControllers,
    StartPlant,
)
from lss_core.plan import load_plan
from lss_core.processes.parent import exit_with_parent_environment
from lss_core.processes.supervision import ChildProcess, RestartPolicy, StopPolicy, stop_children
from lss_ros import message_auth, ros_graph, wire
from lss_ros.node_parameters import ParameterSpec, declare_parameters
from lss_ros.node_runtime import FAILED_ACK_WAIT, run_node

DEPLOYMENTS = (*defaults.DEPLOYMENTS, "none")
#: Wall s a failed run gives its controller processes after SIGINT before SIGKILL.
FAILED_RUN_GRACE = FAILED_ACK_WAIT + 0.2
#: Wall s after which a load request that got no answer is sent again (a request sent just as the
#: host's service matched can be lost; a host answers a repeated load with the node it already has).
LOAD_RETRY = 0.5
#: Wall s a new topic's writer and the run's readers must have been on the graph before the first step
#: of a stage is acknowledged: the time a reader needs to match a writer it has just discovered.
READER_SETTLE = 0.1
#: Wall s without a word from the plant (a step or its /diagnostics status, sent every second even
#: while it waits) after which a running plant is taken for dead and the run ends.
PLANT_SILENCE = 2.0
#: Wall s between two runs of the manager's own loop (acks held, loads, swaps, the plant's silence).
TICK_PERIOD = 0.01

PARAMETERS = (
    ParameterSpec("plan", "c5", "assembly plan: a built-in name (c5, c10, assembly10, ...) or a plan YAML file"),
    ParameterSpec("database", "", "substructure database path ('' = $LSS_DATABASE or the default path)"),
    ParameterSpec(
        "deploy",
        "process",
        "controllers: one process each (process), loaded into the run's container (composed), loaded into "
        "`hosts` controller-host processes this node starts (hosts), loaded into controller hosts that "
        "announce themselves on /lss/controller_hosts (external: lss host, on any machine), or none",
        choices=DEPLOYMENTS,
    ),
    ParameterSpec(
        "host_wait",
        defaults.HOST_WAIT,
        "deploy external: wall s to wait for hosts that serve every substructure before the run fails",
        low=0.0,
    ),
    ParameterSpec("hosts", defaults.HOSTS, "controller-host processes of deploy hosts (contiguous ranges)", low=1),
    ParameterSpec("respawn", False, "restart a controller process that exits during the run"),
    ParameterSpec("summary", "", "write the run summary (JSON) to this file at the end ('' = none)"),
    ParameterSpec("controller_log_dir", "", "directory for the controller processes' output ('' = inherit)"),
    ParameterSpec(
        "wait_for_recorder",
        False,
        "start only when the recorder reads the assembly state, and step only when it reads every topic of step 0",
    ),
    ParameterSpec(
        "record_streams",
        False,
        "with wait_for_recorder: the recorder records the per-substructure measurement and control "
        "streams too, so each new substructure's streams must be read before its first step",
    ),
    ParameterSpec(
        "wait_for_readers",
        "",
        "comma-separated fully qualified node names (e.g. /observer) that must read the assembly state, "
        "then every topic of step 0 they subscribe to (and /diagnostics), before the run steps",
    ),
    ParameterSpec(
        "startup_timeout",
        defaults.MANAGER_STARTUP_TIMEOUT,
        "wall s to wait for the plant and the first controllers",
        low=0.1,
    ),
)


class AssemblyManagerNode(Node):
    """Carries out the actions of a :class:`RunStateMachine`: services, processes, topics."""

    def __init__(self, **kwargs) -> None:
        super().__init__(ros_graph.MANAGER_NODE, namespace=ros_graph.NAMESPACE, **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        from lss_core.database import open_database

        self.db = open_database(self.p["database"] or None, create=True, readonly=True)
        self.plan = load_plan(self.p["plan"], sequences=self.db.sequence)
        self.lengths = {s.type_name: self.db.load_model(s.type_name).length for s in self.plan.stages}
        self.run = RunStateMachine(self.plan)
        self.signer = message_auth.node_signer(self.get_logger())
        self.rejected_unauthenticated = 0
        self.qos = ros_graph.qos_profiles()
        self.state_pub = self.create_publisher(
            AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, self.qos["assembly_state"]
        )
        self.ack_pub = self.create_publisher(StepAck, ros_graph.STEP_ACK_TOPIC, self.qos["step_ack"])
        self.append_client = self.create_client(AppendSubstructure, ros_graph.APPEND_SERVICE)
        self.plant_client = self.create_client(ManagerControl, ros_graph.PLANT_CONTROL_SERVICE)
        self.create_service(ManagerControl, ros_graph.MANAGER_CONTROL_SERVICE, self._on_control)
        # Clients of every controller's switch service, created up front (never inside a callback).
        self.switch_clients = {
            i: self.create_client(SwitchControlLaw, ros_graph.switch_law_service(i))
            for i in range(1, len(self.plan.stages) + 1)
        }
        self.held_acks: list[Ack] = []  # acks waiting for the readers to read a stage's new topics
        self.stage_seen = 0  # substructures in the newest plant step
        self.readers_have = 0  # substructures whose topics the run's readers were seen reading
        self.held_since = time.monotonic()
        self.readers_seen_at: float | None = None  # since when the new topics' writers and readers are seen
        self.swap_queue: list[tuple] = []  # (swap, step) waiting for the controller's service
        self.swaps_in_flight = 0
        self.swap_results: list[dict] = []
        self.children: dict[int, ChildProcess] = {}
        self._setup_hosts()
        self.create_subscription(
            PlantStep, ros_graph.PLANT_STEP_TOPIC, self._on_step, self.qos["lockstep_reader"], raw=True
        )
        self.done = Future()  # completed when the run is over
        self.exit_code = 0
        self.t0_wall = time.monotonic()
        self.t0_epoch = time.time()
        self.step0_wall: float | None = None  # time.time() when the plant published step 0
        self.plant_heard = time.monotonic()
        self.plant_status: dict[str, str] = {}  # the plant's last /diagnostics values (its counters)
        self.create_subscription(
            DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, self._on_diagnostics, self.qos["diagnostics"]
        )
        self.last_tick = time.monotonic()
        self.timer = self.create_timer(TICK_PERIOD, self._tick)
        self.get_logger().info(
            f"plan {self.plan.name}: {len(self.plan.stages)} substructures, controllers "
            f"{'on (' + self.p['deploy'] + ')' if self.plan.controller.enabled else 'off'}"
        )

    @property
    def finished(self) -> bool:
        return self.run.state is RunState.FINISHED

    # -- carrying out the run's actions ---------------------------------------------
    def _do(self, actions) -> None:
        for action in actions:
            if isinstance(action, AppendType):
                req = message_auth.sign(self.signer, AppendSubstructure.Request(type_name=action.type_name))
                self.append_client.call_async(req).add_done_callback(self._append_answered)
            elif isinstance(action, PublishState):
                self.state_pub.publish(message_auth.sign(self.signer, self._state_msg(action.finished)))
            elif isinstance(action, StartControllers):
                for i in action.substructures:
                    self._start_controller(i)
            elif isinstance(action, SendSwaps):
                self.swap_queue.extend((sw, action.step) for sw in action.swaps)
                self._send_ready_swaps()
            elif isinstance(action, StartPlant):
                req = message_auth.sign(self.signer, ManagerControl.Request(command="start"))
                self.plant_client.call_async(req).add_done_callback(self._plant_started)
            elif isinstance(action, Ack):
                self._ack(action)
            elif isinstance(action, EndRun):
                self._end(action)
            elif isinstance(action, Log):
                getattr(self.get_logger(), action.level)(action.text)

    # -- acks, held until the run's readers read a stage's new topics ------------------------
    def _ack(self, action: Ack) -> None:
        """Acknowledge a step, or hold the ack while the readers the run waits for miss a new topic.

        A reader that matches a new substructure's topics late gets no older message of a volatile
        measurement topic, and the bag must hold every step. So the first step of a stage is
        acknowledged (and the plant steps on) only when the recorder and ``wait_for_readers`` read
        the new measurement and control topics, their writers are on the graph, and
        :data:`READER_SETTLE` has passed; a control topic that does not appear within
        ``startup_timeout`` (a controller that did not start) is given up on, with a warning.
        """
        self.held_acks.append(action)
        self._release_acks()

    def _release_acks(self) -> None:
        while self.held_acks:
            topics = self._new_topics()
            if topics:
                now = time.monotonic()
                seen = all(self.count_publishers(t) for t in topics) and self._recorder_reads(topics)
                if seen and self.readers_seen_at is None:
                    self.readers_seen_at = now
                settled = seen and now - self.readers_seen_at >= READER_SETTLE
                if not seen:
                    self.readers_seen_at = None
                if not settled:
                    if now - self.held_since < self.p["startup_timeout"]:
                        return
                    self.get_logger().warning(
                        f"the run's readers do not read {', '.join(topics)}: their first messages may be missing"
                    )
            if topics:
                self.get_logger().info(
                    f"step {self.held_acks[0].step}: the run's readers read {', '.join(topics)} "
                    f"(acknowledged after {time.monotonic() - self.held_since:.3f} s)"
                )
            self.readers_have = self.stage_seen
            self.readers_seen_at = None
            action = self.held_acks.pop(0)
            out = wire.Ack(action.stamp or 0, action.step, action.finish, NO_MAC)
            self.ack_pub.publish(wire.encode_ack(message_auth.signed(self.signer, out)))
            self.held_since = time.monotonic()

    def _new_topics(self) -> list[str]:
        """Measurement and control topics of the substructures attached since the readers were last checked."""
        if not (self._recorder_reads_streams() or self.p["wait_for_readers"]):
            return []
        topics = []
        for i in range(self.readers_have + 1, self.stage_seen + 1):
            topics.append(ros_graph.measurement_topic(i))
            if self.plan.controller.enabled and self.p["deploy"] != "none":
                topics.append(ros_graph.control_topic(i))
        return topics

    def _append_answered(self, future) -> None:
        res = future.result()
        self._do(self.run.append_done(res is not None and res.ok, res.message if res else "no response"))

    def _plant_started(self, future) -> None:
        res = future.result()
        self._do(self.run.plant_started(res is not None and res.ok, res.message if res else "no response"))

    # -- controllers -------------------------------------------------------------
    def _controller_command(self, i: int) -> list[str]:
        c = self.plan.controller
        args = [
            "--ros-args",
            "-r",
            f"__node:={ros_graph.controller_node_name(i)}",
            "-r",
            f"__ns:={ros_graph.NAMESPACE}",
            "-p",
            f"substructure:={i}",
            "-p",
            f"last_substructure:={len(self.plan.stages)}",
            "-p",
            f"law:='{c.law}'",
        ]  # quoted: YAML would read a law named off as false
        if c.params:
            args += ["-p", f"law_params:='{law_params_text(c.params)}'"]
        readers = self._control_readers(i)
        if readers:
            args += ["-p", f"wait_for_readers:='{readers}'"]
        return [sys.executable, "-m", "controller_nodes.controller_node", *args]

    def _control_readers(self, i: int) -> str:
        """The nodes controller i's first command waits for (its control topic is a volatile stream).

        The plant when it reads the topic (a controller in a process of its own; a host's batch
        carries the commands of the controllers it holds), the recorder when recording, and each
        node of ``wait_for_readers`` that already subscribes to the topic (a test's collector does
        from the start).
        """
        names = []
        if self.p["deploy"] == "process":
            names.append(ros_graph.node_fqn(ros_graph.PLANT_NODE))
        if self._recorder_reads_streams():
            names.append(ros_graph.node_fqn(ros_graph.RECORDER_NODE))
        topic = ros_graph.control_topic(i)
        readers = {ros_graph.endpoint_node(r) for r in self.get_subscriptions_info_by_topic(topic)}
        names += [n for n in ros_graph.parse_node_names(self.p["wait_for_readers"]) if n in readers]
        return ",".join(names)

    def _start_controller(self, i: int) -> None:
        if not self.plan.controller.enabled or self.p["deploy"] == "none":
            return
        if self.p["deploy"] != "process":
            if self.p["deploy"] == "external":
                self.requested.add(i)
            self.load_queue.append(i)  # sent by _send_ready_loads once the host's service is up
            self._send_ready_loads()
            return
        self.children[i] = self._spawn(self._controller_command(i), f"controller_{i}.log")
        self.get_logger().info(f"started controller {i} (pid {self.children[i].pid})")

    def _spawn(self, command: list[str], log_name: str) -> ChildProcess:
        """A child process that exits with this node (even after a SIGKILL of it), DDS on loopback by default."""
        child = ChildProcess(command, restart=RestartPolicy(respawn=bool(self.p["respawn"])))
        self._start_child(child, log_name)
        return child

    def _start_child(self, child: ChildProcess, log_name: str) -> None:
        out = None
        if self.p["controller_log_dir"]:
            Path(self.p["controller_log_dir"]).mkdir(parents=True, exist_ok=True)
            out = open(Path(self.p["controller_log_dir"]) / log_name, "ab")
        env = {
            **os.environ,
            "ROS_AUTOMATIC_DISCOVERY_RANGE": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
            **exit_with_parent_environment(),
        }
        try:
            child.start(env=env, stdout=out, stderr=subprocess.STDOUT if out else None)
        finally:
            if out is not None:
                out.close()  # the child has its own copy

    # -- controller hosts (deploy hosts and composed) ----------------------------------------
    def _setup_hosts(self) -> None:
        """Load clients of every host, created up front; ``hosts``: start the host processes."""
        deploy = self.p["deploy"]
        self.host_of: dict[int, int] = {}  # substructure -> host number (1-based; 0: the composed container)
        self.host_names: dict[int, str] = {}
        self.host_ranges: dict[int, str] = {}
        self.host_procs: dict[int, ChildProcess] = {}
        self.load_clients: dict[int, object] = {}
        self.load_queue: list[int] = []  # substructures whose controller is to be loaded
        self.loads_in_flight: dict[int, float] = {}  # substructure -> wall time the request was sent
        self.loaded: dict[int, int] = {}  # substructure -> unique id in its host
        n = len(self.plan.stages)
        if deploy == "composed":
            self.host_names[0] = ros_graph.CONTROLLER_CONTAINER_NODE
            self.host_of = dict.fromkeys(range(1, n + 1), 0)
        elif deploy == "hosts":
            k = min(int(self.p["hosts"]), n)
            for h, (lo, hi) in enumerate(contiguous_ranges(n, k), start=1):
                self.host_names[h] = ros_graph.controller_host_node_name(h)
                self.host_ranges[h] = format_ranges(range(lo, hi + 1))
                self.host_of.update(dict.fromkeys(range(lo, hi + 1), h))
        elif deploy == "external":
            self.registry = HostRegistry(n)
            self.announcements: list = []  # authentic announcements not yet acted on (by _tick)
            self.requested: set[int] = set()  # substructures whose controller was asked for
            self.create_subscription(
                ControllerHostAnnouncement,
                ros_graph.CONTROLLER_HOSTS_TOPIC,
                self._on_announcement,
                self.qos["controller_hosts"],
            )
        for h, name in self.host_names.items():
            self.load_clients[h] = self.create_client(LoadController, ros_graph.load_controller_service(name))
        self.hosts_to_start = sorted(self.host_ranges) if self.plan.controller.enabled else []
        self._start_next_host()

    # -- external hosts (lss host, on this machine or another) ------------------------------
    def _on_announcement(self, msg) -> None:
        if not message_auth.authentic(self.signer, msg):
            self.rejected_unauthenticated += 1
            self.get_logger().warning(f"refused an unauthenticated controller-host announcement from {msg.node!r}")
            return
        self.announcements.append(msg)

    def _take_announcements(self) -> None:
        """Clients for newly announced hosts (made here, in the timer, not in a subscription callback)."""
        while self.announcements:
            msg = self.announcements.pop(0)
            event = self.registry.announce(msg.node, msg.served, msg.incarnation)
            if event.repeated:
                continue
            h = next((k for k, name in self.host_names.items() if name == msg.node), None)
            if h is None:
                h = len(self.host_names) + 1
                self.host_names[h] = msg.node  # a fully qualified name: load_controller_service keeps it
                self.load_clients[h] = self.create_client(LoadController, f"{msg.node}/load_controller")
            for i in event.assigned:
                self.host_of[i] = h
            self.host_ranges[h] = format_ranges(self.registry.hosts()[msg.node]) or "-"
            verb = "restarted, serves" if event.restarted else "serves"
            self.get_logger().info(f"controller host {msg.node} {verb} {self.host_ranges[h]}")
            for i, owner in event.taken:
                self.get_logger().warning(f"{msg.node} also announces substructure {i}, which {owner} serves")
            if event.restarted:
                again = [i for i in event.assigned if i in self.requested]
                for i in again:
                    self.loaded.pop(i, None)
                    self.loads_in_flight.pop(i, None)
                    if i not in self.load_queue:
                        self.load_queue.append(i)
                if again:
                    self.get_logger().warning(f"loading controllers {format_ranges(again)} into {msg.node} again")

    def _hosts_serve_every_substructure(self) -> bool:
        """deploy external: whether every substructure has a host; False while waiting, ends the run after host_wait."""
        if self.p["deploy"] != "external" or not self.plan.controller.enabled:
            return True
        unserved = self.registry.unserved()
        if not unserved:
            return True
        waited = time.monotonic() - self.t0_wall
        if waited > self.p["host_wait"]:
            seen = ", ".join(f"{h} serves {format_ranges(s) or 'nothing'}" for h, s in self.registry.hosts().items())
            self._do(
                self.run.startup_failed(
                    f"no controller host serves substructure {format_ranges(unserved)} after {waited:.1f} s "
                    f"(host_wait {self.p['host_wait']:g} s; hosts seen: {seen or 'none'})"
                )
            )
        return False

    def _start_next_host(self) -> None:
        """Start the hosts one after the other, each once the previous one serves: processes that start at
        the same instant were seen to miss one another's discovery for seconds (a test's reader then got no
        message from some writers of a short run)."""
        if self.hosts_to_start and all(self.load_clients[h].service_is_ready() for h in self.host_procs):
            self._start_host(self.hosts_to_start.pop(0))

    def _start_host(self, h: int) -> None:
        command = [
            sys.executable,
            "-m",
            "controller_nodes.host",
            "--ros-args",
            "-r",
            f"__node:={self.host_names[h]}",
            "-r",
            f"__ns:={ros_graph.NAMESPACE}",
            "-p",
            f"substructures:='{self.host_ranges[h]}'",
        ]
        self.host_procs[h] = self._spawn(command, f"{self.host_names[h]}.log")
        self.get_logger().info(
            f"started controller host {h} for substructures {self.host_ranges[h]} (pid {self.host_procs[h].pid})"
        )

    def _load_request(self, i: int):
        c = self.plan.controller
        params = [
            Parameter("substructure", value=i),
            Parameter("last_substructure", value=len(self.plan.stages)),
            Parameter("law", value=c.law),
        ]
        if c.params:
            params.append(Parameter("law_params", value=law_params_text(c.params)))
        readers = self._control_readers(i)
        if readers:
            params.append(Parameter("wait_for_readers", value=readers))
        req = LoadController.Request(node_name=ros_graph.controller_node_name(i), node_namespace=ros_graph.NAMESPACE)
        req.parameters = [p.to_parameter_msg() for p in params]
        return message_auth.sign(self.signer, req)

    def _send_ready_loads(self) -> None:
        now = time.monotonic()
        for i, sent in list(self.loads_in_flight.items()):
            if now - sent > LOAD_RETRY and i not in self.load_queue:
                self.get_logger().warning(f"no answer to the load of controller {i} after {LOAD_RETRY} s: sent again")
                del self.loads_in_flight[i]
                self.load_queue.append(i)
        for i in list(self.load_queue):
            if i not in self.host_of:
                continue  # deploy external: no host announced it yet
            client = self.load_clients[self.host_of[i]]
            if not client.service_is_ready():
                continue  # a host still starting: the next tick tries again
            self.load_queue.remove(i)
            self.loads_in_flight[i] = now
            client.call_async(self._load_request(i)).add_done_callback(lambda fut, i=i: self._loaded(i, fut))

    def _loaded(self, i: int, future) -> None:
        if i in self.loaded:
            return  # the answer to a repeated request
        self.loads_in_flight.pop(i, None)
        res = future.result()
        if res is not None and res.success:
            self.loaded[i] = int(res.unique_id)
            self.get_logger().info(f"controller {i} loaded into {self.host_names[self.host_of[i]]}")
        else:
            why = res.error_message if res is not None else "no response"
            self.get_logger().error(f"controller {i} could not be loaded: {why}")

    def _check_children(self) -> None:
        for i, child in list(self.children.items()):
            code = child.poll()
            if code is None:
                continue
            self.get_logger().warning(f"controller {i} exited with code {code}")
            if not self.finished and child.schedule_restart(time.monotonic()):
                child.respawn_at = None  # at once: the plant is waiting for its command
                self._start_child(child, f"controller_{i}.log")
                self.get_logger().info(f"started controller {i} (pid {child.pid})")
            else:
                del self.children[i]
        for h, child in list(self.host_procs.items()):
            code = child.poll()
            if code is None:
                continue
            lost = sorted(i for i in self.loaded if self.host_of[i] == h)
            self.get_logger().warning(
                f"controller host {h} exited with code {code}: controllers {format_ranges(lost) or 'none'} lost"
            )
            del self.host_procs[h]
            for i in lost:
                del self.loaded[i]
            if self.p["respawn"] and not self.finished:
                self._start_host(h)
                self.load_queue.extend(i for i in lost if i not in self.load_queue)

    def on_shutdown(self) -> None:
        # A failed run (the plant gone) does not wait for its controllers: each would wait ACK_WAIT
        # for the dead plant to acknowledge its last command, and they have nothing left to save.
        failed = self.done.done() and int(self.done.result() or 0) != 0
        self.stop_children(grace=FAILED_RUN_GRACE if failed else 5.0)

    def stop_children(self, grace: float = 5.0) -> None:
        """SIGINT to every controller process; SIGKILL after ``grace`` wall s (more than a node's ACK_WAIT)."""
        children = [*self.children.values(), *self.host_procs.values()]
        for child in children:
            child.stop_policy = StopPolicy(sigterm_timeout=None, sigkill_timeout=grace)
        stop_children(children)
        self.children.clear()
        self.host_procs.clear()

    # -- structure ------------------------------------------------------------------
    def _state_msg(self, finished: bool = False) -> AssemblyState:
        msg = AssemblyState()
        types, attached_at = self.run.types, self.run.attached_at
        n = len(types)
        t = attached_at[-1] if attached_at else 0.0
        ns = round(t * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        msg.stage, msg.plan, msg.finished, msg.stage_started_at = n, self.plan.name, finished, t
        x = 0.0
        for i, name in enumerate(types, start=1):
            info = SubstructureInfo(index=i, type_name=name, x_offset=x, attached_at=attached_at[i - 1])
            info.neighbours = [j for j in (i - 1, i + 1) if 1 <= j <= n]
            msg.substructures.append(info)
            x += self.lengths[name]
        return msg

    # -- the run ------------------------------------------------------------------------
    def _tick(self) -> None:
        now = time.monotonic()
        stalled = now - self.last_tick - TICK_PERIOD
        if stalled > 0.2:
            # This node itself did not run (seen: 2 s in a call to a host that had just been SIGKILLed):
            # the plant's messages of that time are still queued, so it is not the plant's silence.
            self.plant_heard += stalled
        self.last_tick = now
        if self.p["deploy"] == "external":
            self._take_announcements()
        self._check_children()
        self._start_next_host()
        self._send_ready_loads()
        self._send_ready_swaps()
        self._release_acks()
        state = self.run.state
        if state is RunState.RUNNING and self.run.types:
            # The plant publishes every measurement topic; none left means it is gone.
            # The plant steps, or reports its status every second while it waits: silence means it is
            # gone (SIGKILL, a crash) long before DDS notices its participant's lease has expired.
            if time.monotonic() - self.plant_heard > PLANT_SILENCE:
                self._do(self.run.plant_gone())
        elif state is RunState.CONNECTING:
            if not self._hosts_serve_every_substructure():
                return
            services = self.append_client.service_is_ready() and self.plant_client.service_is_ready()
            if services and self._recorder_reads([ros_graph.ASSEMBLY_STATE_TOPIC]):
                self._do(self.run.services_ready())
            elif time.monotonic() - self.t0_wall > self.p["startup_timeout"]:
                self._do(self.run.startup_expired("the plant's services" if not services else "the recorder"))
        elif state is RunState.WAITING_CONTROLLERS:
            # The plant reads the acks, and the recorder (when recording) every topic of step 0, so that
            # volatile topics (/clock, the live view) and the latched state are recorded from the start.
            if self.ack_pub.get_subscription_count() >= 1 and self._recorder_reads(self._step0_topics()):
                self._do(self.run.plant_reads_acks())
            elif time.monotonic() - self.t0_wall > self.p["startup_timeout"]:
                self._do(self.run.startup_expired("the recorder's subscriptions"))

    def _step0_topics(self) -> list[str]:
        n = len(self.run.types)
        topics = [ros_graph.CLOCK_TOPIC, ros_graph.PLANT_STEP_TOPIC, ros_graph.STEP_ACK_TOPIC]
        if self.count_publishers(ros_graph.VISUALIZATION_TOPIC):
            topics.append(ros_graph.VISUALIZATION_TOPIC)
        if self.plan.controller.enabled and self.p["deploy"] in ("hosts", "external"):
            topics.append(ros_graph.COMMAND_BATCH_TOPIC)  # the hosts' batches, recorded from the first
        return topics + [ros_graph.measurement_topic(i) for i in range(1, n + 1)]

    def _recorder_reads(self, topics) -> bool:
        """Whether the readers the run waits for subscribe to ``topics``.

        The recorder (``/lss/recorder``, when ``wait_for_recorder``) must read
        all of them (the per-substructure streams only with ``record_streams``);
        each node of ``wait_for_readers`` the assembly state and the
        measurement topics among them.
        """
        wanted = {}
        if self.p["wait_for_recorder"]:
            recorded = [t for t in topics if self._recorder_reads_streams() or not ros_graph.is_stream_topic(t)]
            wanted[ros_graph.node_fqn(ros_graph.RECORDER_NODE)] = recorded
        for name in ros_graph.parse_node_names(self.p["wait_for_readers"]):
            reads = self._subscribed_topics(name)
            if reads is None or ros_graph.ASSEMBLY_STATE_TOPIC not in reads:
                return False
            wanted[name] = [t for t in [*topics, ros_graph.DIAGNOSTICS_TOPIC] if t in reads]
        for name, needed in wanted.items():
            for topic in needed:
                readers = self.get_subscriptions_info_by_topic(topic)
                if not any(ros_graph.endpoint_node(r) == name for r in readers):
                    return False
        return True

    def _recorder_reads_streams(self) -> bool:
        """Whether the recorder the run waits for records the per-substructure streams."""
        return bool(self.p["wait_for_recorder"] and self.p["record_streams"])

    def _subscribed_topics(self, fqn: str) -> set[str] | None:
        """Topics node ``fqn`` subscribes to, as the graph shows them (None while it is not discovered)."""
        ns, _, name = fqn.rpartition("/")
        try:
            return {t for t, _ in self.get_subscriber_names_and_types_by_node(name, ns or "/")}
        except Exception:  # rclpy's NodeNameNonExistentError: not (yet) on the graph
            return None

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == ros_graph.node_fqn(ros_graph.PLANT_NODE):
                self.plant_heard = time.monotonic()
                self.plant_status = {kv.key: kv.value for kv in st.values}

    def _on_step(self, data: bytes) -> None:
        """The plant's step k (raw CDR, :mod:`lss_ros.wire`): the schedule decides, then the ack goes out."""
        self.plant_heard = time.monotonic()
        try:
            msg = wire.decode_plant_step(data)
        except wire.DecodeError:
            msg = None
        if msg is None or not message_auth.wire_authentic(self.signer, msg):
            self.rejected_unauthenticated += 1
            return
        if msg.step == 0 and self.step0_wall is None:
            self.step0_wall = time.time()
        if msg.stage > self.stage_seen:
            self.stage_seen = msg.stage
            self.held_since = time.monotonic()
        self._do(self.run.step(msg.step, msg.y, msg.u_applied, msg.stamp_ns))

    # -- scripted law swaps -----------------------------------------------------
    def _send_ready_swaps(self) -> None:
        for item in list(self.swap_queue):
            sw, step = item
            client = self.switch_clients[sw.substructure]
            if not client.service_is_ready():
                continue  # a controller just started: try again on the next tick
            self.swap_queue.remove(item)
            self.swaps_in_flight += 1
            req = SwitchControlLaw.Request(
                substructure=sw.substructure, law=sw.law, strictness=SwitchControlLaw.Request.STRICT, at_step=step
            )
            req.param_names = list((sw.params or {}).keys())
            req.param_values = [float(v) for v in (sw.params or {}).values()]
            message_auth.sign(self.signer, req)
            client.call_async(req).add_done_callback(lambda fut, sw=sw, step=step: self._swap_done(fut, sw, step))

    def _swap_done(self, future, sw, step: int) -> None:
        res = future.result()
        ok = res is not None and res.ok
        self.swap_results.append(
            {
                "t": sw.t,
                "substructure": sw.substructure,
                "law": sw.law,
                "params": sw.params or {},
                "step": step,
                "ok": ok,
                "message": res.message if res else "no response",
            }
        )
        (self.get_logger().info if ok else self.get_logger().error)(
            f"swap of controller {sw.substructure} to {sw.law} at step {step}: {res.message if res else 'no response'}"
        )
        self.swaps_in_flight -= 1
        if not self.swap_queue and self.swaps_in_flight == 0:
            self._do(self.run.swaps_done())

    def _plant_control(self, command: str) -> None:
        req = message_auth.sign(self.signer, ManagerControl.Request(command=command))
        self.plant_client.call_async(req)

    def _on_control(self, request, response):
        refused = message_auth.request_refusal(self.signer, request)
        if refused:
            response.ok, response.message = False, refused
        elif request.command == "stop":
            response.ok, response.message = True, "stopping"
            self._plant_control("stop")
            self._do(self.run.stop_requested())
        elif request.command in ("pause", "resume"):
            self._plant_control(request.command)
            response.ok, response.message = True, f"{request.command} sent to the plant"
        else:
            response.ok, response.message = False, f"unknown command {request.command!r} (stop, pause, resume)"
        return response

    def summary(self) -> dict:
        return {
            **self.run.summary(),
            "wall_time_s": time.monotonic() - self.t0_wall,
            "deploy": self.p["deploy"] + (f":{len(self.host_ranges)}" if self.host_ranges else ""),
            "controller_hosts": {self.host_names[h]: r for h, r in sorted(self.host_ranges.items())},
            "step0_wall_time": self.step0_wall,
            "startup_s": None if self.step0_wall is None else self.step0_wall - self.t0_epoch,
            "swaps": self.swap_results,
            "plant_status": self.plant_status,
            "end_code": self.exit_code,
            "end_reason": getattr(self, "end_reason", None),
        }

    def _end(self, action: EndRun) -> None:
        self.exit_code = action.code
        self.end_reason = action.reason
        if action.code:
            self.get_logger().error(f"{action.reason}: ending the run")
            # The end of a plan publishes its finished state; a failed run says so too, so that controller
            # hosts started for it (lss host) exit instead of waiting for a run that is over.
            self.state_pub.publish(message_auth.sign(self.signer, self._state_msg(finished=True)))
        if self.p["summary"]:
            write_json_atomically(Path(self.p["summary"]), self.summary())
        self.get_logger().info(f"run finished with code {action.code}")
        if not self.done.done():
            self.done.set_result(action.code)


def main(args=None) -> int:
    return run_node(AssemblyManagerNode, "assembly_manager", args, linger=1.0)


if __name__ == "__main__":
    raise SystemExit(main())
