"""A controller host: one process that holds several controller nodes, as a component container does.

Node ``/lss/controller_host_<k>`` (``lss run --deploy hosts:K`` starts K of
them; the composed deployment holds one, ``/lss/controller_container``, in
the run's single process). Each hosted controller is still its own node
(``/lss/controller_<i>``, its own parameters and ``switch_law`` service);
the assembly manager loads and unloads them through services shaped like
composition_interfaces' LoadNode/UnloadNode/ListNodes:

- ``~/load_controller`` (lss_msgs/srv/LoadController): node name,
  namespace and parameters (``substructure`` required); signed with the
  run's key. The host answers at once and creates the node between two
  executor spins (within 0.2 s; never inside a callback).
- ``~/unload_controller`` (lss_msgs/srv/UnloadController): by the
  ``unique_id`` the load returned; signed.
- ``~/list_controllers`` (lss_msgs/srv/ListControllers): the controllers it
  holds and its incarnation, answered signed for the run the request names
  (``message_auth.list_answer``): the manager of ``--deploy external`` takes
  an announcement only once the host's own answer names its incarnation.

The lockstep path of a host takes two messages a step, whatever the number
of controllers it holds. It reads the plant's ``/lss/plant/step``
(lss_msgs/PlantStep: every substructure's y and ydot, the values of the
measurement topics), authenticated once, and hands each hosted controller its
own and its neighbours' measurements. It publishes the commands its
controllers computed from that message in one signed
``/lss/controller_commands`` (lss_msgs/ControlCommandBatch), which the plant
reads instead of their control topics; each controller still publishes its
command on its own ``/lss/substructure_<i>/control`` for every other reader
(the recorder, ``ros2 topic echo``). Per-message middleware cost is what
bounds the lockstep rate on two cores (``lss bench``), so a host's traffic
does not grow with the controllers it holds. A controller loaded
while the run goes on gets the newest measurements at once, as it would from
a latched topic. In the composed deployment (``use_local_plant``) the
messages are handed over in-process instead, and neither topic is used.

Parameter ``substructures`` (e.g. ``1-9``, ``1,3,5-7``; '' = any) is the
set this host serves; a load for another substructure is refused. The host
announces it, signed, on the latched ``/lss/controller_hosts``
(lss_msgs/ControllerHostAnnouncement): the assembly manager of
``lss run --deploy external`` learns there which host on which machine
serves which substructure. ``exit_when_run_ends`` (``lss host`` sets it):
the host exits once the run's (authentic) assembly state says the run is
over, since the next run has a key of its own.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import secrets
import time

from lss_msgs.msg import AssemblyState, ControlCommandBatch, ControllerHostAnnouncement, PlantStep
from lss_msgs.srv import ListControllers, LoadController, UnloadController
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from controller_nodes.controller_node import ControllerNode
from controller_nodes.host_step import VectorizedStep, plant_step_array_check
from lss_core.lockstep import step_trace
from lss_core.lockstep.controller_sync import structure_problem
from lss_core.lockstep.host_ranges import format_ranges, parse_substructures
from lss_core.processes.parent import parent_gone, watched_parent
from lss_ros import message_auth, ros_graph, spin_slices, wire
from lss_ros.authentic_reader import AuthenticReader, message_check
from lss_ros.command_paths import CommandBatcher, LocalSink
from lss_ros.node_parameters import ParameterSpec, declare_parameters, parse_check
from lss_ros.node_runtime import run_node
from lss_ros.parameter_services import HOSTED_CONTROLLER_SERVICES, parse_services, services_problem

#: Wall s without a measurement, after the run's finished state, before an exit_when_run_ends host exits.
RUN_END_QUIET = 1.0


#: Controller nodes per DDS participant in a host (0: all in the host's own; ``$LSS_NODES_PER_PARTICIPANT``
#: overrides it). Each endpoint created makes rmw republish its participant's whole graph (every node and
#: endpoint of it) to every other process, which reads it all: a host of 500 nodes in one participant sent
#: each process about 7,500 graphs of up to 7,500 endpoints. Participants of this many nodes keep each graph
#: small.
NODES_PER_CONTEXT = int(os.environ.get("LSS_NODES_PER_PARTICIPANT", "0"))
#: Wall s between two looks at which hosted controllers' control topics are read, per :data:`TOPICS_CHECK_TOPICS`
#: hosted controllers (a look is a matched-reader count per topic, about 5.5 us each: at 500 hosted every 0.1 s
#: it was 8.6 % of a host's samples at km1000; the plant looks at its measurement topics the same way).
TOPICS_CHECK_PERIOD = 0.1
TOPICS_CHECK_TOPICS = 100
#: Wall s of node creation in one go, and of spinning after it, while loaded controllers wait to be created.
CREATE_SLICE = 0.05
SPIN_SLICE = 0.01

PARAMETERS = (
    ParameterSpec(
        "substructures",
        "",
        "substructures this host serves, e.g. 1-9 or 1,3,5-7 ('' = any)",
        check=parse_check(parse_substructures),
    ),
    ParameterSpec("exit_when_run_ends", False, "exit when the run's assembly state says it is finished"),
    ParameterSpec(
        "node_parameter_services",
        ",".join(HOSTED_CONTROLLER_SERVICES),
        "parameter services each hosted controller node serves (comma-separated): get_parameters "
        "(ros2 param get), and list_parameters for ros2 param list / dump (each service costs start-up at large N)",
        check=services_problem,
    ),
)


class ControllerHost(Node):
    """Loads, feeds and unloads :class:`ControllerNode` s in its own executor."""

    #: Compute a plant step's commands in one vectorized call per law (False: each node on its own, the
    #: path every controller in a process of its own takes; tests compare the two bit for bit).
    vectorized = True

    def __init__(self, executor=None, node_name: str = "controller_host", local=None, **kwargs) -> None:
        """``local``: the composed deployment's in-process delivery (:meth:`use_local_plant`)."""
        super().__init__(node_name, namespace=kwargs.pop("namespace", ros_graph.NAMESPACE), **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        #: The parameter services of each hosted node (lss_ros.parameter_services.ReadParameterService reads it).
        self.node_parameter_services = parse_services(self.p["node_parameter_services"])
        self.serves = parse_substructures(self.p["substructures"])
        self.executor_ref = executor
        self.signer = message_auth.node_signer()
        self.hosted: dict[int, tuple[int, ControllerNode]] = {}  # substructure -> (unique id, node)
        #: The vectorized step (controller_nodes.host_step): told of every change to a hosted node's step state.
        self._vectorized = VectorizedStep(self)
        self._unread: tuple | None = None  # (wall s, substructures whose control topic is unread, hosted count)
        self._contexts: list[list] = []  # [rclpy context, nodes created in it] of the controllers' participants
        self.to_create: list = []  # loads answered, their nodes created by poll()
        self._ids = itertools.count(1)
        #: Newest authentic plant step, and (composed: from the local plant) measurement of each substructure:
        #: handed to a controller loaded later.
        self.latest_step: wire.PlantStep | None = None
        self.latest: dict[int, wire.Measurement] = {}
        self.rejected_unauthenticated = 0
        #: In the composed deployment, the plant of this process (lss_ros.intra_process): measurements come from
        #: it directly and commands go to it directly; the topics are not read over DDS here.
        self.local = None
        self.done = Future()
        self.step_sub = self.batch_pub = None
        #: The hosted controllers' commands of one plant step, published in one batch (None: composed).
        self.batcher: CommandBatcher | None = None
        if local is None:
            qos = ros_graph.qos_profiles()
            self.step_reader = AuthenticReader(
                self,
                PlantStep,
                ros_graph.PLANT_STEP_TOPIC,
                qos["plant_step_reader"],
                plant_step_array_check(self.signer),
                self._on_plant_step,
                "plant step",
                newest=lambda p: p.step,
                on_refused=self._count_refused,
            )
            self.step_sub = self.step_reader.subscription
            self.batch_pub = self.create_publisher(
                ControlCommandBatch, ros_graph.COMMAND_BATCH_TOPIC, qos["command_batch"]
            )
            self.batcher = CommandBatcher(
                self.batch_pub, self.get_fully_qualified_name(), lambda: self.hosted, self.signer
            )
        else:
            self.use_local_plant(local)
        self.create_service(
            LoadController,
            "~/load_controller",
            message_auth.answering(self.signer, self._on_load, f"{self.get_fully_qualified_name()}/load_controller"),
            qos_profile=ros_graph.qos_profiles()["load_service"],
        )
        self.create_service(
            UnloadController,
            "~/unload_controller",
            message_auth.answering(
                self.signer, self._on_unload, f"{self.get_fully_qualified_name()}/unload_controller"
            ),
            qos_profile=ros_graph.qos_profiles()["load_service"],
        )
        self.create_service(
            ListControllers,
            "~/list_controllers",
            self._on_list,
            qos_profile=ros_graph.qos_profiles()["load_service"],
        )
        self.parent = watched_parent()  # the assembly manager of --deploy hosts:K: exit with it
        if self.parent:
            self.create_timer(0.5, self._check_parent)
        self.run_over_at: float | None = None  # when the run's finished state came (exit_when_run_ends)
        self._ignored_runs: set[str] = set()  # runs whose finished state was ignored (said once each)
        self.last_measurement_at = 0.0
        self.incarnation = secrets.randbits(63)  # a restarted host announces a new one: the manager loads again
        self.announcement_pub = self.create_publisher(
            ControllerHostAnnouncement, ros_graph.CONTROLLER_HOSTS_TOPIC, ros_graph.qos_profiles()["controller_hosts"]
        )
        # As the bytes its MAC covers and the MAC: the manager checks them before decoding them.
        self.announcement_pub.publish(message_auth.announcement_encoded(self.announcement()))
        #: The newest authentic assembly state: (plan hash, stage, {index: neighbours}, structure problem or None),
        #: read once here for every hosted controller and handed to each (and to a controller loaded later).
        self.state: tuple | None = None
        state_reader = AuthenticReader(
            self,
            AssemblyState,
            ros_graph.ASSEMBLY_STATE_TOPIC,
            ros_graph.qos_profiles()["assembly_state_reader"],
            message_check(self.signer, AssemblyState),
            self._on_state,
            "assembly state",
            on_refused=self._count_refused,
        )
        if self.step_sub is not None:
            state_reader.first.append(self.step_reader)  # a flood of forged states never delays a plant step
        step_trace.name_process("host")
        served = self.p["substructures"] or "any substructure"
        self.get_logger().info(f"controller host {self.get_fully_qualified_name()} serves {served}")

    def announcement(self) -> ControllerHostAnnouncement:
        """This host's signed announcement: its node name and the substructures it serves."""
        msg = ControllerHostAnnouncement(
            node=self.get_fully_qualified_name(),
            substructures=self.p["substructures"],
            served=sorted(self.serves),
            incarnation=self.incarnation,
        )
        return message_auth.sign(self.signer, msg)

    def _count_refused(self, n: int) -> None:
        """``n`` samples refused by a reader (it logs them)."""
        self.rejected_unauthenticated += n

    def parameter_events_publisher(self):
        """This host's ``/parameter_events`` writer, which its controllers share (the events name their node)."""
        return self._parameter_event_publisher

    def _on_state(self, msg) -> None:
        """An authentic assembly state (the reader checked its MAC): checked once, handed to every controller.

        A host that no run loaded yet takes a run's finished state (its run named in ``header.frame_id``)
        only of a run that asked this host process (``message_auth.run_asked``: a signed, fresh
        list_controllers request naming its incarnation); an earlier run's final state, replayed by a
        recorder with the same key, names a run that never asked and is ignored. (A graph started by hand
        with the key and no run id signs its states for no run: ``frame_id`` empty, taken as before.)"""
        run = str(msg.header.frame_id)
        if msg.finished and run and self.signer.run_id is None and self.signer.enabled:
            if not message_auth.run_asked(self.signer, run):
                if run not in self._ignored_runs:
                    self._ignored_runs.add(run)
                    self.get_logger().warning(
                        f"ignored the finished state of run {run[:40]}: that run never asked this host "
                        f"(incarnation {self.incarnation}; an earlier run's state, replayed?)"
                    )
                return
        stage = int(msg.stage)
        substructures = {int(s.index): [int(j) for j in s.neighbours] for s in msg.substructures}
        problem = structure_problem(stage, substructures)
        if problem is not None:
            self.get_logger().error(f"assembly state refused: {problem}")
        self.state = (msg.plan_hash, stage, substructures, problem)
        self._vectorized.changed(nodes=True)
        if problem is None:
            with self._one_batch():
                for _, node in list(self.hosted.values()):
                    node.on_assembly_state(msg.plan_hash, stage, substructures, structure_checked=True)
        if msg.finished and self.run_over_at is None:
            # The plant still publishes the run's last step after the manager's finished state: the
            # controllers answer it, and the host exits once no measurement came for RUN_END_QUIET s.
            self.run_over_at = time.monotonic()
            self.get_logger().info(f"the run {msg.plan} is over: exiting after its last step")
            self.create_timer(0.1, self._exit_when_quiet)

    def _exit_when_quiet(self) -> None:
        now = time.monotonic()
        quiet = now - max(self.run_over_at, self.last_measurement_at) >= RUN_END_QUIET
        if quiet and not self.done.done():
            self.done.set_result(0)

    def _check_parent(self) -> None:
        if parent_gone(self.parent) and not self.done.done():
            self.get_logger().warning(f"parent process {self.parent} is gone: exiting")
            self.done.set_result(0)

    # -- services ---------------------------------------------------------------------
    def _on_load(self, request, response):
        response.success, response.unique_id = False, 0
        refused = message_auth.request_refusal(
            self.signer,
            request,
            service=f"{self.get_fully_qualified_name()}/load_controller",
            incarnation=self.incarnation,
        )
        if refused:
            response.error_message = refused
            return response
        try:
            params = [Parameter.from_parameter_msg(p) for p in request.parameters]
        except Exception as exc:  # an unknown parameter type
            response.error_message = f"bad parameters: {exc}"
            return response
        index = next((p.value for p in params if p.name == "substructure"), None)
        if not isinstance(index, int) or index < 1:
            response.error_message = f"parameter substructure must be a 1-based integer, not {index!r}"
            return response
        if self.serves and index not in self.serves:
            response.error_message = f"this host serves {self.p['substructures']}, not substructure {index}"
            return response
        namespace = request.node_namespace or ros_graph.NAMESPACE
        name = request.node_name or ros_graph.controller_node_name(index)
        queued = next((t for t in self.to_create if t[0] == index), None)
        if queued is not None:  # a repeated request before the node is created
            response.success, response.unique_id = True, queued[1]
            response.full_node_name = f"{queued[3].rstrip('/')}/{queued[2]}"
            return response
        if index in self.hosted:
            # A repeated request (the manager re-sends one whose answer it did not get) loads nothing new.
            uid, node = self.hosted[index]
            if node.get_name() == name and node.get_namespace() == namespace:
                response.success, response.unique_id = True, uid
                response.full_node_name = node.get_fully_qualified_name()
            else:
                response.error_message = f"controller {index} is already loaded as {node.get_fully_qualified_name()}"
            return response
        uid = next(self._ids)
        self.to_create.append((index, uid, name, namespace, params))
        response.success, response.unique_id = True, uid
        response.full_node_name = f"{namespace.rstrip('/')}/{name}"
        return response

    def poll(self) -> None:
        """Create the controllers loaded since the last poll (between spins, never inside a callback).

        Nodes are created for at most :data:`CREATE_SLICE` wall s at a time, then the executor runs for
        :data:`SPIN_SLICE` s: the host answers the loads that came meanwhile (a host that created hundreds
        of nodes without spinning left every load unanswered, and the manager sent them again) and its
        controllers answer the plant."""
        while self.to_create:
            start = time.monotonic()
            created: list = []
            with self._one_batch():  # the first commands of a slice's controllers go out in one batch
                while self.to_create and (time.monotonic() - start < CREATE_SLICE or self.executor_ref is None):
                    node = self._create_next()
                    if node is not None:
                        created.append(node)
            if created:
                self._log_loaded(created, time.monotonic() - start)
            if self.to_create:
                spin_slices.spin(self.executor_ref, SPIN_SLICE)
                if self.done.done():
                    return

    def _context_for_new_node(self):
        """The rclpy context (DDS participant) the next controller node goes into (:data:`NODES_PER_CONTEXT`)."""
        if not NODES_PER_CONTEXT:
            return self.context
        if not self._contexts or self._contexts[-1][1] >= NODES_PER_CONTEXT:
            import rclpy
            from rclpy.context import Context
            from rclpy.signals import SignalHandlerOptions

            ctx = Context()
            # No arguments: the host's own command line must not configure its controllers' participant.
            rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
            self._contexts.append([ctx, 0])
        self._contexts[-1][1] += 1
        return self._contexts[-1][0]

    def _log_loaded(self, created: list, seconds: float) -> None:
        """One line for the controller nodes a slice created (default names condensed: ``controller_{1-37}``)."""
        default = [n for n in created if n.get_name() == ros_graph.controller_node_name(n.index)]
        parts = []
        if len(default) == 1:
            parts.append(f"{default[0].get_fully_qualified_name()} (id {self.hosted[default[0].index][0]})")
        elif default:
            ids = format_ranges(self.hosted[n.index][0] for n in default)
            parts.append(f"{ros_graph.NAMESPACE}/controller_{{{format_ranges(n.index for n in default)}}} (ids {ids})")
        parts += [f"{n.get_fully_qualified_name()} (id {self.hosted[n.index][0]})" for n in created if n not in default]
        law = ", ".join(sorted({n.laws.law.name for n in created}))
        self.get_logger().info(
            f"loaded {len(created)} controller node(s) in {seconds:.2f} s, {len(self.hosted)} hosted, "
            f"{len(self.to_create)} to create: {', '.join(parts)}; law {law}"
        )

    def _create_next(self) -> ControllerNode | None:
        """Create the first queued controller node (its state and newest measurements handed to it at once);
        returns it (None: it could not be created, the log says why)."""
        if self.to_create:
            index, uid, name, namespace, params = self.to_create.pop(0)
            try:
                # use_global_arguments=False, as rclcpp's component manager loads a node: the host's own
                # command line (-r __node:=controller_host_b, -p substructures:=...) must not rename or
                # configure the controllers it loads.
                node = ControllerNode(
                    name,
                    subscribe_measurements=False,
                    host=self,
                    context=self._context_for_new_node(),
                    namespace=namespace,
                    parameter_overrides=params,
                    use_global_arguments=False,
                )
            except Exception as exc:  # a parameter out of range, an unknown law: the node says which
                self.get_logger().error(f"controller {index} could not be created: {exc}")
                return None
            self.hosted[index] = (uid, node)
            self._vectorized.changed(nodes=True)
            if self.local is not None:
                node.sinks.append(LocalSink(self.local, index))  # the plant of this process
            else:
                node.sinks.insert(0, self.batcher)  # the host signs its batch
            if self.executor_ref is not None:
                self.executor_ref.add_node(node)
            # (inside poll's batch: the commands these compute go out with the slice's others)
            if self.state is not None and self.state[3] is None:
                plan_hash, stage, substructures, _ = self.state
                node.on_assembly_state(plan_hash, stage, substructures, structure_checked=True)
            for j in node.reads:
                m = self._newest(j)
                if m is not None:
                    node.on_measurement(j, m, checked=True)
            return node
        return None

    def _on_unload(self, request, response):
        response.success = False
        refused = message_auth.request_refusal(
            self.signer, request, service=f"{self.get_fully_qualified_name()}/unload_controller"
        )
        if refused:
            response.error_message = refused
            return response
        found = next((i for i, (uid, _) in self.hosted.items() if uid == request.unique_id), None)
        if found is None:
            response.error_message = f"no controller with id {request.unique_id}"
            return response
        self._unload(found)
        response.success = True
        return response

    def _on_list(self, request, response):
        """The controllers this host holds and its incarnation, signed for the run that asks (message_auth.list_answer)."""
        rows = [(node.get_fully_qualified_name(), uid, i) for i, (uid, node) in sorted(self.hosted.items())]
        service = f"{self.get_fully_qualified_name()}/list_controllers"
        return message_auth.list_answer(self.signer, request, response, service, self.incarnation, rows)

    def use_local_plant(self, local) -> None:
        """Take the measurements of the plant in this process from ``local`` (lss_ros.intra_process).

        Call before any controller is loaded. The host then reads no plant step and publishes no batch.
        """
        self.local = local
        local.measurement_reader = self._dispatch_local
        local.step_reader = self._on_plant_step  # the whole step once: the vectorized path, as over DDS
        if self.step_sub is not None:
            self.destroy_subscription(self.step_sub)
            self.destroy_publisher(self.batch_pub)
            self.step_sub = self.batch_pub = self.batcher = None

    def _unload(self, index: int) -> None:
        uid, node = self.hosted.pop(index)
        self._vectorized.changed(nodes=True)
        if self.local is not None and self.local.controller_unloaded is not None:
            self.local.controller_unloaded(index)
        if self.executor_ref is not None:
            self.executor_ref.remove_node(node)
        name = node.get_fully_qualified_name()
        node.destroy_node()
        self.get_logger().info(f"unloaded {name} (id {uid})")
        if self.batcher is not None:
            self.batcher.publish([])  # the plant learns at once that it must read this control topic again

    # -- the lockstep path ------------------------------------------------------------------
    def _on_plant_step(self, p: wire.PlantStep) -> None:
        """The plant's (authentic, well-formed) step: each hosted controller's measurements, then their commands
        in one batch."""
        if step_trace.ENABLED:
            step_trace.mark("host_in", p.step)
        self.last_measurement_at = time.monotonic()
        if self.latest_step is None or p.step >= self.latest_step.step:
            self.latest_step = p
        with self._one_batch():
            rest = self._vectorized(p) if self.vectorized else set(self.hosted)
            if rest:
                wanted = {j for i in rest for j in (i - 1, i, i + 1) if 1 <= j <= p.stage}
                for j in sorted(wanted):
                    self._deliver(j, wire.measurement_in_step(p, j), only=rest)
        if step_trace.ENABLED:
            step_trace.mark("host_out", p.step)

    def _unread_topics(self) -> set[int]:
        """Hosted substructures whose control topic nobody reads (their command is not built for it), looked up
        at most every :data:`TOPICS_CHECK_PERIOD` wall s per :data:`TOPICS_CHECK_TOPICS` hosted controllers (0.1 s
        up to 100, 0.5 s for 500): a graph query per controller and step was a tenth of a host's step at
        N = 300. A reader that matches between two looks misses up to that much of the volatile stream, as a
        late joiner does; a reader the run waits for (``wait_for_readers``: the recorder of the streams) misses
        nothing, since a writer holds its messages until that reader matches and counts as read until then."""
        now = time.monotonic()
        cached = self._unread
        period = TOPICS_CHECK_PERIOD * max(1.0, len(self.hosted) / TOPICS_CHECK_TOPICS)
        if cached is None or now - cached[0] >= period or cached[2] != len(self.hosted):
            quiet = {i for i, (_, node) in self.hosted.items() if not node.pub.read}
            cached = self._unread = (now, quiet, len(self.hosted))
        return cached[1]

    def _one_batch(self):
        """The hosted controllers' commands computed inside go out together, in one batch (none in composed)."""
        return self.batcher.one_batch() if self.batcher is not None else contextlib.nullcontext()

    def _dispatch_local(self, j: int, m: wire.Measurement) -> None:
        """Topic j's measurement from the plant of this process (composed): its fields, no MAC check needed."""
        self.last_measurement_at = time.monotonic()
        if m.substructure == j:
            self._deliver(j, m)

    def _newest(self, j: int) -> wire.Measurement | None:
        """The newest authentic measurement of substructure j this host has (None: none yet)."""
        p = self.latest_step
        if p is None and self.local is not None:
            return self.latest.get(j)
        return wire.measurement_in_step(p, j) if p is not None and 1 <= j <= p.stage else None

    def _deliver(self, j: int, m: wire.Measurement, only=None) -> None:
        """Substructure j's (authentic) measurement to the hosted controllers that read it (``only``: to those
        of these substructures)."""
        if self.local is not None and (j not in self.latest or m.step >= self.latest[j].step):
            self.latest[j] = m
        self._vectorized.changed()  # a node's synchroniser takes it: the next step looks at every node
        hosted = self.hosted
        for i in (j - 1, j, j + 1):
            entry = hosted.get(i)
            if entry is not None and (only is None or i in only):
                entry[1].on_measurement(j, m, checked=True)

    def on_shutdown(self) -> None:
        for index in list(self.hosted):
            self._unload(index)
        for ctx, _ in self._contexts:
            ctx.try_shutdown()
        self._contexts.clear()


def main(args=None) -> int:
    return run_node(ControllerHost, "controller_host", args, pass_executor=True)


if __name__ == "__main__":
    raise SystemExit(main())
