"""``lss run``: the main job, a distributed run recorded to a bag.

Checks every option (:mod:`lss_cli.run_options`), the plan, the output
directory and what the run needs (disk, memory, DDS participants:
:mod:`lss_cli.run_preflight`) before anything starts; writes the nodes'
parameters from the plan (:mod:`lss_cli.run_config`), runs the deployment's
launch file (``msgs_config/launch/lss_run*.launch.yaml``) with ``lss launch``
(:mod:`lss_cli.run_launcher`, which relays the signals that end lss run),
shows a one-line live progress display on a terminal
(:mod:`lss_cli.run_monitor`) and prints a summary at the end that names
every degradation (timeouts, lost controllers, rejected commands, an
incomplete bag: :mod:`lss_cli.run_report`). Exit status: 0 for a clean run,
1 for a run that failed or was degraded, 2 for bad input, 128 + N when
signal N ended it.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from lss_cli.common import check_plan_types, default_out, resolve_plan, with_cli_swaps
from lss_cli.discovery import discovery_environment
from lss_cli.run_launcher import run_launcher
from lss_cli.run_monitor import MONITOR_NODE, GraphMonitor
from lss_cli.run_options import add_run_options, check_options, shared_option_parsers
from lss_cli.run_preflight import (
    check_out_directory,
    check_resources,
    clean_stale_shared_memory,
    remove_made,
    run_key_file,
)
from lss_cli.run_report import report, say
from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV, RUN_ID_FILE, new_run_id, write_run_id
from lss_core.deployments.base import Deployment
from lss_core.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run",
        help="distributed run: plant, assembly manager, one controller per substructure, recorder",
        description="Run an assembly plan as a ROS 2 graph (lockstep, deterministic: equal to `lss simulate`) and "
        "record it to DIR/bag (rosbag2 layout, MCAP). DDS stays on loopback. Exit status: 0 clean run, "
        "1 a failed or degraded run (timeouts, lost controllers, rejected commands, incomplete bag), "
        "2 bad input, 128+N ended by signal N (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).",
        parents=shared_option_parsers(),
    )
    add_run_options(p)
    p.set_defaults(func=run)


def _launch_file(deploy: Deployment) -> Path:
    from lss_core.config_paths import config_dir

    return config_dir().parent / "launch" / deploy.launch_file


def _refuse_a_domain_with_a_run(domain: int, monitor: GraphMonitor) -> None:
    """Two runs on one domain take each other's messages for forged ones: refuse this one before it starts.

    The monitor process looks (:func:`lss_ros.run_domain.run_nodes_on_domain`) before its node starts.
    """
    from lss_ros.run_domain import refusal

    other = monitor.wait_for_domain_check()
    if other:
        raise InputError("command line", "--domain", domain, refusal(domain, other))


def run(args) -> int:
    from lss_core.database import default_database_path, open_database

    args.started_at = time.time()  # the start-up time reported is from here to the plant's step 0
    domain = check_options(args)
    discovery = discovery_environment(args)
    db_path = Path(args.database) if args.database else default_database_path()
    db = open_database(db_path, create=True, readonly=True)
    plan = resolve_plan(args.plan, sequences=db.sequence)
    if args.t_end is not None:
        plan = plan.with_overrides(t_end=args.t_end)
    plan = with_cli_swaps(plan, args.swap)
    check_plan_types(plan, db)
    out = (Path(args.out) if args.out else default_out(plan.name)).resolve()
    made = check_out_directory(out)
    from lss_core.config_paths import dds_profile_environment

    # Before this process looks at the domain and its monitor calls rclpy.init: the profile, and how far
    # discovery reaches.
    os.environ.update({**dds_profile_environment(), **discovery}, ROS_DOMAIN_ID=str(domain))
    monitor = None
    try:
        check_resources(plan, args, out, domain)
        # What earlier SIGKILLed runs left in /dev/shm (Fast DDS segments and ports of processes that are gone).
        removed = clean_stale_shared_memory()
        if removed:
            say(f"lss run: removed {len(removed)} Fast DDS shared-memory files of processes that are gone (/dev/shm)")
        # lss run follows the graph through a process of its own, which first looks at the domain.
        monitor = GraphMonitor(
            domain,
            len(plan.stages),
            t_end=plan.t_end,
            controllers=_controllers_at_step_0(plan),
            check_domain=True,
        )
        _refuse_a_domain_with_a_run(domain, monitor)
    except BaseException:
        if monitor is not None:
            monitor.reap()
        remove_made(made)
        raise
    try:
        return _run(args, plan, out, db_path, domain, monitor)
    finally:
        monitor.reap()  # asked to end when the launcher ended (run_launcher closes it); its end waited for here


def _run(args, plan, out: Path, db_path: Path, domain: int, monitor: GraphMonitor) -> int:
    """The run itself, once everything is checked and the monitor follows the domain."""
    import yaml

    from lss_cli.run_config import launch_arguments, run_parameters

    bag = out / "bag"
    summary_path = out / "summary.json"
    for stale in (summary_path, summary_path.with_name(summary_path.name + ".tmp")):
        stale.unlink(missing_ok=True)  # a summary of an earlier run in DIR must not pass for this one's
    # Writes DIR/plan.resolved.yaml (the nodes' one source of the plan, with its sha256) and the nodes' parameters.
    params = run_parameters(plan, args, str(db_path), out, summary_path)
    params_file = out / "params.yaml"
    params_file.write_text(
        yaml.safe_dump({node: {"ros__parameters": p} for node, p in params.items()}, sort_keys=False)
    )
    # The run's key authenticates every message that can change its physics (lss_core.auth); it goes
    # to the processes through the environment and a file only the user can read, never over DDS.
    key_file = run_key_file(args.key, out)
    # Every MAC of this run is bound to its id (lss_core.auth): what a run with the same key signed earlier is refused.
    run_id = new_run_id()
    write_run_id(out / RUN_ID_FILE, run_id)
    monitor.follow(str(key_file.resolve()), run_id)
    notice = args.deploy.startup_notice(len(plan.stages), str(key_file), domain, args.discovery, args.host_wait)
    if notice:
        say(notice)
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "LSS_DATABASE": str(db_path),
        KEY_FILE_ENV: str(key_file.resolve()),
        RUN_ID_ENV: run_id,
    }
    cmd = [
        sys.executable,
        "-m",
        "lss_cli.main",
        "launch",
        str(_launch_file(args.deploy)),
        *launch_arguments(args, params_file, bag, MONITOR_NODE),
    ]
    t0 = time.monotonic()
    code, received, monitor = run_launcher(cmd, env, out / "launch.log", on_started=lambda: monitor)
    wall = time.monotonic() - t0
    return report(args, plan, out, bag, summary_path, code, received, monitor, wall, db_path)


def _controllers_at_step_0(plan) -> int:
    """How many controllers must be up before the plant's step 0: one per stage present from step 0
    (with a stage_end rule only the first stage is; later stages bring their controllers as they start)."""
    if not plan.controller.enabled:
        return 0
    if plan.stage_end is not None:
        return min(1, len(plan.stages))
    return sum(1 for stage in plan.stages if stage.step(plan.h) == 0)
