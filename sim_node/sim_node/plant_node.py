"""The plant node: the MDMA integrator on the ROS 2 graph.

Publishes ``/clock`` and, per substructure i, ``/lss/substructure_<i>/measurement``;
takes ``/lss/substructure_<i>/control``. In lockstep mode (the default) step
k is published, then the plant waits for the step-k command of every active
controller and the assembly manager's step-k ack before it advances with
those commands held over the step (docs/model.md section 6): a run is
deterministic and equals the offline closed loop. A command that does not
come within the timeout is replaced by the configured policy (hold the last,
zero, or abort), reported on ``/diagnostics``. In free-running mode the
plant steps on a wall-clock timer at a real-time factor with the latest
commands.

Services: ``/lss/plant/append_substructure`` (lss_msgs/srv/AppendSubstructure),
``/lss/plant/control`` (lss_msgs/srv/ManagerControl: start, pause, resume, stop).
"""

from __future__ import annotations

import math
import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from lss_msgs.msg import ControlCommand, PlantStep, StepAck, SubstructureMeasurement
from lss_msgs.srv import AppendSubstructure, ManagerControl
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from lss_core.dynamics.simulation import StructureSimulator
from lss_core.plan import LOAD_FRAMES, LOAD_TARGETS, LoadSpec, frame_forces_of_loads
from lss_ros import ros_graph
from lss_ros.node_parameters import ParameterSpec, declare_parameters
from lss_ros.node_runtime import run_node
from sim_node.visualization_markers import truss_marker_array_cdr

TIMEOUT_POLICIES = ("hold_last", "zero", "abort")
MODES = ("lockstep", "free_running")

PARAMETERS = (
    ParameterSpec("database", "", "substructure database path ('' = $LSS_DATABASE or the default path)"),
    ParameterSpec("h", 0.01, "time step, s", low=1e-6, high=1.0),
    ParameterSpec("rho_inf", 0.9, "generalized-alpha spectral radius at infinity", low=0.0, high=1.0),
    ParameterSpec("control_period", 0.0, "controller sample period, s; a multiple of h (0 = h)", low=0.0),
    ParameterSpec("t_end", 0.0, "end of the run, s (0 = until the assembly manager finishes it)", low=0.0),
    ParameterSpec("mass", "consistent", "element mass matrix", choices=("consistent", "lumped")),
    ParameterSpec(
        "method", "mdma", "dynamic model: mdma (blocks + multipliers) or tdma (merged)", choices=("mdma", "tdma")
    ),
    ParameterSpec(
        "mode", "lockstep", "lockstep (wait for every command) or free_running (wall-clock paced)", choices=MODES
    ),
    ParameterSpec("real_time_factor", 1.0, "free-running pace: simulated s per wall s", low=1e-3, high=1e4),
    ParameterSpec("expect_controllers", True, "wait for a controller command from every attached substructure"),
    ParameterSpec("gate_on_manager", True, "wait for the assembly manager's step ack before each step"),
    ParameterSpec(
        "command_timeout", 1.0, "wall s to wait for a step's command before the timeout policy applies", low=1e-3
    ),
    ParameterSpec(
        "startup_timeout", 30.0, "wall s to wait for the first command of a newly attached controller", low=1e-3
    ),
    ParameterSpec("timeout_policy", "hold_last", "what a missing command becomes", choices=TIMEOUT_POLICIES),
    ParameterSpec(
        "disturbance.target",
        "newest",
        "substructure(s) the disturbance acts on: every, newest, or a number",
        check=lambda v: (
            None
            if v in LOAD_TARGETS or v.isdigit()
            else f"disturbance.target = {v!r}: every, newest or a 1-based number"
        ),
    ),
    ParameterSpec("disturbance.frame", "tip", "frame the disturbance acts on", choices=LOAD_FRAMES),
    ParameterSpec("disturbance.force", 0.0, "disturbance z force, N (Eq. 25: 2.0)"),
    ParameterSpec("disturbance.start", 0.0, "disturbance window start, s", low=0.0),
    ParameterSpec("disturbance.end", -1.0, "disturbance window end, s, inclusive (-1 = never ends)", low=-1.0),
    ParameterSpec("disturbance.each_stage", False, "window measured from each stage's start (the assembly impact)"),
    ParameterSpec("status_period", 1.0, "wall s between /diagnostics status reports", low=0.01),
    ParameterSpec(
        "visualization_rate",
        10.0,
        "live 3-D view on /lss/visualization (MarkerArray), Hz of simulation time (0 = off)",
        low=0.0,
    ),
    ParameterSpec("visualization_exaggeration", 100.0, "displacement scale factor of the live 3-D view", low=0.0),
)


