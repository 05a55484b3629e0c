"""``lss control pause|resume|stop``: drive a running run's plant or assembly manager.

It calls ``/lss/plant/control`` or ``/lss/assembly_manager/control``
(lss_msgs/srv/ManagerControl), signed with the run's key (``DIR/run.key``),
as ``ros2 service call`` would if it could sign: an unsigned request is
refused by an authenticated run.
"""

from __future__ import annotations

from lss_cli.common import domain_id, graph_parent, key_parent
from lss_cli.discovery import discovery_environment
from lss_cli.service_call import answer_line, cli_node, run_key, signed_call
from lss_core.errors import InputError

#: What each node's control service takes (docs/topics.md); ``stop`` is final.
COMMANDS = ("pause", "resume", "stop")
NODES = ("plant", "manager")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "control",
        help="pause, resume or stop a running run (its plant or assembly manager)",
        description="Call /lss/plant/control or /lss/assembly_manager/control (lss_msgs/srv/ManagerControl), "
        "signed with the run's key. A paused run keeps its lockstep: on resume it goes on from the step it "
        "paused at, equal to the offline loop. stop is final.",
        parents=[graph_parent(), key_parent()],
    )
    p.add_argument("action", choices=COMMANDS, metavar="ACTION", help="pause, resume or stop")
    p.add_argument("--node", choices=NODES, default="plant", help="whose control service to call (default plant)")
    p.add_argument("--timeout", type=float, default=5.0, help="wall s to wait for the service (default 5)")
    p.set_defaults(func=run_control)


def run_control(args) -> int:
    if not args.timeout > 0 or args.timeout == float("inf"):
        raise InputError("--timeout", "timeout", args.timeout, "must be a positive number of seconds")
    domain = domain_id(args)
    discovery_environment(args)  # checks --peer before anything starts
    found = run_key(args, "control")

    from lss_msgs.srv import ManagerControl

    from lss_ros import ros_graph

    service = ros_graph.PLANT_CONTROL_SERVICE if args.node == "plant" else ros_graph.MANAGER_CONTROL_SERVICE
    ctx, node = cli_node(args, "lss_control_cli", namespace=ros_graph.NAMESPACE)
    try:
        request = ManagerControl.Request(command=args.action)
        ready, res = signed_call(ctx, node, ManagerControl, service, request, found, args.timeout)
        if not ready:
            print(f"lss control: nothing answers {service} on domain {domain} within {args.timeout} s")
            return 1
        if res is None:
            print(f"lss control: {service} did not answer within {args.timeout} s")
            return 1
        print(answer_line(res.ok, res.message, found))
        return 0 if res.ok else 1
    finally:
        node.destroy_node()
        ctx.try_shutdown()
