"""The plant node: the MDMA integrator on the ROS 2 graph.

Publishes ``/clock``, ``/lss/plant/step`` and, per substructure i, ``/lss/substructure_<i>/measurement``;
takes each controller's command from its control topic, its host's batch or this process, whichever
path the deployment uses (:mod:`lss_ros.command_paths`). In lockstep mode (the default) step
k is published, then the plant waits for the step-k command of every active
controller and the assembly manager's step-k ack before it advances with
those commands held over the step (docs/model.md section 6): a run is
deterministic and equals the offline closed loop. A command that does not
come within the timeout is replaced by the configured policy (hold the last,
zero, or abort), reported on ``/diagnostics``. In free-running mode the
plant steps on a wall-clock timer at a real-time factor with the latest
commands.

Its physics (h, rho_inf, mass, the loads, u_max, whether controllers answer) is the run's resolved plan
(parameters ``plan_file`` and ``plan_hash``, :mod:`lss_ros.plan_source`); it reads ``/lss/assembly_state``
to check that the manager runs the same plan, and ends the run with an error naming both hashes and the
file when it does not.

Services: ``/lss/plant/append_substructure`` (lss_msgs/srv/AppendSubstructure),
``/lss/plant/control`` (lss_msgs/srv/ManagerControl: start, pause, resume, stop).
"""

from __future__ import annotations

import math
import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lss_msgs.msg import AssemblyState, PlantStep, StepAck, SubstructureMeasurement
from lss_msgs.srv import AppendSubstructure, ManagerControl
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from lss_core.auth import NO_MAC
from lss_core.dynamics.simulation import StructureSimulator
from lss_core.lockstep.host_ranges import format_ranges
from lss_core.lockstep.plant_gate import LockstepGate, Timeout, Verdict
from lss_core.lockstep.step_repeats import StepRepeats
from lss_core.plan import frame_forces_of_loads
from lss_core.resolved_plan import short
from lss_ros import message_auth, ros_graph, wire
from lss_ros.authentic_reader import AuthenticReader, message_check
from lss_ros.node_parameters import declare_parameters
from lss_ros.node_runtime import run_node
from lss_ros.plan_source import PlanCheck, node_plan
from lss_ros.stream_writer import StreamWriter
from sim_node.control_topic_rereads import ControlTopicRereads, PlantCommandSources
from sim_node.plant_parameters import PARAMETERS
from sim_node.view_stride import view_stride
from sim_node.visualization_markers import truss_marker_array_cdr

#: Wall s between two looks at the graph for writers that are not the run's on its channels: at least this,
#: and FOREIGN_CHECK_COST times what the last look took (a graph query walks every endpoint of the graph:
#: 3.5 ms each at N = 1000, when a look every 0.1 s was 14 % of the plant), at most a quarter of the
#: command timeout (a flood is still noticed long before a timeout would fire).
FOREIGN_CHECK_PERIOD = 0.1
FOREIGN_CHECK_COST = 25.0
#: Wall s between two looks at which measurement topics have readers, per :data:`READERS_CHECK_TOPICS` topics
#: (a look is one graph query per topic, 7 µs each at N = 300: at N = 1000 every 0.1 s it was 7 % of a core).
READERS_CHECK_PERIOD = 0.1
READERS_CHECK_TOPICS = 100
#: Wall s between two calls of the plant's 5 ms timer beyond which the plant itself stood still.
TIMER_STALL = 0.1
#: Wall s between two lines (and statuses) about lost controllers that answer again.
RECOVERED_SAY_PERIOD = 0.5


