"""One vibration controller per substructure (Eq. 23 with the gains of Eq. 24).

Node ``/lss/controller_<i>`` (parameter ``substructure:=i``). It learns its
neighbours from the latched ``/lss/assembly_state`` and follows it as the
structure grows; for every step k it takes its own and its neighbours'
step-k measurements from the plant's ``/lss/plant/step`` (one message
carries every substructure's), computes U_k with its control law and publishes it on
``/lss/substructure_<i>/control`` for the same step. A measurement of a
newer stage than the assembly state it knows is held until that state
arrives, so neighbour lists and gain positions are always those of the
step's stage.

Its law and the law's parameters are the plan's: the run's resolved plan
file (parameters ``plan_file`` and ``plan_hash``, :mod:`lss_ros.plan_source`),
shown as read-only parameters named by the law (``law``, and e.g.
``pd_consensus.last.kd``: :func:`law_parameters`). A law changes while the
run goes on through ``~/switch_law``. An assembly state whose plan hash is
not this node's makes it refuse to run (an error naming both hashes and the
file).
"""

from __future__ import annotations

from lss_msgs.msg import AssemblyState, ControlCommand, PlantStep
from lss_msgs.srv import SwitchControlLaw
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from lss_core import defaults
from lss_core.auth import NO_MAC
from lss_core.control.base import ControlLaw
from lss_core.control.registry import create_law
from lss_core.lockstep.controller_sync import LawSchedule, StepSynchroniser
from lss_core.processes.parent import parent_gone, watched_parent
from lss_core.resolved_plan import short
from lss_ros import message_auth, ros_graph, wire
from lss_ros.authentic_reader import AuthenticReader, message_check, plant_step_check
from lss_ros.command_paths import ControlTopicSink
from lss_ros.node_parameters import ParameterSpec, declare_parameters
from lss_ros.node_runtime import run_node
from lss_ros.parameter_services import ReadParameterService
from lss_ros.plan_source import PLAN_PARAMETERS, PLAN_TEXT, PlanCheck, node_plan
from lss_ros.stream_writer import StreamWriter


def controller_parameters() -> tuple:
    """The controller node's own parameters (its law's come from the plan: :func:`law_parameters`)."""
    return (
        *PLAN_PARAMETERS,
        PLAN_TEXT,
        ParameterSpec("substructure", 0, "1-based index of the substructure this node controls", low=1),
        ParameterSpec(
            "wait_for_readers",
            "",
            "comma-separated fully qualified node names (e.g. /lss/plant,/lss/recorder) that must read the control "
            "topic (a volatile stream) before its first command goes out; given up on after startup_timeout",
        ),
        ParameterSpec(
            "startup_timeout",
            defaults.CONTROLLER_STARTUP_TIMEOUT,
            "wall s to wait for the readers of wait_for_readers before the first command goes out anyway",
            low=1e-3,
        ),
    )


def law_parameters(law: ControlLaw) -> tuple:
    """Read-only parameters that show the plan's law: ``law`` (its name) and ``<law>.<parameter>`` for every
    parameter the law declares (``PARAMETERS``: description with unit, ``BOUNDS``), valued as ``law`` has them."""
    cls = type(law)
    specs = [
        ParameterSpec("law", law.name, f"the plan's control law ({cls.description or cls.name}); switch_law changes it")
    ]
    for name, (_, description) in cls.PARAMETERS.items():
        low, high = cls.bounds(name)
        specs.append(
            ParameterSpec(
                f"{law.name}.{name}", float(law.parameters[name]), f"{description} (the plan's)", low=low, high=high
            )
        )
    return tuple(specs)


