"""The assembly manager: follows an assembly plan and grows the structure.

It appends the plan's first substructures through the plant's
``append_substructure`` service, places a controller for each as the run's
deployment says (:mod:`lss_core.deployments`, carried out by
:mod:`sim_node.controller_placement`), publishes the latched
``/lss/assembly_state`` and starts the plant. Every step it reads the
measurements, lets :class:`AssemblySchedule` decide (the same decisions as
the offline loop), asks the plant to append the next substructure at the
step boundary when a stage ends, and acknowledges the step on
``/lss/assembly_manager/step_ack``; the plant does not advance before the
ack, and not past an append before the new controller answers. After the
last stage it ends the run and writes a summary. Its plan is the run's
resolved plan file (``plan_file``, ``plan_hash``: :mod:`lss_ros.plan_source`),
whose hash every assembly state carries so that the other nodes can check
they run the same plan. The readers the run waits
for (the recorder, ``wait_for_readers``) are :mod:`sim_node.run_readers`'.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from lss_msgs.msg import AssemblyState, PlantStep, StepAck, SubstructureInfo
from lss_msgs.srv import AppendSubstructure, ManagerControl, SwitchControlLaw
from rclpy.node import Node
from rclpy.task import Future

from lss_core import defaults
from lss_core.auth import NO_MAC
from lss_core.deployments.registry import deployment, deployment_class, registered_deployments
from lss_core.durable_files import write_json_atomically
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
from lss_core.resolved_plan import short
from lss_ros import message_auth, ros_graph, state_bytes, wire
from lss_ros.authentic_reader import AuthenticReader, plant_step_check
from lss_ros.node_parameters import ParameterSpec, declare_parameters
from lss_ros.node_runtime import FAILED_ACK_WAIT, run_node
from lss_ros.plan_source import PLAN_PARAMETERS, node_plan
from sim_node.controller_placement import make_placement
from sim_node.resent_request import ResentRequest
from sim_node.run_readers import RunReaders

#: Wall s a failed run gives its controller processes after SIGINT before SIGKILL.
FAILED_RUN_GRACE = FAILED_ACK_WAIT + 0.2
#: Wall s without a word from the plant (a step or its /diagnostics status, sent every second even
#: while it waits) after which a running plant is taken for dead and the run ends.
PLANT_SILENCE = 2.0
#: Wall s between two runs of the manager's own loop (acks held, loads, swaps, the plant's silence).
TICK_PERIOD = 0.01

PARAMETERS = (
    *PLAN_PARAMETERS,
    ParameterSpec("database", "", "substructure database path ('' = $LSS_DATABASE or the default path)"),
    ParameterSpec(
        "deploy",
        defaults.DEPLOYMENT,
        "where the controllers run (lss_core.deployments): "
        + "; ".join(f"{name}: {deployment_class(name).description}" for name in registered_deployments()),
        choices=tuple(registered_deployments()),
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
        "watchers",
        "",
        "more nodes that must read /diagnostics (and every topic of step 0 they subscribe to) before the run "
        "steps, from the launch file's argument watchers (lss run names its monitor, /lss/lss_run_monitor; a "
        "parameters file does not; none = nobody)",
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
        #: The run's resolved plan (path, sha256, plan): its hash goes out in every assembly state.
        self.resolved = node_plan(self, self.p)
        self.plan = self.resolved.plan
        #: The file's text, which the controllers of hosts that announce themselves get in their load request.
        self.plan_text = self.resolved.data.decode("utf-8")
        self.lengths = {s.type_name: self.db.load_model(s.type_name).length for s in self.plan.stages}
        self.run = RunStateMachine(self.plan)
        self.signer = message_auth.node_signer(self.get_logger())
        #: Forged messages and requests this node refused, by channel in words (its summary's ``refused_by_manager``).
        self.refused: Counter[str] = Counter()
        self.qos = ros_graph.qos_profiles()
        self.state_pub = self.create_publisher(
            AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, self.qos["assembly_state"]
        )
        self.ack_pub = self.create_publisher(StepAck, ros_graph.STEP_ACK_TOPIC, self.qos["step_ack"])
        self.append_client = self.create_client(AppendSubstructure, ros_graph.APPEND_SERVICE)
        #: The requests to the plant not yet answered (asked again until they are).
        self.asks: list[ResentRequest] = []
        self.plant_client = self.create_client(ManagerControl, ros_graph.PLANT_CONTROL_SERVICE)
        self.create_service(
            ManagerControl,
            ros_graph.MANAGER_CONTROL_SERVICE,
            message_auth.answering(self.signer, self._on_control, ros_graph.MANAGER_CONTROL_SERVICE),
        )
        # Clients of the switch service of each controller the plan's swaps name, created up front (never inside
        # a callback); none for the others (at N = 1000, 1000 clients were 2000 endpoints to discover).
        self.switch_clients = {
            i: self.create_client(SwitchControlLaw, ros_graph.switch_law_service(i))
            for i in sorted({sw.substructure for sw in self.plan.swaps})
        }
        self.deployment = deployment(self.p["deploy"], self.p["hosts"])
        self.readers = RunReaders(self, self.deployment, self._send_ack)
        self.swap_queue: list[tuple] = []  # (swap, step) waiting for the controller's service
        self.swaps_in_flight = 0
        self.swap_results: list[dict] = []
        self.placement = make_placement(self, self.deployment)
        # The run's plant steps, their y and U as arrays over the received bytes (22 instead of 118 us at N = 1000).
        self._plant_step = plant_step_check(self.signer, decode=wire.decode_plant_step_arrays)
        # Every waiting sample is taken at once and the forged ones dropped (a flood of forged steps, one
        # per callback, kept the real step waiting behind thousands: the run stepped 6 times in a 20 s flood).
        self.step_reader = AuthenticReader(
            self,
            PlantStep,
            ros_graph.PLANT_STEP_TOPIC,
            self.qos["plant_step_reader"],
            self._plant_step,
            self._on_step,
            "plant step",
            on_refused=self._refused_steps,
        )
        self.done = Future()  # completed when the run is over
        self.exit_code = 0
        self.t0_wall = time.monotonic()
        self.t0_epoch = time.time()
        self.step0_wall: float | None = None  # time.time() when the plant published step 0
        #: time.time() when the plant's step 1 came: step 0 done with every controller's command and the ack.
        self.lockstep_wall: float | None = None
        self.plant_heard = time.monotonic()
        self.plant_status: dict[str, str] = {}  # the plant's last /diagnostics values (its counters)
        self.diagnostics_reader = message_auth.DiagnosticsReader(self.signer)
        self.create_subscription(
            DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, self._on_diagnostics, self.qos["diagnostics"]
        )
        self.last_tick = time.monotonic()
        self.timer = self.create_timer(TICK_PERIOD, self._tick)
        self.get_logger().info(
            f"plan {self.plan.name} (sha256 {short(self.resolved.sha256)}, {self.resolved.path}): "
            f"{len(self.plan.stages)} substructures, controllers "
            f"{'on (' + self.p['deploy'] + ')' if self.plan.controller.enabled else 'off'}"
        )

    @property
    def finished(self) -> bool:
        return self.run.state is RunState.FINISHED

    # -- carrying out the run's actions ---------------------------------------------
    def _do(self, actions) -> None:
        for action in actions:
            if isinstance(action, AppendType):
                stage = len(self.run.types) + 1  # the stage it makes: a repeat is the same append

                def append(name=action.type_name, stage=stage):
                    return message_auth.sign(self.signer, AppendSubstructure.Request(type_name=name, stage=stage))

                what = f"the append of stage {stage} ({action.type_name})"
                self.asks.append(
                    ResentRequest(
                        self, self.append_client, append, self._append_answered, what, on_forged=self.forged_answer
                    )
                )
            elif isinstance(action, PublishState):
                self._publish_state(action.finished)
            elif isinstance(action, StartControllers):
                for i in action.substructures:
                    self.placement.start(i)
            elif isinstance(action, SendSwaps):
                self.swap_queue.extend((sw, action.step) for sw in action.swaps)
                self._send_ready_swaps()
            elif isinstance(action, StartPlant):

                def start():
                    request = ManagerControl.Request(command="start")
                    return message_auth.sign(self.signer, request, ros_graph.PLANT_CONTROL_SERVICE)

                self.asks.append(
                    ResentRequest(
                        self,
                        self.plant_client,
                        start,
                        self._plant_started,
                        "the plant's start",
                        on_forged=self.forged_answer,
                    )
                )
            elif isinstance(action, Ack):
                self.readers.ack(action)
            elif isinstance(action, EndRun):
                self._end(action)
            elif isinstance(action, Log):
                getattr(self.get_logger(), action.level)(action.text)

    def _send_ack(self, action: Ack) -> None:
        out = wire.Ack(action.stamp or 0, action.step, action.finish, NO_MAC)
        self.ack_pub.publish(message_auth.signed_encoded(self.signer, out))

    def control_readers(self, i: int) -> str:
        """The nodes controller i's first command waits for (:meth:`RunReaders.control_readers`)."""
        return self.readers.control_readers(i)

    def startup_failed(self, reason: str) -> None:
        """The run cannot start (a placement gave up waiting): it ends with ``reason``."""
        self._do(self.run.startup_failed(reason))

    def _append_answered(self, res) -> None:
        self._do(self.run.append_done(bool(res.ok), res.message))

    def _plant_started(self, res) -> None:
        self._do(self.run.plant_started(bool(res.ok), res.message))

    def on_shutdown(self) -> None:
        # A failed run (the plant gone) does not wait for its controllers: each would wait ACK_WAIT
        # for the dead plant to acknowledge its last command, and they have nothing left to save.
        failed = self.done.done() and int(self.done.result() or 0) != 0
        self.placement.stop(grace=FAILED_RUN_GRACE if failed else 5.0)

    # -- structure ------------------------------------------------------------------
    def _publish_state(self, finished: bool) -> None:
        """Publish the signed assembly state, as the bytes its MAC covers (state_bytes.state_encoded): its readers
        check them before decoding, so a flood of forged states costs them a MAC each, not a decoding."""
        msg = message_auth.sign(self.signer, self._state_msg(finished))
        data = state_bytes.state_encoded(msg) if self.signer.enabled else None
        self.state_pub.publish(msg if data is None else data)

    def _state_msg(self, finished: bool = False) -> AssemblyState:
        msg = AssemblyState()
        types, attached_at = self.run.types, self.run.attached_at
        n = len(types)
        t = attached_at[-1] if attached_at else 0.0
        ns = round(t * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        msg.stage, msg.plan, msg.finished, msg.stage_started_at = n, self.plan.name, finished, t
        msg.plan_hash = self.resolved.sha256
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
        if self.asks:
            for ask in self.asks:
                ask.tick()
            self.asks = [ask for ask in self.asks if not ask.answered]
        self.placement.tick()
        self._send_ready_swaps()
        self.readers.release()
        state = self.run.state
        if state is RunState.RUNNING and self.run.types:
            # The plant publishes every measurement topic; none left means it is gone.
            # The plant steps, or reports its status every second while it waits: silence means it is
            # gone (SIGKILL, a crash) long before DDS notices its participant's lease has expired.
            if time.monotonic() - self.plant_heard > PLANT_SILENCE:
                self._do(self.run.plant_gone())
        elif state is RunState.CONNECTING:
            if not self.placement.ready():
                return
            services = self.append_client.service_is_ready() and self.plant_client.service_is_ready()
            if services and self.readers.read([ros_graph.ASSEMBLY_STATE_TOPIC]):
                self._do(self.run.services_ready())
            elif time.monotonic() - self.t0_wall > self.p["startup_timeout"]:
                self._do(self.run.startup_expired("the plant's services" if not services else "the recorder"))
        elif state is RunState.WAITING_CONTROLLERS:
            # The plant reads the acks, and the recorder (when recording) every topic of step 0, so that
            # volatile topics (/clock, the live view) and the latched state are recorded from the start.
            # A host's controllers are all up first (their control topics on the graph): the plant's step 0
            # then finds every one ready, instead of its start-up timeout running out while hundreds are
            # still being created. The start-up timeout counts from the last controller that came up.
            up = self.placement.controllers_up(len(self.run.types))
            if (
                up
                and self.ack_pub.get_subscription_count() >= 1
                and self.readers.read(self.readers.step0_topics(len(self.run.types)))
            ):
                self._do(self.run.plant_reads_acks())
            elif time.monotonic() - max(self.t0_wall, self.placement.last_up_at) > self.p["startup_timeout"]:
                what = "the recorder's subscriptions" if up else "the controllers"
                self._do(self.run.startup_expired(what))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for st in self.diagnostics_reader.statuses(msg):
            if st.name == ros_graph.node_fqn(ros_graph.PLANT_NODE):
                self.plant_heard = time.monotonic()
                self.plant_status = {kv.key: kv.value for kv in st.values}
                if st.message.startswith("refused:"):
                    # The plant will not run this plan (another plan file than this node's): the run cannot start.
                    self._do(self.run.startup_failed(f"the plant {st.message}"))
                if st.message.startswith("stopped by request") and self.run.state is RunState.RUNNING:
                    # The plant itself was told to stop (lss run's operator, ros2 service call): the run
                    # ends as stopped, not as a plant gone silent.
                    self._do(self.run.stop_requested())

    def _refused_steps(self, n: int) -> None:
        self.refused["plant steps"] += n

    def _on_step(self, msg) -> None:
        """The plant's authentic step k (:func:`lss_ros.wire.decode_plant_step_arrays`): the schedule decides,
        then the ack goes out."""
        self.plant_heard = time.monotonic()
        if msg.step == 0 and self.step0_wall is None:
            self.step0_wall = time.time()
        if msg.step >= 1 and self.lockstep_wall is None:
            self.lockstep_wall = time.time()
        self.readers.stage_grew(msg.stage)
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
            message_auth.call_async(
                self.signer, client, req, logger=self.get_logger(), on_forged=self.forged_answer
            ).add_done_callback(lambda fut, sw=sw, step=step: self._swap_done(fut, sw, step))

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
        req = message_auth.sign(self.signer, ManagerControl.Request(command=command), ros_graph.PLANT_CONTROL_SERVICE)
        message_auth.call_async(
            self.signer, self.plant_client, req, logger=self.get_logger(), on_forged=self.forged_answer
        )

    def forged_answer(self) -> None:
        """An answer to one of this node's requests dropped as not the run's (a rogue server of the service)."""
        self.refused["answers to its requests"] += 1

    def _on_control(self, request, response):
        refused = message_auth.request_refusal(self.signer, request, service=ros_graph.MANAGER_CONTROL_SERVICE)
        if refused:
            self.refused["requests to its control service"] += 1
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
            **self.placement.summary(),  # deploy, controller_hosts
            "step0_wall_time": self.step0_wall,
            "lockstep_wall_time": self.lockstep_wall,
            # Start-up ends when the plant steps with every controller (its step 1: step 0 complete).
            "startup_s": None if self.lockstep_wall is None else self.lockstep_wall - self.t0_epoch,
            "swaps": self.swap_results,
            "plant_status": self.plant_status,
            "end_code": self.exit_code,
            "end_reason": getattr(self, "end_reason", None),
            "plan_file": str(self.resolved.path),
            "plan_sha256": self.resolved.sha256,
            "refused_by_manager": dict(sorted(self.refused.items())),
        }

    def _end(self, action: EndRun) -> None:
        self.exit_code = action.code
        self.end_reason = action.reason
        if action.code:
            self.get_logger().error(f"{action.reason}: ending the run")
            # The end of a plan publishes its finished state; a failed run says so too, so that controller
            # hosts started for it (lss host) exit instead of waiting for a run that is over.
            self._publish_state(finished=True)
        if self.p["summary"]:
            write_json_atomically(Path(self.p["summary"]), self.summary())
        self.get_logger().info(f"run finished with code {action.code}")
        if not self.done.done():
            self.done.set_result(action.code)


def main(args=None) -> int:
    return run_node(AssemblyManagerNode, "assembly_manager", args, linger=1.0)


if __name__ == "__main__":
    raise SystemExit(main())