class PlantNode(Node):
    """Owns a :class:`StructureSimulator` and a :class:`LockstepGate`; moves numbers between them and the graph."""

    def __init__(self, local=None, **kwargs) -> None:
        """``local``: the composed deployment's in-process delivery (lss_ros.intra_process): the controllers of
        this process get the measurements and give their commands through it."""
        super().__init__(ros_graph.PLANT_NODE, namespace=ros_graph.NAMESPACE, **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        self.resolved = node_plan(self, self.p)
        self.plan = self.resolved.plan
        self.h = self.plan.h
        period = self.p["control_period"] or self.h
        control_every = round(period / self.h)
        if control_every < 1 or abs(control_every * self.h - period) > 1e-9 * period:
            raise ValueError(
                f"node {self.get_fully_qualified_name()}: parameter control_period = {period!r}: "
                f"must be a multiple of h = {self.h}"
            )
        self.free_running = self.p["mode"] == "free_running"
        self.gate = LockstepGate(
            self.p["timeout_policy"],
            self.p["command_timeout"],
            self.p["startup_timeout"],
            control_every,
            self.plan.controller.enabled,  # every attached substructure's controller answers
            self.p["gate_on_manager"],
            self.free_running,
            self.plan.controller.u_max,
        )
        self.signer = message_auth.node_signer(self.get_logger())
        self.loads = self.plan.loads
        #: The manager's plan hash (AssemblyState.plan_hash) against this node's: another plan ends the run.
        self.plan_check = PlanCheck(self.get_fully_qualified_name(), self.resolved)
        self._db = None
        self.sim: StructureSimulator | None = None
        self.pending: list = []  # models appended while running: attached at the next step boundary
        #: (type name, step) of each append taken, stage 1 first: a repeat of one is answered as it was.
        self.appends: list[tuple[str, int]] = []
        self.running = False
        self.step_walls: list[float] = []
        #: time.time() when step 1 went out (step 0 complete: every controller answered, the manager acknowledged):
        #: in every status after, so that lss run's partial summary (the run interrupted) knows its start-up.
        self.lockstep_epoch: float | None = None
        self.finished = False
        self.done = Future()  # completed when the run is over
        self.exit_code = 0
        qos = ros_graph.qos_profiles()
        self._qos = qos
        self.clock_pub = self.create_publisher(Clock, ros_graph.CLOCK_TOPIC, qos["clock"])
        self.diag_pub = self.create_publisher(DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, qos["diagnostics"])
        self.step_pub = self.create_publisher(PlantStep, ros_graph.PLANT_STEP_TOPIC, qos["plant_step"])
        rate = self.p["visualization_rate"]
        self.viz_every = max(1, round(1.0 / (rate * self.h))) if rate > 0 else 0  # steps between views
        #: Steps between two views now: a multiple of viz_every, so that the views of the last size stay within
        #: visualization_bytes_per_s (a view of 1000 truss_bay13 is 8.6 MB, 88 ms to build: at 10 Hz it would
        #: be most of the plant's step and of the bag). A function of the structure only: a run's views are
        #: those of the same plan's every other run.
        self.viz_stride = self.viz_every
        self.viz_pub = (
            self.create_publisher(MarkerArray, ros_graph.VISUALIZATION_TOPIC, qos["visualization"])
            if self.viz_every
            else None
        )
        #: In the composed deployment, the controllers of this process (lss_ros.intra_process): the plant hands
        #: them its measurements and takes their commands directly, and reads no control topic over DDS.
        self.local = local
        #: One lss_ros.stream_writer.StreamWriter per measurement topic: its first messages wait until the
        #: nodes of ``wait_for_readers`` read it (a volatile stream), one that nobody reads is not built.
        self.meas_pubs: list[StreamWriter] = []
        #: The writers of meas_pubs whose first messages still wait for their readers (polled by the timer).
        self._unopened: list[StreamWriter] = []
        self._reading: tuple | None = None  # (n, wall s, the 0-based measurement topics read): _read_measurements
        self.wait_names = ros_graph.parse_node_names(self.p["wait_for_readers"])
        recorder = ros_graph.node_fqn(ros_graph.RECORDER_NODE)
        if self.p["wait_for_recorder"] and self.p["record_streams"] and recorder not in self.wait_names:
            self.wait_names.append(recorder)  # the measurement topics are volatile: the bag needs every message
        self.create_subscription(StepAck, ros_graph.STEP_ACK_TOPIC, self._on_ack, qos["lockstep_reader"], raw=True)
        #: Read until the manager's plan hash is confirmed (then dropped by poll(): a flood of forged states costs
        #: the plant nothing after that).
        self.state_sub = AuthenticReader(
            self,
            AssemblyState,
            ros_graph.ASSEMBLY_STATE_TOPIC,
            qos["assembly_state_reader"],
            message_check(self.signer, AssemblyState),
            self._on_state,
            "assembly state",
        ).subscription
        #: Where each controller's command comes from: its control topic, its host's batch, or this process.
        self.commands = PlantCommandSources(
            self,
            self.gate,
            self.signer,
            qos,
            self._offer,
            self._try_advance,
            local,
            batched=self.p["controllers_batched"],
        )
        #: A host's batch offered whole (LockstepGate.offer_batch), where CommandSources takes it.
        self.commands.offer_batch = self._offer_batch
        #: Timed-out hosted controllers whose host sent no batch since: their control topics are read again
        #: (a few per poll: PlantCommandSources.poll).
        self.rereads = ControlTopicRereads(self.commands, lambda i: bool(self.gate.lost[i - 1]))
        self._rereads_since: tuple[float, int, int] | None = None  # (wall s, subscriptions made, unread) at start
        self._timer_at = time.monotonic()  # the timer's last call (wall s): a longer gap is a stall of the plant
        self._expire_skipped = False  # the last tick after a stall decided no timeout (only one tick does so)
        #: Step -> lost controllers that answered it, said together at most every RECOVERED_SAY_PERIOD s.
        self._recovered: dict[int, list[int]] = {}
        self._recovered_said_at = -math.inf
        self.create_service(
            AppendSubstructure,
            ros_graph.APPEND_SERVICE,
            message_auth.answering(self.signer, self._on_append, ros_graph.APPEND_SERVICE),
        )
        self.create_service(
            ManagerControl,
            ros_graph.PLANT_CONTROL_SERVICE,
            message_auth.answering(self.signer, self._on_control, ros_graph.PLANT_CONTROL_SERVICE),
        )
        self.last_status = time.monotonic()
        #: Run channels with a writer that is not the run's (lss_ros.ros_graph.foreign_writers), looked at every
        #: FOREIGN_CHECK_PERIOD: while there is one, the timeouts wait for quiet time (a flood is going on).
        self.foreign: list[str] = []
        self.repeats = StepRepeats()
        self._step_bytes = b""  # the newest step as published
        self._foreign_checked = -math.inf
        self._foreign_period = FOREIGN_CHECK_PERIOD
        self._timer = self.create_timer(
            self.h / self.p["real_time_factor"] if self.free_running else 0.005, self._on_timer
        )
        self.get_logger().info(
            f"plant ready: plan {self.plan.name} (sha256 {short(self.resolved.sha256)}), {self.p['mode']}, "
            f"h = {self.h} s, rho_inf = {self.plan.rho_inf}, {self.p['method']}, "
            f"timeout {self.p['command_timeout']} s -> {self.p['timeout_policy']}"
        )

    # -- configuration ----------------------------------------------------------
    def _on_state(self, msg: AssemblyState) -> None:
        """The manager's assembly state: its plan must be this node's (the same resolved plan's hash)."""
        if self.finished:  # (the reader checked its MAC)
            return
        problem = self.plan_check.problem(msg.plan_hash)
        if problem:
            self.get_logger().error(problem)
            self.exit_code = 2
            self._finish(
                f"refused: another plan ({short(msg.plan_hash)}) than this node's ({short(self.resolved.sha256)})"
            )

    def _models(self, name: str):
        if self._db is None:
            from lss_core.database import open_database

            self._db = open_database(self.p["database"] or None, create=True, readonly=True)
        return self._db.load_model(name)

    @property
    def n(self) -> int:
        return 0 if self.sim is None else self.sim.n_present

    @property
    def k(self) -> int:
        return 0 if self.sim is None else self.sim.step_index

    # -- services -------------------------------------------------------------------
    def _on_append(self, request, response):
        refused = message_auth.request_refusal(self.signer, request)
        if refused:
            response.ok, response.message = False, refused
            return response
        if self.finished:
            response.ok, response.message = False, "the run is over"
            return response
        asked, following = int(request.stage), len(self.appends) + 1
        if 0 < asked < following:  # asked again (its answer was lost): answered as it was, nothing attached
            type_name, step = self.appends[asked - 1]
            response.ok = type_name == request.type_name
            response.stage, response.step = asked, step
            response.message = (
                f"{type_name} attached as substructure {asked} at step {step}"
                if response.ok
                else f"stage {asked} is {type_name}, not {request.type_name}"
            )
            return response
        if asked > following:
            response.ok, response.message = False, f"stage {asked} asked; the next stage is {following}"
            return response
        try:
            model = self._models(request.type_name)
        except Exception as exc:  # an unknown type or a broken database: refuse, keep running
            response.ok, response.message = False, str(exc)
            return response
        if self.sim is None or not self.running:
            self._attach(model)
            response.step = self.k
        else:
            self.pending.append(model)
            response.step = self.k + 1
        response.ok = True
        response.stage = self.n + len(self.pending)
        self.appends.append((request.type_name, int(response.step)))
        response.message = f"{request.type_name} attached as substructure {response.stage} at step {response.step}"
        return response

    def _on_control(self, request, response):
        cmd = request.command
        response.ok = True
        refused = message_auth.request_refusal(self.signer, request, service=ros_graph.PLANT_CONTROL_SERVICE)
        if refused:
            response.ok, response.message = False, refused
        elif self.finished:
            response.ok, response.message = cmd == "stop", f"the run is over (stopped at step {self.k})"
        elif cmd == "start":
            if self.sim is None:
                response.ok, response.message = False, "nothing to simulate: append a substructure first"
            elif self.running or self.step_walls:
                response.message = "already started"
            else:
                self.running = True
                response.message = f"started at step {self.k}"
                self._publish_step()
        elif cmd == "pause":
            self.running = False
            response.message = f"paused at step {self.k}"
            # Said at once on /diagnostics and /rosout: lss run's summary reports a pause.
            self._diagnose(DiagnosticStatus.OK, response.message)
            self.get_logger().info(response.message)
        elif cmd == "resume":
            if not self.running and self.sim is not None:
                # Step k is already out and its commands keep arriving while paused (the gate
                # takes them): go on without publishing it again, and restart the timeout clock.
                self.running = True
                self.gate.opened_at = time.monotonic()
                if self.step_walls or self.k:
                    self._diagnose(DiagnosticStatus.OK, f"resumed at step {self.k}")
                    self.get_logger().info(f"resumed at step {self.k}")
                self._try_advance()
            response.message = f"running from step {self.k}"
        elif cmd == "stop":
            self._finish("stopped by request")
            response.message = f"stopped at step {self.k}"
        else:
            response.ok, response.message = False, f"unknown command {cmd!r} (start, pause, resume, stop)"
        return response

    # -- structure ----------------------------------------------------------------
    def _attach(self, model) -> None:
        if self.sim is None:
            self.sim = StructureSimulator(model, self.h, self.plan.rho_inf, self.plan.mass, self.p["method"])
        else:
            self.sim.append(model)
        self.gate.add_substructure()
        i = self.n
        topic = ros_graph.measurement_topic(i)
        pub = self.create_publisher(SubstructureMeasurement, topic, self._qos["measurement"])
        writer = StreamWriter(self, pub, topic, self.wait_names, self.p["startup_timeout"])
        self.meas_pubs.append(writer)
        if not writer.is_open:
            self._unopened.append(writer)
        self.commands.add_substructure(i)

    def _forces(self, u: np.ndarray) -> np.ndarray:
        """Frame forces (n, 2) of step k: the disturbance, and -U on the actuator frames."""
        forces = frame_forces_of_loads(self.loads, self.k * self.h, self.sim.attach_times, self.n)
        forces[:, 0] -= u
        return forces

    # -- the step cycle ------------------------------------------------------------
    def _stamp(self) -> Time:
        ns = round(self.k * self.h * 1e9)
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish_step(self) -> None:
        """Publish the plant step, the measurements and /clock of step k, then wait for its commands.

        Every lockstep message goes out already serialized (:mod:`lss_ros.wire`): no message object.
        """
        if self._recovered:
            self._say_recovered()  # (at most every RECOVERED_SAY_PERIOD s)
        k, n = self.k, self.n
        stamp_ns = round(k * self.h * 1e9)
        self.gate.open_step(k, time.monotonic())
        out = self.sim.outputs()
        y, ydot, tip_z, tip_zdot = out.y.tolist(), out.ydot.tolist(), out.tip_z.tolist(), out.tip_zdot.tolist()
        u_applied = self.gate.u_last.tolist() if k else [0.0] * n
        laws, law_index = wire.law_table(self.gate.law_last if k else [""] * n)
        step = wire.PlantStep(
            stamp_ns, k, n, tuple(y), tuple(ydot), tuple(tip_z), tuple(u_applied), laws, law_index, NO_MAC
        )
        self._step_bytes = message_auth.signed_encoded(self.signer, step)  # encoded once
        self.step_pub.publish(self._step_bytes)
        self.repeats.sent(self.gate.opened_at)
        signer, signed_encoded, pubs, local = self.signer, message_auth.signed_encoded, self.meas_pubs, self.local
        whole = local is not None and local.step_reader is not None
        if whole:
            local.plant_step(step)  # in-process: the step's fields once, for every controller here
        for i in self._read_measurements(n) if (local is None or whole) else range(n):
            # A measurement topic is a volatile stream for observers and the recorder: one that nobody
            # reads is not built (no late joiner would get it): signing and sending a step's
            # measurements is a large part of the plant's step.
            read = pubs[i].read
            if not read and local is None:
                continue
            m = wire.Measurement(stamp_ns, n, i + 1, k, y[i], ydot[i], tip_z[i], tip_zdot[i], NO_MAC)
            if read:
                pubs[i].publish(signed_encoded(signer, m))
            if local is not None and not whole:
                local.measurement(i + 1, m)  # in-process: the fields themselves, no MAC needed
        # /clock after the step the controllers compute from: a reader of /clock in another process (the
        # recorder) costs this delivery, which is then off the lockstep's path (done while they compute).
        if self.clock_pub.get_subscription_count():  # volatile streams: nobody reading, nothing to send
            self.clock_pub.publish(wire.encode_clock(stamp_ns))
        if self.viz_every and k % self.viz_stride == 0 and self.viz_pub.get_subscription_count():
            # Nobody reading the live view (no RViz, no recorder): the markers are not built at all.
            # Published already serialized: the message object would cost ten times as much.
            view = truss_marker_array_cdr(self.sim, self.p["visualization_exaggeration"], self._stamp())
            self.viz_pub.publish(view)
            self.viz_stride = view_stride(len(view), self.viz_every, self.h, self.p["visualization_bytes_per_s"])
        if local is not None:
            local.drain()  # the controllers of this process answer; the last command may complete the step
        if self.running and not self.gate.ready and not self.free_running:
            # While the commands come: the part of the next step that does not depend on them (most of the
            # physics at N = 1000), bit for bit what the step computes without it.
            self.sim.predict()
        self._try_advance()

    def _offer_batch(self, substructures, steps, u, laws, now: float) -> bool:
        """A host's authentic commands (sequences of equal length) to the gate at once; whether one was
        accepted."""
        verdicts, recovered = self.gate.offer_batch(substructures, steps, u, laws, now)
        if recovered:
            self._recovered.setdefault(self.k, []).extend(recovered)
        return Verdict.ACCEPTED in verdicts

    def _read_measurements(self, n: int) -> list[int]:
        """0-based substructures whose measurement topic someone reads (or whose first messages wait for their
        readers), looked up at most every :data:`READERS_CHECK_PERIOD` wall s per :data:`READERS_CHECK_TOPICS`
        topics (0.1 s up to 100 substructures, 1 s at 1000): one graph query per topic and step was a large part
        of the plant's step at N = 1000. A reader that matches a topic between two looks misses up to that much
        of the volatile stream, as a late joiner does; a reader the run waits for (the recorder of the streams,
        ``wait_for_readers``) misses nothing: a topic's writer holds its messages until that reader matches, and
        counts as read until then."""
        now = time.monotonic()
        cached = self._reading
        period = READERS_CHECK_PERIOD * max(1.0, n / READERS_CHECK_TOPICS)
        if cached is None or cached[0] != n or now - cached[1] >= period:
            pubs = self.meas_pubs
            cached = self._reading = (n, now, [i for i in range(n) if pubs[i].read])
        return cached[2]

    def _offer(self, i: int, substructure: int, step: int, u: float, authentic: bool, now: float, law: str) -> Verdict:
        verdict, recovered = self.gate.offer_command(i, substructure, step, u, authentic, now, law)
        if recovered:
            self._recovered.setdefault(self.k, []).append(i)
        return verdict

    def _say_recovered(self, force: bool = False) -> None:
        """One status and one log line for the lost controllers that answered again in the last
        :data:`RECOVERED_SAY_PERIOD` s ("controllers 505-568 answer again at steps 392-410"), not one per
        controller: a restarted host of 500 made 500 of each, ~20 ms apiece at N = 1000 (a status carries every
        substructure's counters), and held the plant long enough for the other host to be taken for lost."""
        now = time.monotonic()
        if not self._recovered or (not force and now - self._recovered_said_at < RECOVERED_SAY_PERIOD):
            return
        recovered, self._recovered = self._recovered, {}
        self._recovered_said_at = now
        who = sorted({i for group in recovered.values() for i in group})
        first, last = min(recovered), max(recovered)
        steps = f"step {first}" if first == last else f"steps {first}-{last}"
        text = (
            f"controller {who[0]} answers again at {steps}"
            if len(who) == 1
            else f"controllers {format_ranges(who)} answer again at {steps}"
        )
        self._diagnose(DiagnosticStatus.OK, text)
        self.get_logger().info(text)

    def poll(self) -> None:
        """Between spins: the control topics to read change with the hosts' batches (never in a callback)."""
        if not self.finished:
            dropped = self.rereads.poll()  # commands.poll() too
            if dropped:
                self.get_logger().info(
                    f"controller{'s' if len(dropped) > 1 else ''} {format_ranges(dropped)} timed out and "
                    f"{'their' if len(dropped) > 1 else 'its'} host sent no batch since: reading "
                    f"{'their control topics' if len(dropped) > 1 else 'its control topic'} again"
                )
            self._say_rereads()
        if self.state_sub is not None and self.plan_check.confirmed:
            self.destroy_subscription(self.state_sub)
            self.state_sub = None

    def _say_rereads(self) -> None:
        """One log line when control topics that no batch carries wait to be read, one when all are."""
        commands = self.commands
        unread = commands.unread()
        if self._rereads_since is None and unread:
            self._rereads_since = (time.monotonic(), commands.created, unread)
            self.get_logger().info(
                f"reading {unread} control topics that no host's batch carries any more, "
                f"{commands.budget * 1e3:.0f} ms of subscriptions per poll"
            )
        elif self._rereads_since is not None and not unread:
            since, created, _ = self._rereads_since
            self._rereads_since = None
            self.get_logger().info(
                f"read the control topics no host's batch carries: {commands.created - created} subscriptions in "
                f"{time.monotonic() - since:.2f} s ({(commands.cost or 0.0) * 1e3:.1f} ms each in the last poll)"
            )

    def _on_ack(self, data: bytes) -> None:
        try:
            ack = wire.decode_ack(data)
        except wire.DecodeError:
            ack = None
        authentic = ack is not None and message_auth.wire_authentic(self.signer, ack, data=data)
        step, finish = (ack.step, ack.finish) if ack is not None else (0, False)
        if self.gate.offer_ack(step, finish, authentic, time.monotonic()):
            self._try_advance()

    def _try_advance(self) -> None:
        if self.running and self.gate.ready:
            self._advance()

    def _end_reached(self) -> bool:
        t_end = self.p["t_end"]
        return self.gate.finish_requested or (t_end > 0 and self.k * self.h >= t_end - 1e-9 * self.h)

    def _advance(self) -> None:
        """Step k -> k+1 with the commands of step k, attach what is pending, publish k+1."""
        if self._end_reached():
            self._finish("end of run")
            return
        self.sim.step(self._forces(self.gate.commit()))
        self.step_walls.append(time.monotonic())
        if self.lockstep_epoch is None:
            self.lockstep_epoch = time.time()
        self._attach_pending()
        self._publish_step()

    def _attach_pending(self) -> None:
        for model in self.pending:
            self._attach(model)
        self.pending.clear()

    def _on_timer(self) -> None:
        now = time.monotonic()
        # The plant itself stood still (a long callback, no CPU): what came meanwhile is still in its queue.
        stalled = now - self._timer_at > TIMER_STALL
        self._timer_at = now
        if self._unopened:
            for writer in self._unopened:
                if not writer.is_open:
                    writer.poll()  # a new measurement topic's first messages, once its readers match
            self._unopened = [w for w in self._unopened if not w.is_open]
        if self._recovered:
            self._say_recovered()  # (also while a step waits)
        if now - self.last_status >= self.p["status_period"]:
            self.last_status = now
            level = DiagnosticStatus.WARN if self.gate.lost_substructures() else DiagnosticStatus.OK
            if self.running:
                state = "running"
            elif self.finished:
                state = "finished"
            else:
                state = "paused" if self.step_walls else "waiting"
            self._diagnose(level, state)
        if not self.running or self.sim is None:
            return
        if self.free_running:
            if self._end_reached():
                self._finish("end of run")
                return
            self.sim.step(self._forces(self.gate.commit()))
            self.step_walls.append(now)
            self._attach_pending()
            self._publish_step()
            return
        if now - self._foreign_checked >= self._foreign_period:
            # Graph queries, one per control topic read: every 0.1 s or more, not every 5 ms tick (N = 1000 topics).
            self._notice_departed_controllers()
            self._foreign_checked = now
            self.foreign = ros_graph.foreign_writers(self)
            took = time.monotonic() - now
            self._foreign_period = min(
                max(FOREIGN_CHECK_PERIOD, FOREIGN_CHECK_COST * took),
                max(FOREIGN_CHECK_PERIOD, self.gate.command_timeout / 4),
            )
        if self.foreign:
            self.gate.note_foreign_writer(now)
            if self.repeats.due(now, not self.gate.ready, ros_graph.PLANT_STEP_TOPIC in self.foreign):
                # A flooded reader may have lost the real step (lss_core.lockstep.step_repeats).
                self.step_pub.publish(self._step_bytes)
                if self.repeats.count == 1:
                    self.get_logger().warning(
                        f"step {self.k} sent again: a writer that is not the plant's is on "
                        f"{ros_graph.PLANT_STEP_TOPIC} (a step waits {self.repeats.period} s, then goes out again)"
                    )
        if stalled and not self._expire_skipped:
            # Once: the commands queued during the stall are taken before a timeout is decided (the next tick,
            # 5 ms on). A restarted host's 500 "answers again" statuses of ~20 ms each held the plant for 1.1 s
            # at N = 1000, and the other host's 500 controllers, whose batch was queued, were taken for lost.
            self._expire_skipped = True
            self._try_advance()
            return
        self._expire_skipped = False
        events = self.gate.expire(now)
        if events:
            self._on_timeouts(events)
            if self.finished:
                return
        self._try_advance()

    def _notice_departed_controllers(self) -> None:
        """A controller that was on its topic and left before its first answer gets the command timeout."""
        for i in self.commands.departed():
            self.gate.controller_gone(i)
            self.get_logger().warning(f"controller {i} left before its first command")

    def _on_timeouts(self, events: list[Timeout]) -> None:
        """Missing commands replaced by the policy: one status and one log line per step and policy for the
        controllers newly lost ("no command from controllers 501-1000 for step 217 after 1.000 s: hold_last"),
        not one per controller: a host of 500 that died made 500 lines of about 10 ms each, and the plant's
        5 s of silence made the manager end the run as "the plant is gone". Up to the first ``abort``."""
        upto = next((n for n, e in enumerate(events) if e.policy == "abort"), len(events) - 1)
        taken = events[: upto + 1]
        groups: dict[tuple[int, str], list[Timeout]] = {}
        # Its host may be gone: its control topic is read again, in turn (ControlTopicRereads, between spins).
        self.rereads.timed_out(event.substructure for event in taken)
        for event in taken:
            if event.newly_lost:
                groups.setdefault((event.step, event.policy), []).append(event)
        for (step, policy), lost in groups.items():
            who = "controller " if len(lost) == 1 else "controllers "
            text = (
                f"no command from {who}{format_ranges(e.substructure for e in lost)} for step {step} "
                f"after {max(e.waited for e in lost):.3f} s: {policy}"
            )
            self._diagnose(DiagnosticStatus.ERROR if policy == "abort" else DiagnosticStatus.WARN, text)
            self.get_logger().warning(text)
        last = taken[-1]
        if last.policy == "abort":
            self.exit_code = 3
            self._finish(f"aborted: controller {last.substructure} did not answer step {last.step}")

    def _finish(self, why: str) -> None:
        if self.finished:
            return
        self.running = False
        self.finished = True
        if self._recovered:
            self._say_recovered(force=True)
        if not self.done.done():
            self.done.set_result(self.exit_code)
        self._diagnose(
            DiagnosticStatus.OK if self.exit_code == 0 else DiagnosticStatus.ERROR, f"{why} at step {self.k}"
        )
        if self._rereads_since is not None:
            since, created, unread = self._rereads_since
            self.get_logger().info(
                f"read {self.commands.created - created} of the {unread} control topics no host's batch carried in "
                f"{time.monotonic() - since:.2f} s ({(self.commands.cost or 0.0) * 1e3:.1f} ms each in the last poll) before the end"
            )
        window = self.steady_window()
        mean = f" (mean {window[0] / window[1]:.0f}: {window[0]} steps in {window[1]:.3f} s)" if window else ""
        self.get_logger().info(
            f"{why} at step {self.k} (t = {self.k * self.h:g} s), {self.n} substructures; "
            f"{self.steps_per_second():.0f} steps/s after start-up{mean}"
        )

    def steady_window(self) -> tuple[int, float] | None:
        """(steps, wall s) of the run after its first 10 % of steps, up to now (None: fewer than 10 steps).

        ``lss bench`` reads it from the end-of-run line to know the steady state's span.
        """
        times = self.step_walls
        if len(times) < 10:
            return None
        first = len(times) // 10
        span = times[-1] - times[first]
        return (len(times) - 1 - first, span) if span > 0 else None

    def steps_per_second(self) -> float:
        """Median stepping rate over the run, ignoring the first 10 % (controller start-up)."""
        times = np.asarray(self.step_walls)
        if times.size < 10:
            return 0.0
        tail = np.diff(times[times.size // 10 :])
        return 1.0 / float(np.median(tail)) if tail.size and np.median(tail) > 0 else 0.0

    def _diagnose(self, level, message: str) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self._stamp()
        st = DiagnosticStatus(
            level=level,
            name=ros_graph.node_fqn(ros_graph.PLANT_NODE),
            message=message,
            hardware_id="lss_plant",
        )
        values = {"step": self.k, "t": self.k * self.h, "substructures": self.n, **self.gate.counters}
        for i, per in sorted(self.gate.per_substructure.items()):
            values.update({f"{name}_{i}": count for name, count in sorted(per.items())})
        values["foreign_writers"] = ",".join(self.foreign) or "-"
        values["lost_controllers"] = ",".join(str(i) for i in self.gate.lost_substructures()) or "-"
        values["steps_per_s"] = f"{self.steps_per_second():.1f}"  # so far (a ms at 10^5 steps, once a second)
        values["lockstep_wall_time"] = "-" if self.lockstep_epoch is None else f"{self.lockstep_epoch:.6f}"
        st.values = [KeyValue(key=key, value=str(v)) for key, v in values.items()]
        arr.status = [st]
        self.diag_pub.publish(message_auth.signed_diagnostics(self.signer, arr))


def main(args=None) -> int:
    return run_node(PlantNode, "plant", args, linger=0.5)


if __name__ == "__main__":
    raise SystemExit(main())