class ControllerNode(Node):
    """Computes U_i for each step from the step's measurements of i and its neighbours.

    The node turns messages into calls on a :class:`StepSynchroniser` and a
    :class:`LawSchedule` and publishes what they produce.
    """

    def __init__(self, node_name: str = "controller", subscribe_measurements: bool = True, host=None, **kwargs) -> None:
        """``subscribe_measurements=False``: a host or container feeds :meth:`on_measurement` instead
        (one plant-step reader per process, shared by the controllers in it).

        ``host``: the :class:`controller_nodes.host.ControllerHost` that holds this node. A hosted node keeps
        what its users need (its name, its read-only parameters with the services ``ros2 param get``, ``list``
        and ``dump`` call (:mod:`lss_ros.parameter_services`), ``switch_law``, its control topic) and shares
        the rest with its host (each endpoint in a process costs every node created after it): the host's ``/parameter_events`` writer and its ``/rosout`` writer (the node logs
        as ``<host logger>.controller_<i>``), no ``get_type_description`` service, no assembly-state
        reader (the host reads the state once and hands it to :meth:`on_assembly_state`) and no parent
        watch of its own (the host's)."""
        self.host = host
        if host is not None:
            kwargs.setdefault("enable_rosout", False)
            kwargs["start_parameter_services"] = False  # the reading ones only, below
            overrides = list(kwargs.get("parameter_overrides") or [])
            if not any(p.name == "start_type_description_service" for p in overrides):
                overrides.append(Parameter("start_type_description_service", value=False))
            kwargs["parameter_overrides"] = overrides
        super().__init__(node_name, namespace=kwargs.pop("namespace", ros_graph.NAMESPACE), **kwargs)
        if host is not None:
            self._hosted_logger = host.get_logger().get_child(node_name)
        self.p = declare_parameters(self, controller_parameters())
        if host is not None:
            ReadParameterService(self, host.node_parameter_services)
        self.index = int(self.p["substructure"])
        if self.index < 1:
            raise ValueError(
                f"node {self.get_fully_qualified_name()}: parameter substructure must be set to a 1-based index"
            )
        self.signer = message_auth.node_signer(self.get_logger())
        #: Messages refused because their MAC is not the run's (a peer on the domain, not the run's plant/manager).
        self.rejected_unauthenticated = 0
        #: The run's resolved plan: the law and its parameters, the number of substructures.
        self.resolved = node_plan(self, self.p)
        plan = self.resolved.plan
        self.plan_check = PlanCheck(self.get_fully_qualified_name(), self.resolved)
        self.sync = StepSynchroniser(self.index, len(plan.stages))
        first = create_law(plan.controller.law, plan.controller.params)
        self._declare_law(first)
        self.laws = LawSchedule(first)
        self.create_service(
            SwitchControlLaw,
            "~/switch_law",
            message_auth.answering(self.signer, self._on_switch, ros_graph.switch_law_service(self.index)),
        )
        self.qos = ros_graph.qos_profiles()
        topic = ros_graph.control_topic(self.index)
        self.pub = StreamWriter(
            self,
            self.create_publisher(ControlCommand, topic, self.qos["control"]),
            topic,
            ros_graph.parse_node_names(self.p["wait_for_readers"]),
            self.p["startup_timeout"],
        )
        #: Where each command goes (lss_ros.command_paths), in order: a host puts its batch first, the run's
        #: container its in-process delivery last.
        self.topic_sink = ControlTopicSink(self.pub, self.signer)
        self.sinks = [self.topic_sink]
        # Until the readers match, a queued command may be what the plant waits for: look every 5 ms.
        self._gate_timer = None if self.pub.is_open else self.create_timer(0.005, self._open_stream)
        # Every run channel is read through an AuthenticReader: a forged sample is dropped, never kept in
        # the real one's place (lss_ros.authentic_reader).
        self.state_reader = (
            None
            if host is not None
            else AuthenticReader(
                self,
                AssemblyState,
                ros_graph.ASSEMBLY_STATE_TOPIC,
                self.qos["assembly_state_reader"],
                message_check(self.signer, AssemblyState),
                self._on_state,
                "assembly state",
                on_refused=self._count_refused,
            )
        )
        # A chain's neighbours are i-1 and i+1; all three measurements come in the plant's one step
        # message (the lockstep exchange, latched: a controller that starts late gets the current step).
        # Entities are never created inside callbacks (the EventsExecutor can deadlock on that).
        self.reads = self.sync.reads
        if subscribe_measurements:
            self.step_reader = AuthenticReader(
                self,
                PlantStep,
                ros_graph.PLANT_STEP_TOPIC,
                self.qos["plant_step_reader"],
                plant_step_check(self.signer),
                self.on_plant_step,
                "plant step",
                newest=lambda p: p.step,
                on_refused=self._count_refused,
            )
        if subscribe_measurements and self.state_reader is not None:
            self.state_reader.first.append(self.step_reader)  # a flood of forged states never delays a plant step
        # The assembly manager's controller processes exit with it (no orphans, even after its SIGKILL).
        self.parent = watched_parent() if host is None else None
        self.done = Future()  # completed when the node should exit
        if self.parent:
            self.create_timer(0.5, self._check_parent)
        waits = f"; its first command waits for {', '.join(self.pub.wait_for)}" if self.pub.wait_for else ""
        # A host says once per batch of nodes which it loaded (a line per node was 8 % of its start-up at N = 1000).
        log = self.get_logger().debug if host is not None else self.get_logger().info
        log(
            f"controller for substructure {self.index}: law {self.laws.law.name}, plan {plan.name} "
            f"(sha256 {short(self.resolved.sha256)}){waits}"
        )

    def get_logger(self):
        """The node's logger; a hosted node's is a child of its host's (it goes out on the host's /rosout)."""
        hosted = getattr(self, "_hosted_logger", None)
        return hosted if hosted is not None else super().get_logger()

    def create_publisher(self, msg_type, topic, *args, **kwargs):
        """A hosted node publishes its parameter events through its host's writer (the events name the node)."""
        host = getattr(self, "host", None)
        if host is not None and topic == "/parameter_events":
            return host.parameter_events_publisher()
        return super().create_publisher(msg_type, topic, *args, **kwargs)

    def _declare_law(self, law: ControlLaw) -> None:
        """Declare the plan's law as read-only parameters; an override of one (``-p last.kd:=...``) is an error:
        a law's parameters are the plan's."""
        specs = law_parameters(law)
        values = declare_parameters(self, specs)
        for spec in specs:
            if values[spec.name] != spec.default:
                raise ValueError(
                    f"node {self.get_fully_qualified_name()}: parameter {spec.name} = {values[spec.name]!r}: "
                    f"the law and its parameters are the plan's ({self.resolved.path}: {spec.default!r}); "
                    "change the plan, or switch_law while the run goes on"
                )

    def _open_stream(self) -> None:
        if self.pub.poll() and self._gate_timer is not None:
            self._gate_timer.cancel()
            self.destroy_timer(self._gate_timer)
            self._gate_timer = None

    @property
    def law(self):
        """The law in effect."""
        return self.laws.law

    def _check_parent(self) -> None:
        if parent_gone(self.parent):
            self.get_logger().warning(f"parent process {self.parent} is gone: exiting")
            if not self.done.done():
                self.done.set_result(0)

    def on_plant_step(self, p: wire.PlantStep) -> None:
        """The plant's (authentic, well-formed) step k: this node's own and neighbours' measurements."""
        for j in self.reads:
            if j <= p.stage:
                self.on_measurement(j, wire.measurement_in_step(p, j), checked=True)

    def _count_refused(self, n: int) -> None:
        """``n`` samples refused by a reader (it logs them)."""
        self.rejected_unauthenticated += n

    def _refuse(self, what: str) -> None:
        self.rejected_unauthenticated += 1
        if self.rejected_unauthenticated == 1:
            self.get_logger().warning(f"refused an unauthenticated {what} (counted from now on)")

    def _on_state(self, msg: AssemblyState) -> None:
        """An authentic assembly state (the reader checked its MAC): first its plan hash, then the structure."""
        self.on_assembly_state(
            msg.plan_hash, int(msg.stage), {int(s.index): [int(j) for j in s.neighbours] for s in msg.substructures}
        )

    def on_assembly_state(
        self, plan_hash: str, stage: int, substructures: dict, structure_checked: bool = False
    ) -> None:
        """An authentic assembly state: its plan hash, stage and ``substructures`` (1-based index -> its
        neighbours). ``structure_checked``: the host found its structure sound
        (:func:`~lss_core.lockstep.controller_sync.structure_problem`) once for all its controllers."""
        problem_hash = self.plan_check.problem(plan_hash)
        if problem_hash:
            self.get_logger().error(problem_hash)
            if not self.done.done():
                self.done.set_result(2)  # a process of its own exits; a hosted controller stops answering
        if self.plan_check.refused:
            return
        problem = self.sync.state_problem(stage, substructures, structure_checked)
        if problem is not None:
            self.get_logger().error(f"assembly state refused: {problem}")
            return
        ready, refused = self.sync.on_state(stage, substructures, structure_checked)
        if refused:
            self.get_logger().error(f"neighbours {refused} are not adjacent in the chain: ignored")
        self._answer(ready)

    def on_measurement(self, j: int, m: wire.Measurement, checked: bool = False) -> None:
        """A step-k measurement of substructure j (own or a neighbour's); ``checked``: its MAC was verified."""
        if m.substructure != j or not (checked or message_auth.wire_authentic(self.signer, m)):
            self._refuse("measurement")
            return
        self._answer(self.sync.on_measurement(j, m.step, m.y, m.ydot, m.stage, m.stamp_ns))

    def _answer(self, ready) -> None:
        if self.plan_check.refused:
            return  # another plan than the manager's: no command of this node enters the run
        for inputs in ready:
            law, switched = self.laws.law_for(inputs.step)
            if switched:
                self.get_logger().info(f"law {law.name} in effect from step {inputs.step}")
            u = float(law.compute(inputs.own, list(inputs.neighbours), inputs.position))
            cmd = wire.Command(inputs.stamp, self.index, inputs.step, u, law.name, NO_MAC)
            for sink in self.sinks:
                sink.send(cmd)

    def _on_switch(self, request, response):
        """Switch the law at a step boundary (in the manner of ros2_control's switch_controller).

        STRICT fails, changing nothing, on any error; BEST_EFFORT answers ok
        when the requested law and parameters are already in place. The new
        law computes every step from ``at_step`` on (0: the next step this
        node computes); ``effective_step`` reports that step.
        """
        strict = request.strictness == SwitchControlLaw.Request.STRICT
        response.ok, response.effective_step = False, 0
        refused = message_auth.request_refusal(self.signer, request, service=ros_graph.switch_law_service(self.index))
        if refused:
            response.message = refused
            return response
        if request.substructure not in (0, self.index):
            response.message = f"this is the controller of substructure {self.index}, not {request.substructure}"
            return response
        if len(request.param_names) != len(request.param_values):
            response.message = "param_names and param_values differ in length"
            return response
        try:
            law = create_law(request.law, dict(zip(request.param_names, request.param_values)))
        except ValueError as exc:
            response.message = str(exc)
            return response
        ok, at, message = self.laws.request(law, request.at_step, self.sync.answered + 1, strict)
        response.ok, response.effective_step = ok, at
        response.message = message
        if ok and self.laws.pending is not None and self.laws.pending[0] is law:  # installed, not already in place
            response.message = f"controller {self.index}: {message}"
            self.get_logger().info(response.message)
        return response


def main(args=None) -> int:
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    raise SystemExit(main())
