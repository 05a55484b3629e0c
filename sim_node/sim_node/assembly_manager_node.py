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

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from lss_msgs.msg import AssemblyState, PlantStep, StepAck, SubstructureInfo
from lss_msgs.srv import AppendSubstructure, ManagerControl, SwitchControlLaw
from rclpy.node import Node
from rclpy.task import Future

from controller_nodes.controller_node import EXIT_WITH_PARENT_ENV
from lss_core.assembly_schedule import AssemblySchedule
from lss_core.control.registry import law_params_text
from lss_core.plan import load_plan
from lss_ros import ros_graph
from lss_ros.node_parameters import ParameterSpec, declare_parameters
from lss_ros.node_runtime import run_node

DEPLOYMENTS = ("process", "composed", "none")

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
    ParameterSpec("startup_timeout", 60.0, "wall s to wait for the plant and the first controllers", low=0.1),
)


class AssemblyManagerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(ros_graph.MANAGER_NODE, namespace=ros_graph.NAMESPACE, **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        from lss_core.database import open_database

        self.db = open_database(self.p["database"] or None, create=True, readonly=True)
        self.plan = load_plan(self.p["plan"], sequences=self.db.sequence)
        self.lengths = {s.type_name: self.db.load_model(s.type_name).length for s in self.plan.stages}
        self.schedule = AssemblySchedule(self.plan)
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
        self.swaps_then = None
        self.swap_results: list[dict] = []
        self.types: list[str] = []
        self.attached_at: list[float] = []
        self.children: dict[int, subprocess.Popen] = {}
        self.started: set = set()
        self.pending_steps: dict[int, PlantStep] = {}  # steps received while busy with an append
        self.peak_u: dict[int, float] = {}
        self.peak_y: dict[int, float] = {}
        self.create_subscription(PlantStep, ros_graph.PLANT_STEP_TOPIC, self._on_step, self.qos["plant_step"])
        self.phase = "connecting"
        self.busy = False
        self.finished = False
        self.done = Future()  # completed when the run is over
        self.exit_code = 0
        self.t0_wall = time.monotonic()
        self.last_step = -1
        self.plant_missing_since: float | None = None
        self.timer = self.create_timer(0.01, self._tick)
        self.get_logger().info(
            f"plan {self.plan.name}: {len(self.plan.stages)} substructures, controllers "
            f"{'on (' + self.p['deploy'] + ')' if self.plan.controller.enabled else 'off'}"
        )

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
            f"law:='{c.law}'",
        ]  # quoted: YAML would read a law named off as false
        if c.params:
            args += ["-p", f"law_params:='{law_params_text(c.params)}'"]
        code = "import sys; from controller_nodes.controller_node import main; sys.exit(main())"
        return [sys.executable, "-c", code, *args]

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

    def stop_children(self, grace: float = 3.0) -> None:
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
        n = len(self.types)
        t = self.attached_at[-1] if self.attached_at else 0.0
        ns = round(t * 1e9)
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        msg.stage, msg.plan, msg.finished, msg.stage_started_at = n, self.plan.name, finished, t
        x = 0.0
        for i, name in enumerate(self.types, start=1):
            info = SubstructureInfo(index=i, type_name=name, x_offset=x, attached_at=self.attached_at[i - 1])
            info.neighbours = [j for j in (i - 1, i + 1) if 1 <= j <= n]
            msg.substructures.append(info)
            x += self.lengths[name]
        return msg

    def _append(self, names, t: float, then) -> None:
        """Ask the plant to attach ``names`` in order; then publish the state, start controllers, call ``then``."""
        names = list(names)
        if not names:
            self._start_new_controllers()
            then()
            return
        name = names.pop(0)
        req = AppendSubstructure.Request(type_name=name, impact_force=0.0, impact_duration=0.0)
        # The plan's loads (impacts included) are the plant's disturbance parameters.

        def done(future):
            res = future.result()
            if res is None or not res.ok:
                self.get_logger().error(f"plant refused {name}: {res.message if res else 'no response'}")
                self._end(1)
                return
            self.types.append(name)
            self.attached_at.append(t)
            self.state_pub.publish(self._state_msg())
            self._append(names, t, then)

        self.append_client.call_async(req).add_done_callback(done)

    def _start_new_controllers(self) -> None:
        """Start the controllers of every attached substructure that has none yet, all at once."""
        for i in range(1, len(self.types) + 1):
            if i not in self.started:
                self.started.add(i)
                self._start_controller(i)

    # -- the run ------------------------------------------------------------------------
    def _tick(self) -> None:
        self._check_children()
        self._send_ready_swaps()
        if self.phase == "running" and self.types:
            # The plant publishes every measurement topic; none left means it is gone.
            if self.count_publishers(ros_graph.measurement_topic(1)) == 0:
                self.plant_missing_since = self.plant_missing_since or time.monotonic()
                if time.monotonic() - self.plant_missing_since > 2.0:
                    self.get_logger().error("the plant is gone: ending the run")
                    self._end(1, self.last_step)
                    return
            else:
                self.plant_missing_since = None
        if self.phase == "connecting":
            if self.append_client.service_is_ready() and self.plant_client.service_is_ready():
                self.phase = "appending"
                self._append(self.schedule.initial_types(), 0.0, lambda: setattr(self, "phase", "waiting_controllers"))
            elif time.monotonic() - self.t0_wall > self.p["startup_timeout"]:
                self.get_logger().error("the plant's services did not appear")
                self._end(1)
        elif self.phase == "waiting_controllers":
            if self.ack_pub.get_subscription_count() >= 1:  # the plant reads the acks
                self.phase = "starting"
                start = lambda: self.plant_client.call_async(ManagerControl.Request(command="start")).add_done_callback(
                    self._started
                )
                self._send_swaps(0, start)

    def _started(self, future) -> None:
        res = future.result()
        if res is None or not res.ok:
            self.get_logger().error(f"plant did not start: {res.message if res else 'no response'}")
            self._end(1)
            return
        self.phase = "running"
        self.get_logger().info(f"run started: {res.message}")

    def _on_step(self, msg: PlantStep) -> None:
        if self.phase not in ("starting", "running") or msg.step <= self.last_step:
            return  # before the run, or history of the transient-local topic
        for i, (y, u) in enumerate(zip(msg.y, msg.u_applied), start=1):
            self.peak_y[i] = max(self.peak_y.get(i, 0.0), abs(y))
            self.peak_u[i] = max(self.peak_u.get(i, 0.0), abs(u))
        self.pending_steps[msg.step] = msg
        if not self.busy and msg.step == self.last_step + 1:
            self._decide(msg.step)

    def _decide(self, k: int) -> None:
        msg = self.pending_steps.pop(k)
        decision = self.schedule.after_step(k, np.asarray(msg.y))
        self.busy = True

        def ack():
            out = StepAck(step=k, finish=decision.finish)
            out.header.stamp = msg.header.stamp
            self.ack_pub.publish(out)
            self.last_step = k
            self.busy = False
            if decision.finish:
                self.state_pub.publish(self._state_msg(finished=True))
                self._end(0, k)
            elif k + 1 in self.pending_steps:
                self._decide(k + 1)

        if decision.append:
            self.get_logger().info(
                f"stage {len(self.types)} ended at t = {k * self.plan.h:g} s: appending {', '.join(decision.append)}"
            )
        self._append(decision.append, (k + 1) * self.plan.h, lambda: self._send_swaps(k + 1, ack))

    # -- scripted law swaps -----------------------------------------------------
    def _send_swaps(self, step: int, then) -> None:
        """Ask the controllers to switch laws from ``step`` on (swaps of the plan due then); then ``then()``.

        Called before the ack of step-1 (or before the start for step 0), so
        no controller has computed ``step`` yet: the swap is exact.
        """
        due = [sw for sw in self.plan.swaps if sw.step(self.plan.h) == step] if self.plan.controller.enabled else []
        if not due:
            then()
            return
        self.swap_queue.extend((sw, step) for sw in due)
        self.swaps_then = then
        self._send_ready_swaps()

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
        if not self.swap_queue and self.swaps_in_flight == 0 and self.swaps_then is not None:
            then, self.swaps_then = self.swaps_then, None
            then()

    def _on_control(self, request, response):
        if request.command == "stop":
            response.ok, response.message = True, "stopping"
            self.plant_client.call_async(ManagerControl.Request(command="stop"))
            self._end(0, self.last_step)
        elif request.command in ("pause", "resume"):
            self.plant_client.call_async(ManagerControl.Request(command=request.command))
            response.ok, response.message = True, f"{request.command} sent to the plant"
        else:
            response.ok, response.message = False, f"unknown command {request.command!r} (stop, pause, resume)"
        return response

    def summary(self, last_step: int | None = None) -> dict:
        h = self.plan.h
        return {
            "plan": self.plan.name,
            "stages": len(self.types),
            "types": self.types,
            "stage_start_times_s": self.attached_at,
            "settling_times_s": [None if math.isnan(s) else s for s in self.schedule.settling_time],
            "peak_control_force_n": max(self.peak_u.values(), default=0.0),
            "peak_control_force_per_substructure_n": {str(k): v for k, v in sorted(self.peak_u.items())},
            "peak_y_m": max(self.peak_y.values(), default=0.0),
            "steps": None if last_step is None else last_step + 1,
            "t_end_s": None if last_step is None else last_step * h,
            "h_s": h,
            "wall_time_s": time.monotonic() - self.t0_wall,
            "deploy": self.p["deploy"],
            "swaps": self.swap_results,
        }

    def _end(self, code: int, last_step: int | None = None) -> None:
        if self.finished:
            return
        self.finished = True
        self.exit_code = code
        if self.p["summary"]:
            path = Path(self.p["summary"])
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            tmp.write_text(json.dumps(self.summary(last_step), indent=2) + "\n")
            tmp.replace(path)
        self.get_logger().info(f"run finished with code {code}")
        if not self.done.done():
            self.done.set_result(code)


def main(args=None) -> int:
    return run_node(AssemblyManagerNode, "assembly_manager", args, linger=1.0)


if __name__ == "__main__":
    raise SystemExit(main())
