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
