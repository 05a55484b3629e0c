"""``lss controller list|switch``: the control laws, and switching one live."""

from __future__ import annotations

import time

from lss_cli.common import domain_id, graph_parent, key_parent
from lss_cli.discovery import discovery_environment
from lss_cli.service_call import answer_line, cli_node, run_key, signed_call
from lss_core.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser("controller", help="control laws: list them, switch one substructure's law during a run")
    sub = p.add_subparsers(dest="controller_command", metavar="ACTION")
    sub.required = True
    # A run whose controllers are on other machines: --peer each of them (graph_parent's options).
    lst = sub.add_parser(
        "list",
        help="registered laws with their parameters; with a run going on, its controllers and their laws",
        parents=[graph_parent()],
    )
    lst.add_argument("--laws-only", action="store_true", help="only the registered laws (do not look at the ROS graph)")
    lst.set_defaults(func=run_list)
    sw = sub.add_parser(
        "switch",
        help="switch substructure SUB's law at the next step boundary",
        description="Call /lss/controller_<SUB>/switch_law (lss_msgs/srv/SwitchControlLaw).",
        parents=[graph_parent(), key_parent()],
    )
    sw.add_argument("substructure", type=int, metavar="SUB", help="1-based substructure")
    sw.add_argument("law", metavar="LAW", help="a registered law (lss controller list --laws-only)")
    sw.add_argument("--param", action="append", default=[], metavar="k=v", help="law parameter (SI units), repeatable")
    sw.add_argument(
        "--strict", action="store_true", help="STRICT: fail and change nothing on any error (default BEST_EFFORT)"
    )
    sw.add_argument(
        "--at-step", type=int, default=0, help="first step to compute with the new law (default: the next one)"
    )
    sw.add_argument("--timeout", type=float, default=5.0, help="wall s to wait for the controller (default 5)")
    sw.set_defaults(func=run_switch)


def run_list(args) -> int:
    from lss_core.control.registry import law_class, registered_laws

    print("registered control laws (entry-point group lss.control_laws):")
    for name in sorted(registered_laws()):
        cls = law_class(name)
        print(f"  {name}: {cls.description}")
        for pname, (default, desc) in cls.PARAMETERS.items():
            print(f"      {pname} = {default:g}  ({desc})")
    if args.laws_only:
        return 0
    from lss_msgs.msg import ControlCommand
    from rclpy.executors import SingleThreadedExecutor

    from lss_ros import ros_graph

    ctx, node = cli_node(args, "lss_controller_cli")
    try:
        latest = {}
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)

        def controllers():
            return sorted(
                (
                    n
                    for n, ns in node.get_node_names_and_namespaces()
                    if ns == ros_graph.NAMESPACE and n.startswith("controller_") and n[len("controller_") :].isdigit()
                ),
                key=lambda n: int(n.split("_")[1]),
            )

        # Discovery: wait until the set of controllers has not changed for 1 s (at most 5 s).
        names, stable_since, end = [], time.monotonic(), time.monotonic() + 5.0
        while time.monotonic() < end and (not names or time.monotonic() - stable_since < 1.0):
            ex.spin_once(timeout_sec=0.1)
            now_names = controllers()
            if now_names != names:
                names, stable_since = now_names, time.monotonic()
        for n in names:
            i = int(n.split("_")[1])
            node.create_subscription(
                ControlCommand,
                ros_graph.control_topic(i),
                lambda m, i=i: keep_newest(i, m),
                ros_graph.qos_profiles()["control"],
            )

        def keep_newest(i, m):  # the newest command of each controller in the second we listen
            if i not in latest or m.step > latest[i].step:
                latest[i] = m

        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        print(f"controllers on the graph: {len(names)}")
        for n in names:
            i = int(n.split("_")[1])
            m = latest.get(i)
            print(f"  /lss/{n}: " + (f"law {m.law}, step {m.step}, U = {m.u:.6g} N" if m else "no command yet"))
    finally:
        node.destroy_node()
        ctx.try_shutdown()
    return 0


def run_switch(args) -> int:
    from lss_msgs.srv import SwitchControlLaw

    from lss_ros import ros_graph

    params = {}
    for item in args.param:
        key, sep, value = item.partition("=")
        try:
            params[key] = float(value)
        except ValueError:
            raise InputError("--param", key, item, "must be name=number") from None
        if not sep:
            raise InputError("--param", key, item, "must be name=number")
    domain_id(args)  # checked (and --peer) before the key line: an error is one line
    discovery_environment(args)
    found = run_key(args, "controller switch")
    ctx, node = cli_node(args, "lss_controller_cli")
    try:
        req = SwitchControlLaw.Request(
            substructure=args.substructure,
            law=args.law,
            at_step=args.at_step,
            strictness=SwitchControlLaw.Request.STRICT if args.strict else SwitchControlLaw.Request.BEST_EFFORT,
        )
        req.param_names, req.param_values = list(params), [params[k] for k in params]
        req.timeout.sec = int(args.timeout)
        service = ros_graph.switch_law_service(args.substructure)
        ready, res = signed_call(ctx, node, SwitchControlLaw, service, req, found, args.timeout)
        if not ready:
            print(f"lss controller switch: no controller {args.substructure} answers {service}")
            return 1
        if res is None:
            print(f"lss controller switch: no answer within {args.timeout} s")
            return 1
        print(answer_line(res.ok, res.message, found) + (f" (effective step {res.effective_step})" if res.ok else ""))
        return 0 if res.ok else 1
    finally:
        node.destroy_node()
        _shutdown(ctx)


def _shutdown(ctx) -> None:
    ctx.try_shutdown()
