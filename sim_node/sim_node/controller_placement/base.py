"""The placement interface, its shared parts (the controller's parameters, starting a child process)
and the placement of no controller at all."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from rclpy.parameter import Parameter

from lss_core.processes.parent import exit_with_parent_environment
from lss_core.processes.supervision import ChildProcess, RestartPolicy, StopPolicy, stop_children
from lss_ros import ros_graph


class Placement:
    """Places no controller (``none``); the base of the others.

    ``manager``: the assembly manager node (its parameters ``p``, ``plan``,
    ``signer``, logger, and :meth:`control_readers`); ``deployment``: the
    run's :class:`lss_core.deployments.base.Deployment`.
    """

    def __init__(self, manager, deployment) -> None:
        self.manager = manager
        self.deployment = deployment
        #: The child processes this placement started, by key (supervised by tick, stopped by stop).
        self.processes: dict[object, ChildProcess] = {}

    def start(self, i: int) -> None:
        """Place substructure i's controller (at its stage's start, and again after it was lost)."""

    def tick(self) -> None:
        """From the manager's timer: supervise, load, look at the hosts."""

    #: Wall s (time.monotonic) when :meth:`controllers_up` last saw one more controller come up.
    last_up_at = -float("inf")

    def controllers_up(self, n: int) -> bool:
        """Whether the controllers of substructures 1..n are on the graph (True: this placement does not wait)."""
        return True

    def ready(self) -> bool:
        """Whether the run may start (False while waiting; a placement that gives up ends the run itself)."""
        return True

    def summary(self) -> dict:
        """The run summary's ``deploy`` and ``controller_hosts``."""
        return {"deploy": self.deployment.name, "controller_hosts": {}}

    def stop(self, grace: float) -> None:
        """SIGINT to every process this placement started; SIGKILL after ``grace`` wall s."""
        children = list(self.processes.values())
        for child in children:
            child.stop_policy = StopPolicy(sigterm_timeout=None, sigkill_timeout=grace)
        stop_children(children)
        self.processes.clear()

    # -- shared by the placements ----------------------------------------------------------
    def controller_parameters(self, i: int) -> list[Parameter]:
        """Controller i's node parameters: its substructure, the run's resolved plan (file and sha256: the law
        and its parameters are the plan's) and whom its first command waits for."""
        resolved = self.manager.resolved
        params = [
            Parameter("substructure", value=i),
            Parameter("plan_file", value=str(resolved.path)),
            Parameter("plan_hash", value=resolved.sha256),
        ]
        if self.deployment.discovers_hosts:
            # A host that announced itself may be on another machine, without the run directory: the plan goes
            # along (the signed load request carries it; the controller checks it against plan_hash).
            params.append(Parameter("plan_text", value=self.manager.plan_text))
        readers = self.manager.control_readers(i)
        if readers:
            params.append(Parameter("wait_for_readers", value=readers))
        return params

    def spawn(self, key, command: list[str], log_name: str) -> ChildProcess:
        """Start ``command`` as ``processes[key]``: it exits with this node (even after a SIGKILL of it), DDS on
        loopback by default, its output in ``controller_log_dir``/``log_name``; restarted with ``respawn``."""
        child = ChildProcess(command, restart=RestartPolicy(respawn=bool(self.manager.p["respawn"])))
        self.start_child(child, log_name)
        self.processes[key] = child
        return child

    def start_child(self, child: ChildProcess, log_name: str) -> None:
        """(Re)start ``child``, appending its output to ``log_name`` in ``controller_log_dir`` ('' = inherit)."""
        out = None
        log_dir = self.manager.p["controller_log_dir"]
        if log_dir:
            Path(log_dir).mkdir(parents=True, exist_ok=True)
            out = open(Path(log_dir) / log_name, "ab")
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

    @staticmethod
    def node_arguments(node_name: str, params: list[Parameter]) -> list[str]:
        """``--ros-args`` naming the node /lss/``node_name`` and setting ``params`` (strings quoted: YAML would
        read a law named off as false)."""
        args = ["--ros-args", "-r", f"__node:={node_name}", "-r", f"__ns:={ros_graph.NAMESPACE}"]
        for p in params:
            value = f"'{p.value}'" if isinstance(p.value, str) else str(p.value)
            args += ["-p", f"{p.name}:={value}"]
        return args
