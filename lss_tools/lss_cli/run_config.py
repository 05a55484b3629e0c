"""Node parameters of a distributed run, derived from an assembly plan.

One plan file configures a whole run: the plant takes the numerics and the
disturbance, the manager the stages and the controllers. ``lss run`` writes
these into a ROS 2 parameters file that the launch file passes to the
nodes (the same file works with ``ros2 launch``).
"""

from __future__ import annotations

import math

from lss_core import defaults
from lss_core.errors import InputError
from lss_core.plan import Plan


def plant_parameters(
    plan: Plan,
    database: str = "",
    method: str = defaults.METHOD,
    mode: str = "lockstep",
    timeout_policy: str = defaults.TIMEOUT_POLICY,
    command_timeout: float = defaults.COMMAND_TIMEOUT,
    real_time_factor: float = 1.0,
    wait_for_readers: str = "",
) -> dict:
    """Parameters of ``/lss/plant`` for ``plan``.

    ``wait_for_readers``: the nodes (comma-separated, fully qualified) that
    must read each new measurement topic before its first message (the
    recorder when it records the per-substructure streams).

    The plant takes one disturbance; a plan with more than one load is
    refused with an error naming the plan file.
    """
    if len(plan.loads) > 1:
        raise InputError(
            plan.source or plan.name,
            "plan.loads",
            len(plan.loads),
            "the distributed plant takes one disturbance load; merge them or run offline",
        )
    params = {
        "database": str(database),
        "h": float(plan.h),
        "rho_inf": float(plan.rho_inf),
        "mass": plan.mass,
        "method": method,
        "mode": mode,
        "real_time_factor": float(real_time_factor),
        "t_end": 0.0,  # the manager ends the run (at the plan's t_end or after the last stage)
        "expect_controllers": bool(plan.controller.enabled),
        "gate_on_manager": True,
        "timeout_policy": timeout_policy,
        "command_timeout": float(command_timeout),
        "u_max": float(plan.controller.u_max),
        "wait_for_readers": str(wait_for_readers),
    }
    for ld in plan.loads:
        params.update(
            {
                "disturbance.target": str(ld.target),
                "disturbance.frame": ld.frame,
                "disturbance.force": float(ld.force),
                "disturbance.start": float(ld.start),
                "disturbance.end": -1.0 if math.isinf(ld.end) else float(ld.end),
                "disturbance.each_stage": bool(ld.each_stage),
            }
        )
    return params


def manager_parameters(
    plan_ref: str,
    database: str = "",
    deploy: str = "process",
    summary: str = "",
    respawn: bool = False,
    controller_log_dir: str = "",
    wait_for_recorder: bool = False,
    wait_for_readers: str = "",
    hosts: int = defaults.HOSTS,
    record_streams: bool = False,
    host_wait: float = defaults.HOST_WAIT,
) -> dict:
    """Parameters of ``/lss/assembly_manager`` (``hosts``: K of ``deploy: hosts``; ``host_wait``: of external;
    ``record_streams``: the recorder records the per-substructure streams too)."""
    return {
        "plan": str(plan_ref),
        "database": str(database),
        "deploy": deploy,
        "hosts": int(hosts),
        "host_wait": float(host_wait),
        "summary": str(summary),
        "respawn": bool(respawn),
        "controller_log_dir": str(controller_log_dir),
        "wait_for_recorder": bool(wait_for_recorder),
        "record_streams": bool(record_streams),
        "wait_for_readers": str(wait_for_readers),
    }


def run_parameters(plan: Plan, args, database: str, plan_ref: str, out, summary_path, monitor_node: str) -> dict:
    """The parameters file of ``lss run`` (node -> parameters) for ``plan`` and the parsed options ``args``.

    ``plan_ref``: the plan as the manager reads it (a built-in name or a file); ``out``: the run's
    directory (the controllers' logs go to ``out/controllers``); ``monitor_node``: the node lss run
    watches the run with, which must read /diagnostics (volatile) from step 0 on.
    """
    from lss_cli.run_options import records_streams
    from lss_ros import ros_graph

    streams = records_streams(args)
    manager = manager_parameters(
        plan_ref,
        database,
        args.deploy.name,
        str(summary_path),
        args.respawn or plan.controller.respawn,
        str(out / "controllers"),
        wait_for_recorder=not args.no_record,
        record_streams=streams,
        wait_for_readers=ros_graph.node_fqn(monitor_node),
    )
    if args.deploy.takes_hosts:
        manager["hosts"] = args.deploy.hosts  # the K of hosts:K
    manager["host_wait"] = float(args.host_wait)
    return {
        ros_graph.node_fqn(ros_graph.PLANT_NODE): plant_parameters(
            plan,
            database,
            args.method,
            "free_running" if args.free_running is not None else "lockstep",
            args.timeout_policy,
            args.command_timeout,
            args.free_running if args.free_running is not None else 1.0,
            # The measurement topics are volatile: a recorder of the streams reads each new one before its first message.
            wait_for_readers=ros_graph.node_fqn(ros_graph.RECORDER_NODE) if streams else "",
        ),
        ros_graph.node_fqn(ros_graph.MANAGER_NODE): manager,
    }
