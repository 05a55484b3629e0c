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
import signal
import subprocess
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from lss_msgs.msg import AssemblyState, PlantStep, StepAck, SubstructureInfo
from lss_msgs.srv import AppendSubstructure, ManagerControl, SwitchControlLaw
from rclpy.node import Node
from rclpy.task import Future

from controller_nodes.controller_node import EXIT_WITH_PARENT_ENV
from lss_core import defaults
from lss_core.control.registry import law_params_text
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
from lss_core.plan import load_plan
from lss_ros import message_auth, ros_graph
from lss_ros.node_parameters import ParameterSpec, declare_parameters
from lss_ros.node_runtime import run_node

DEPLOYMENTS = ("process", "composed", "none")
#: Wall s without a word from the plant (a step or its /diagnostics status, sent every second even
#: while it waits) after which a running plant is taken for dead and the run ends.
PLANT_SILENCE = 2.0

PARAMETERS = (
    ParameterSpec("plan", "c5", "assembly plan: a built-in name (c5, c10, assembly10, ...) or a plan YAML file"),
    ParameterSpec("database", "", "substructure database path ('' = $LSS_DATABASE or the default path)"),
    ParameterSpec(
        "deploy",
        "process",
        "controllers: one process each (process), hosted by a container (composed), or none",
        choices=DEPLOYMENTS,
    ),
    ParameterSpec("respawn", False, "restart a controller process that exits during the run"),
    ParameterSpec("summary", "", "write the run summary (JSON) to this file at the end ('' = none)"),
    ParameterSpec("controller_log_dir", "", "directory for the controller processes' output ('' = inherit)"),
    ParameterSpec(
        "wait_for_recorder",
        False,
        "start only when the recorder reads the assembly state, and step only when it reads every topic of step 0",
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
        self.swap_queue: list[tuple] = []  # (swap, step) waiting for the controller's service
        self.swaps_in_flight = 0
        self.swap_results: list[dict] = []
        self.children: dict[int, subprocess.Popen] = {}
        self.create_subscription(PlantStep, ros_graph.PLANT_STEP_TOPIC, self._on_step, self.qos["plant_step"])
        self.done = Future()  # completed when the run is over
        self.exit_code = 0
        self.t0_wall = time.monotonic()
        self.plant_heard = time.monotonic()
        self.plant_status: dict[str, str] = {}  # the plant's last /diagnostics values (its counters)
        self.create_subscription(
            DiagnosticArray, ros_graph.DIAGNOSTICS_TOPIC, self._on_diagnostics, self.qos["diagnostics"]
        )
        self.timer = self.create_timer(0.01, self._tick)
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
                out = StepAck(step=action.step, finish=action.finish)
                if action.stamp is not None:
                    out.header.stamp = action.stamp
                self.ack_pub.publish(message_auth.sign(self.signer, out))
            elif isinstance(action, EndRun):
                self._end(action)
            elif isinstance(action, Log):
                getattr(self.get_logger(), action.level)(action.text)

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
        return [sys.executable, "-m", "controller_nodes.controller_node", *args]

    def _start_controller(self, i: int) -> None:
        if not self.plan.controller.enabled or self.p["deploy"] != "process":
            return
        out = None
        if self.p["controller_log_dir"]:
            Path(self.p["controller_log_dir"]).mkdir(parents=True, exist_ok=True)
            out = open(Path(self.p["controller_log_dir"]) / f"controller_{i}.log", "ab")
        env = {
            **os.environ,
            "ROS_AUTOMATIC_DISCOVERY_RANGE": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
            EXIT_WITH_PARENT_ENV: str(os.getpid()),
        }
        self.children[i] = subprocess.Popen(
            self._controller_command(i), env=env, stdout=out, stderr=subprocess.STDOUT if out else None
        )
        if out is not None:
            out.close()  # the child has its own copy
        self.get_logger().info(f"started controller {i} (pid {self.children[i].pid})")

    def _check_children(self) -> None:
        for i, proc in list(self.children.items()):
            code = proc.poll()
            if code is None:
                continue
            self.get_logger().warning(f"controller {i} exited with code {code}")
            del self.children[i]
            if self.p["respawn"] and not self.finished:
                self._start_controller(i)

    def on_shutdown(self) -> None:
        self.stop_children()

    def stop_children(self, grace: float = 5.0) -> None:
        """SIGINT to every controller process; SIGKILL after ``grace`` wall s (more than a node's ACK_WAIT)."""
        for proc in self.children.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        end = time.monotonic() + grace
        for proc in self.children.values():
            try:
                proc.wait(max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.children.clear()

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
        self._check_children()
        self._send_ready_swaps()
        state = self.run.state
        if state is RunState.RUNNING and self.run.types:
            # The plant publishes every measurement topic; none left means it is gone.
            # The plant steps, or reports its status every second while it waits: silence means it is
            # gone (SIGKILL, a crash) long before DDS notices its participant's lease has expired.
            if time.monotonic() - self.plant_heard > PLANT_SILENCE:
                self._do(self.run.plant_gone())
        elif state is RunState.CONNECTING:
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
        return topics + [ros_graph.measurement_topic(i) for i in range(1, n + 1)]

    def _recorder_reads(self, topics) -> bool:
        """Whether the readers the run waits for subscribe to ``topics``.

        The recorder (``/lss/recorder``, when ``wait_for_recorder``) must read
        all of them; each node of ``wait_for_readers`` the assembly state and
        the measurement topics among them.
        """
        wanted = {}
        if self.p["wait_for_recorder"]:
            wanted[ros_graph.node_fqn(ros_graph.RECORDER_NODE)] = list(topics)
        for name in filter(None, (x.strip() for x in self.p["wait_for_readers"].split(","))):
            reads = self._subscribed_topics(name)
            if reads is None or ros_graph.ASSEMBLY_STATE_TOPIC not in reads:
                return False
            wanted[name] = [t for t in [*topics, ros_graph.DIAGNOSTICS_TOPIC] if t in reads]
        for name, needed in wanted.items():
            for topic in needed:
                readers = self.get_subscriptions_info_by_topic(topic)
                if not any(f"{r.node_namespace.rstrip('/')}/{r.node_name}" == name for r in readers):
                    return False
        return True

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

    def _on_step(self, msg: PlantStep) -> None:
        self.plant_heard = time.monotonic()
        if not message_auth.authentic(self.signer, msg):
            self.rejected_unauthenticated += 1
            return
        self._do(self.run.step(msg.step, msg.y, msg.u_applied, msg.header.stamp))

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
        if not message_auth.authentic(self.signer, request):
            response.ok, response.message = False, "refused: the request is not signed with the run's key"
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
            "deploy": self.p["deploy"],
            "swaps": self.swap_results,
            "plant_status": self.plant_status,
        }

    def _end(self, action: EndRun) -> None:
        self.exit_code = action.code
        if action.code:
            self.get_logger().error(f"{action.reason}: ending the run")
        if self.p["summary"]:
            write_json_atomically(Path(self.p["summary"]), self.summary())
        self.get_logger().info(f"run finished with code {action.code}")
        if not self.done.done():
            self.done.set_result(action.code)


def main(args=None) -> int:
    return run_node(AssemblyManagerNode, "assembly_manager", args, linger=1.0)


if __name__ == "__main__":
    raise SystemExit(main())
