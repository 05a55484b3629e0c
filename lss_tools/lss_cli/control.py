"""``lss control pause|resume|stop``: drive a running run's plant or assembly manager.

It calls ``/lss/plant/control`` or ``/lss/assembly_manager/control``
(lss_msgs/srv/ManagerControl), signed with the run's key (``DIR/run.key``),
as ``ros2 service call`` would if it could sign: an unsigned request is
refused by an authenticated run.
"""

from __future__ import annotations

import os
import time

from lss_cli.discovery import add_discovery_options, discovery_environment
from lss_core.errors import InputError

#: What each node's control service takes (README "Graph"); ``stop`` is final.
COMMANDS = ("pause", "resume", "stop")
NODES = ("plant", "manager")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "control",
        help="pause, resume or stop a running run (its plant or assembly manager)",
        description="Call /lss/plant/control or /lss/assembly_manager/control (lss_msgs/srv/ManagerControl), "
        "signed with the run's key. A paused run keeps its lockstep: on resume it goes on from the step it "
        "paused at, equal to the offline loop. stop is final.",
    )
    p.add_argument("action", choices=COMMANDS, metavar="ACTION", help="pause, resume or stop")
    p.add_argument("--node", choices=NODES, default="plant", help="whose control service to call (default plant)")
    p.add_argument(
        "--key",
        metavar="FILE",
        default=None,
        help="the run's key file (DIR/run.key of `lss run`; default $LSS_RUN_KEY_FILE)",
    )
    p.add_argument("--timeout", type=float, default=5.0, help="wall s to wait for the service (default 5)")
    p.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID of the run (default $ROS_DOMAIN_ID)")
    add_discovery_options(p)
    p.set_defaults(func=run_control)


def run_control(args) -> int:
    from lss_core.auth import KEY_FILE_ENV, RunKey, Signer

    if not args.timeout > 0 or args.timeout == float("inf"):
        raise InputError("--timeout", "timeout", args.timeout, "must be a positive number of seconds")
    try:
        key = RunKey.from_file(args.key) if args.key else RunKey.from_environment()
    except ValueError as exc:
        raise InputError("--key", "key", args.key or os.environ.get(KEY_FILE_ENV), str(exc)) from None
    environment = discovery_environment(args)  # checks --peer before anything starts

    import rclpy
    from lss_msgs.srv import ManagerControl
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from lss_ros import message_auth, ros_graph

    service = ros_graph.PLANT_CONTROL_SERVICE if args.node == "plant" else ros_graph.MANAGER_CONTROL_SERVICE
    os.environ.update(environment)  # before rclpy.init: how far this process discovers
    ctx = Context()
    domain = args.domain if args.domain is not None else int(os.environ.get("ROS_DOMAIN_ID", "0") or 0)
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("lss_control_cli", namespace=ros_graph.NAMESPACE, context=ctx)
    try:
        client = node.create_client(ManagerControl, service)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + args.timeout
        while not client.service_is_ready() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        if not client.service_is_ready():
            print(f"lss control: nothing answers {service} on domain {domain} within {args.timeout} s")
            return 1
        request = message_auth.sign(Signer(key), ManagerControl.Request(command=args.action))
        future = client.call_async(request)
        ex.spin_until_future_complete(future, timeout_sec=max(0.1, deadline - time.monotonic()))
        res = future.result()
        if res is None:
            print(f"lss control: {service} did not answer within {args.timeout} s")
            return 1
        verdict = "ok" if res.ok else "refused"
        print(res.message if res.message.startswith(verdict) else f"{verdict}: {res.message}")
        return 0 if res.ok else 1
    finally:
        node.destroy_node()
        ctx.try_shutdown()