class PlantNode(Node):
    """Owns a :class:`StructureSimulator` and moves numbers between it and the graph."""

    def __init__(self, **kwargs) -> None:
        super().__init__(ros_graph.PLANT_NODE, namespace=ros_graph.NAMESPACE, **kwargs)
        self.p = declare_parameters(self, PARAMETERS)
        self.h = self.p["h"]
        period = self.p["control_period"] or self.h
        self.control_every = round(period / self.h)
        if self.control_every < 1 or abs(self.control_every * self.h - period) > 1e-9 * period:
            raise ValueError(
                f"node {self.get_fully_qualified_name()}: parameter control_period = {period!r}: must be a multiple of h = {self.h}"
            )
        self.loads = self._disturbance()
        self._db = None
        self.sim: StructureSimulator | None = None
        self.impacts: list[LoadSpec] = []
        self.pending: list[tuple] = []
        self.running = False
        self.run_started_wall = time.monotonic()
        self.run_started_step = 0
        self.step_walls: list[float] = []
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
        self.viz_pub = (
            self.create_publisher(MarkerArray, ros_graph.VISUALIZATION_TOPIC, qos["visualization"])
            if self.viz_every
            else None
        )
        self.meas_pubs: list = []
        self.cmd_subs: list = []
        self.create_subscription(StepAck, ros_graph.STEP_ACK_TOPIC, self._on_ack, qos["step_ack"])
        self.create_service(AppendSubstructure, ros_graph.APPEND_SERVICE, self._on_append)
        self.create_service(ManagerControl, ros_graph.PLANT_CONTROL_SERVICE, self._on_control)
        # Per-step lockstep state.
        self.u = np.zeros(0)  # U of the step being assembled, N
        self.u_last = np.zeros(0)
        self.have = np.zeros(0, dtype=bool)
        self.answered_once = np.zeros(0, dtype=bool)
        self.lost = np.zeros(0, dtype=bool)
        self.ack_step = -1
        self.finish_requested = False
        self.wait_started = 0.0
        self.counters: dict[str, int] = {
            "rejected_nonfinite": 0,
            "rejected_substructure": 0,
            "rejected_stale": 0,
            "rejected_future": 0,
            "timeouts": 0,
            "steps": 0,
        }
        self.last_status = time.monotonic()
        self._timer = self.create_timer(
            0.005 if self.p["mode"] == "lockstep" else self.h / self.p["real_time_factor"], self._on_timer
        )
        self.get_logger().info(
            f"plant ready: {self.p['mode']}, h = {self.h} s, rho_inf = {self.p['rho_inf']}, {self.p['method']}, "
            f"timeout {self.p['command_timeout']} s -> {self.p['timeout_policy']}"
        )

    # -- configuration ----------------------------------------------------------
    def _disturbance(self) -> list[LoadSpec]:
        force = self.p["disturbance.force"]
        if force == 0.0:
            return []
        target = self.p["disturbance.target"]
        end = self.p["disturbance.end"]
        return [
            LoadSpec(
                int(target) if target.isdigit() else target,
                self.p["disturbance.frame"],
                force,
                self.p["disturbance.start"],
                math.inf if end < 0 else end,
                self.p["disturbance.each_stage"],
            )
        ]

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
        try:
            model = self._models(request.type_name)
        except Exception as exc:  # an unknown type or a broken database: refuse, keep running
            response.ok, response.message = False, str(exc)
            return response
        impact = None
        if request.impact_force != 0.0:
            impact = LoadSpec("newest", "tip", float(request.impact_force), 0.0, float(request.impact_duration), True)
        if self.sim is None or not self.running:
            self._attach(model, impact)
            response.step = self.k
        else:
            self.pending.append((model, impact))
            response.step = self.k + 1
        response.ok = True
        response.stage = self.n + len(self.pending)
        response.message = f"{request.type_name} attached as substructure {response.stage} at step {response.step}"
        return response

    def _on_control(self, request, response):
        cmd = request.command
        response.ok = True
        if cmd == "start":
            if self.sim is None:
                response.ok, response.message = False, "nothing to simulate: append a substructure first"
            elif self.running:
                response.message = "already running"
            else:
                self.running = True
                self.run_started_wall = time.monotonic()
                self.run_started_step = self.k
                response.message = f"started at step {self.k}"
                self._publish_step()
        elif cmd == "pause":
            self.running = False
            response.message = f"paused at step {self.k}"
        elif cmd == "resume":
            if not self.running and self.sim is not None:
                self.running = True
                self._publish_step()
            response.message = f"running from step {self.k}"
        elif cmd == "stop":
            self._finish("stopped by request")
            response.message = f"stopped at step {self.k}"
        else:
            response.ok, response.message = False, f"unknown command {cmd!r} (start, pause, resume, stop)"
        return response

    # -- structure ----------------------------------------------------------------
    def _attach(self, model, impact) -> None:
        if self.sim is None:
            self.sim = StructureSimulator(model, self.h, self.p["rho_inf"], self.p["mass"], self.p["method"])
        else:
            self.sim.append(model)
        self.impacts.append(impact)
        i = self.n
        self.meas_pubs.append(
            self.create_publisher(SubstructureMeasurement, ros_graph.measurement_topic(i), self._qos["measurement"])
        )
        self.cmd_subs.append(
            self.create_subscription(
                ControlCommand,
                ros_graph.control_topic(i),
                lambda msg, i=i: self._on_command(i, msg),
                self._qos["control"],
            )
        )
        self.u = np.append(self.u, 0.0)
        self.u_last = np.append(self.u_last, 0.0)
        self.have = np.append(self.have, False)
        self.answered_once = np.append(self.answered_once, False)
        self.lost = np.append(self.lost, False)

    def _forces(self) -> np.ndarray:
        t = self.k * self.h
        forces = frame_forces_of_loads(self.loads, t, self.sim.attach_times, self.n)
        for i, impact in enumerate(self.impacts):
            if impact is not None and impact.start <= t - self.sim.attach_times[i] <= impact.end:
                forces[i, 1] += impact.force
        forces[:, 0] -= self.u
        return forces

    # -- the step cycle ------------------------------------------------------------
    def _stamp(self) -> Time:
        ns = round(self.k * self.h * 1e9)
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish_step(self) -> None:
        """Publish /clock and the measurements of step k, then wait for its commands."""
        stamp = self._stamp()
        k, n = self.k, self.n
        self.have[:] = False
        self.wait_started = time.monotonic()
        self.clock_pub.publish(Clock(clock=stamp))
        out = self.sim.outputs()
        step = PlantStep(
            step=k,
            stage=n,
            y=out.y.tolist(),
            ydot=out.ydot.tolist(),
            tip_z=out.tip_z.tolist(),
            u_applied=(self.u_last if k else np.zeros(n)).tolist(),
        )
        step.header.stamp = stamp
        self.step_pub.publish(step)
        for i in range(n):
            msg = SubstructureMeasurement()
            msg.header.stamp = stamp
            msg.stage, msg.substructure, msg.step = n, i + 1, k
            msg.y, msg.ydot, msg.tip_z, msg.tip_zdot = (
                float(out.y[i]),
                float(out.ydot[i]),
                float(out.tip_z[i]),
                float(out.tip_zdot[i]),
            )
            self.meas_pubs[i].publish(msg)
        if self.viz_every and k % self.viz_every == 0:
            # Published already serialized: 0.5 ms at N = 18 instead of 5.6 ms for the message object.
            self.viz_pub.publish(truss_marker_array_cdr(self.sim, self.p["visualization_exaggeration"], stamp))
        if not self.p["expect_controllers"] or k % self.control_every:
            self.have[:] = True
            if k % self.control_every:
                self.u[:] = self.u_last
        self._try_advance()

    def _on_command(self, i: int, msg: ControlCommand) -> None:
        idx = i - 1
        if msg.substructure != i:
            self.counters["rejected_substructure"] += 1
            return
        if not math.isfinite(msg.u):
            self.counters["rejected_nonfinite"] += 1
            return
        if self.p["mode"] == "free_running":
            if msg.step + 1 < self.k - self.control_every:
                self.counters["rejected_stale"] += 1
                return
            self.u[idx] = self.u_last[idx] = msg.u
            self.answered_once[idx] = True
            return
        if msg.step == self.k and self.k % self.control_every:
            return  # between control steps the last command is held
        if msg.step < self.k or (msg.step == self.k and self.have[idx]):
            self.counters["rejected_stale"] += 1
            return
        if msg.step > self.k:
            self.counters["rejected_future"] += 1
            return
        if not self.running or self.have[idx]:
            return
        self.u[idx] = msg.u
        self.have[idx] = True
        self.answered_once[idx] = True
        if self.lost[idx]:
            self.lost[idx] = False
            self._diagnose(DiagnosticStatus.OK, f"controller {i} answers again at step {self.k}")
            self.get_logger().info(f"controller {i} answers again at step {self.k}")
        self._try_advance()

    def _on_ack(self, msg: StepAck) -> None:
        if self.p["mode"] == "free_running":
            self.finish_requested = self.finish_requested or msg.finish  # not paced by acks
            return
        if msg.step == self.k:
            self.ack_step = msg.step
            self.finish_requested = self.finish_requested or msg.finish
            self._try_advance()

    def _try_advance(self) -> None:
        if not self.running or self.p["mode"] != "lockstep":
            return
        if not self.have.all():
            return
        if self.p["gate_on_manager"] and self.ack_step != self.k:
            return
        self._advance()

    def _advance(self) -> None:
        """Step k -> k+1 with the commands of step k, attach what is pending, publish k+1."""
        if self.finish_requested or (self.p["t_end"] > 0 and self.k * self.h >= self.p["t_end"] - 1e-9 * self.h):
            self._finish("end of run")
            return
        self.u_last[:] = self.u
        self.sim.step(self._forces())
        self.counters["steps"] += 1
        self.step_walls.append(time.monotonic())
        for model, impact in self.pending:
            self._attach(model, impact)
        self.pending.clear()
        self._publish_step()

    def _on_timer(self) -> None:
        now = time.monotonic()
        if now - self.last_status >= self.p["status_period"]:
            self.last_status = now
            level = DiagnosticStatus.WARN if self.lost.any() else DiagnosticStatus.OK
            self._diagnose(level, "running" if self.running else ("finished" if self.finished else "waiting"))
        if not self.running or self.sim is None:
            return
        if self.p["mode"] == "free_running":
            if self.finish_requested or (self.p["t_end"] > 0 and self.k * self.h >= self.p["t_end"]):
                self._finish("end of run")
                return
            self.sim.step(self._forces())
            for model, impact in self.pending:
                self._attach(model, impact)
            self.pending.clear()
            self._publish_step()
            return
        waited = now - self.wait_started
        missing = np.flatnonzero(~self.have)
        for idx in missing:
            limit = self.p["command_timeout"] if self.answered_once[idx] else self.p["startup_timeout"]
            if self.lost[idx]:
                limit = 0.0
            if waited < limit:
                continue
            self._apply_timeout(idx, waited)
        self._try_advance()

    def _apply_timeout(self, idx: int, waited: float) -> None:
        policy = self.p["timeout_policy"]
        self.counters["timeouts"] += 1
        i = idx + 1
        if not self.lost[idx]:
            self._diagnose(
                DiagnosticStatus.WARN if policy != "abort" else DiagnosticStatus.ERROR,
                f"no command from controller {i} for step {self.k} after {waited:.3f} s: {policy}",
            )
            self.get_logger().warning(
                f"no command from controller {i} for step {self.k} after {waited:.3f} s: {policy}"
            )
        if policy == "abort":
            self.exit_code = 3
            self._finish(f"aborted: controller {i} did not answer step {self.k}")
            return
        self.lost[idx] = True
        self.u[idx] = self.u_last[idx] if policy == "hold_last" else 0.0
        self.have[idx] = True

    def _finish(self, why: str) -> None:
        if self.finished:
            return
        self.running = False
        self.finished = True
        if not self.done.done():
            self.done.set_result(self.exit_code)
        self._diagnose(
            DiagnosticStatus.OK if self.exit_code == 0 else DiagnosticStatus.ERROR, f"{why} at step {self.k}"
        )
        self.get_logger().info(
            f"{why} at step {self.k} (t = {self.k * self.h:g} s), {self.n} substructures; "
            f"{self.steps_per_second():.0f} steps/s after start-up"
        )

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
            level=level, name=f"{ros_graph.NAMESPACE}/{ros_graph.PLANT_NODE}", message=message, hardware_id="lss_plant"
        )
        values = {"step": self.k, "t": self.k * self.h, "substructures": self.n, **self.counters}
        values["lost_controllers"] = ",".join(str(i + 1) for i in np.flatnonzero(self.lost)) or "-"
        st.values = [KeyValue(key=key, value=str(v)) for key, v in values.items()]
        arr.status = [st]
        self.diag_pub.publish(arr)


def main(args=None) -> int:
    return run_node(PlantNode, "plant", args, linger=0.5)


if __name__ == "__main__":
    raise SystemExit(main())
