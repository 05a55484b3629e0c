"""What a distributed run's nodes are given: the resolved plan file, and how the run is carried out.

The plan enters a run through one door: ``lss run`` writes the validated,
resolved plan to ``DIR/plan.resolved.yaml`` with its sha256
(:mod:`lss_core.resolved_plan`), and every node reads the part it needs from
that file (node parameters ``plan_file`` and ``plan_hash``). The parameters
file ``DIR/params.yaml`` holds only that and how this run is carried out
(the deployment, the integration method, the timeout policy, where the
summary goes): no physics, no gains. Who must read the run from its first
step (the recorder, ``lss run``'s monitor) is the launch file's business
(its arguments ``record``, ``record_streams`` and ``watchers``:
:func:`launch_arguments`), so the same parameters file runs under the launch
file alone (``ros2 launch lss_msgs lss_run.launch.yaml params_file:=DIR/params.yaml``).
"""

from __future__ import annotations

from pathlib import Path

from lss_core import defaults
from lss_core.plan import Plan
from lss_core.resolved_plan import ResolvedPlan, write_resolved_plan


def _plan_parameters(resolved: ResolvedPlan) -> dict:
    return {"plan_file": str(resolved.path), "plan_hash": resolved.sha256}


def plant_parameters(
    resolved: ResolvedPlan,
    database: str = "",
    method: str = defaults.METHOD,
    mode: str = "lockstep",
    timeout_policy: str = defaults.TIMEOUT_POLICY,
    command_timeout: float = defaults.COMMAND_TIMEOUT,
    real_time_factor: float = 1.0,
    wait_for_readers: str = "",
    controllers_batched: bool = False,
) -> dict:
    """Parameters of ``/lss/plant`` for the run of ``resolved`` (its physics is the plan file's).

    ``wait_for_readers``: the nodes (comma-separated, fully qualified) besides the recorder that
    must read each new measurement topic before its first message (a test's collector).
    ``controllers_batched``: the controllers run in hosts, whose batches carry their commands (the plant
    reads no control topic until one times out).
    """
    return {
        **_plan_parameters(resolved),
        "database": str(database),
        "method": method,
        "mode": mode,
        "real_time_factor": float(real_time_factor),
        "t_end": 0.0,  # the manager ends the run (at the plan's t_end or after the last stage)
        "gate_on_manager": True,
        "timeout_policy": timeout_policy,
        "command_timeout": float(command_timeout),
        "wait_for_readers": str(wait_for_readers),
        "controllers_batched": bool(controllers_batched),
    }


def manager_parameters(
    resolved: ResolvedPlan,
    database: str = "",
    deploy: str = defaults.DEPLOYMENT,
    summary: str = "",
    respawn: bool = False,
    controller_log_dir: str = "",
    wait_for_readers: str = "",
    hosts: int = defaults.HOSTS,
    host_wait: float = defaults.HOST_WAIT,
) -> dict:
    """Parameters of ``/lss/assembly_manager`` (``hosts``: K of ``deploy: hosts``; ``host_wait``: of external;
    ``wait_for_readers``: nodes besides the recorder and the watchers that must read the run from step 0)."""
    return {
        **_plan_parameters(resolved),
        "database": str(database),
        "deploy": deploy,
        "hosts": int(hosts),
        "host_wait": float(host_wait),
        "summary": str(summary),
        "respawn": bool(respawn),
        "controller_log_dir": str(controller_log_dir),
        "wait_for_readers": str(wait_for_readers),
    }


def run_parameters(plan: Plan, args, database: str, out, summary_path) -> dict:
    """The parameters file of ``lss run`` (node -> parameters) for ``plan`` and the parsed options ``args``.

    Writes the resolved plan to ``out``/plan.resolved.yaml (the nodes' one source of the plan).
    ``out``: the run's directory (the controllers' logs go to ``out/controllers``). Who must read the
    run from step 0 (lss run's monitor, the recorder) is a launch argument (:func:`launch_arguments`),
    not in the file, so the file runs under the launch file alone.
    """
    from lss_ros import ros_graph

    resolved = write_resolved_plan(plan, out)
    manager = manager_parameters(
        resolved,
        database,
        args.deploy.name,
        str(summary_path),
        args.respawn or plan.controller.respawn,
        str(Path(out) / "controllers"),
        host_wait=float(args.host_wait),
    )
    if args.deploy.takes_hosts:
        manager["hosts"] = args.deploy.hosts  # the K of hosts:K
    return {
        ros_graph.node_fqn(ros_graph.PLANT_NODE): plant_parameters(
            resolved,
            database,
            args.method,
            "free_running" if args.free_running is not None else "lockstep",
            args.timeout_policy,
            args.command_timeout,
            args.free_running if args.free_running is not None else 1.0,
            # hosts:K, external (and composed, whose commands come in-process anyway): no control topic read.
            controllers_batched=not args.deploy.plant_reads_control_topics,
        ),
        ros_graph.node_fqn(ros_graph.MANAGER_NODE): manager,
    }


#: Wall s the launcher gives a run's process after SIGINT before SIGTERM (ros2 launch's default), and
#: after SIGTERM before SIGKILL. A node ends on its first signal in order (lss_ros.node_runtime) and
#: on a second one at once, so SIGTERM ends even a process blocked in Fast DDS; SIGKILL is the last
#: resort. With lss run's own budget (lss_cli.run_launcher.ENDING_BUDGET) a signal ends the graph
#: within 10 s whatever its processes do.
SIGTERM_TIMEOUT = 5.0
SIGKILL_TIMEOUT = 2.0


def launch_arguments(args, params_file, bag, monitor_node: str) -> list[str]:
    """The run's launch-file arguments (``NAME:=VALUE``) for the parsed options ``args``.

    ``monitor_node``: the node ``lss run`` watches the run with; it must read /diagnostics (volatile)
    from step 0 on, so the manager waits for it (``watchers``). The recorder is waited for when
    it records (``record``), its streams too with ``record_streams``.
    """
    from lss_cli.run_options import records_streams
    from lss_ros import ros_graph

    return [
        # The launcher's escalation of a process that does not end on SIGINT (lss_launch.supervisor).
        f"sigterm_timeout:={SIGTERM_TIMEOUT:g}",
        f"sigkill_timeout:={SIGKILL_TIMEOUT:g}",
        f"params_file:={params_file}",
        f"bag:={bag}",
        f"record:={'false' if args.no_record else 'true'}",
        f"record_streams:={'true' if records_streams(args) else 'false'}",
        f"watchers:={ros_graph.node_fqn(monitor_node)}",
    ]
