"""``lss controller list|switch``: the control laws, and switching one live."""

from __future__ import annotations

import sys
import time

from lss_cli.common import domain_id, graph_parent, key_parent
from lss_cli.discovery import discovery_environment
from lss_cli.service_call import answer_line, cli_node, lacks_run_id, missing_run_id, run_key, signed_call
from lss_core.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser("controller", help="control laws: list them, switch one substructure's law during a run")
    sub = p.add_subparsers(dest="controller_command", metavar="ACTION")
    sub.required = True
    # A run whose controllers are on other machines: --peer each of them (graph_parent's options).
    lst = sub.add_parser(
        "list",
        help="registered laws with their parameters; with a run going on, its controllers and their laws",
        description="The registered control laws; then, on the run's domain, its controllers: each host's "
        "signed list_controllers answer (lss_msgs/srv/ListControllers) and each controller's newest command, "
        "checked with the run's key and id (what does not verify is counted, never printed as the run's).",
        parents=[graph_parent(), key_parent()],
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
    domain_id(args)  # checked (and --peer) before the key line: an error is one line
    discovery_environment(args)
    found = run_key(args, "controller list")
    ctx, node = cli_node(args, "lss_controller_cli")
    try:
        return _list_run(ctx, node, found)
    finally:
        node.destroy_node()
        _shutdown(ctx)


#: Wall s the set of controllers and hosts must stay unchanged before it is taken (discovery), and at most.
DISCOVERY_STABLE, DISCOVERY_MAX = 1.0, 5.0
#: Wall s each host's list_controllers call may take, and the controllers' commands are listened to.
LIST_TIMEOUT, LISTEN = 3.0, 1.0


def _list_run(ctx, node, found) -> int:
    """The run's controllers: what the hosts' signed ListControllers answers say and each controller's newest
    command that carries the run's MAC; what does not verify is counted and never printed as the run's."""
    from lss_msgs.msg import ControlCommand
    from lss_msgs.srv import ListControllers
    from rclpy.executors import SingleThreadedExecutor

    from lss_ros import message_auth, ros_graph

    signer = found.signer()
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def look():
        names = sorted(
            (
                n
                for n, ns in node.get_node_names_and_namespaces()
                if ns == ros_graph.NAMESPACE and n.startswith("controller_") and n[len("controller_") :].isdigit()
            ),
            key=lambda n: int(n.split("_")[1]),
        )
        services = sorted(
            name
            for name, types in node.get_service_names_and_types()
            if name.endswith("/list_controllers") and "lss_msgs/srv/ListControllers" in types
        )
        return names, services

    # Discovery: wait until the controllers and hosts seen have not changed for DISCOVERY_STABLE s.
    seen, stable_since, end = ([], []), time.monotonic(), time.monotonic() + DISCOVERY_MAX
    while time.monotonic() < end and (not seen[0] or time.monotonic() - stable_since < DISCOVERY_STABLE):
        ex.spin_once(timeout_sec=0.1)
        now_seen = look()
        if now_seen != seen:
            seen, stable_since = now_seen, time.monotonic()
    names, services = seen
    ex.remove_node(node)
    unbound = lacks_run_id(found)  # the key without a run id: a run of lss run signs with its run id
    if unbound:
        print(f"lss controller list: {missing_run_id(found, 'what the run signed').reason}", file=sys.stderr)
    hosts, unchecked_hosts = {}, []  # service -> (incarnation, {substructure: full node name}); [(service, why)]
    for service in services:
        try:
            ready, res = signed_call(
                ctx, node, ListControllers, service, ListControllers.Request(), found, LIST_TIMEOUT
            )
        except InputError:
            if not unbound:
                raise
            ready, res = True, None
        if unbound and (res is None or not res.success):
            unchecked_hosts.append((service, "not listed: no run id to ask and check it with"))
        elif not ready or res is None:
            unchecked_hosts.append((service, "no answer signed for this run (not listed: a rogue server?)"))
        elif not res.success:
            unchecked_hosts.append((service, f"not listed: {res.error_message}"))
        else:
            hosts[service] = (int(res.incarnation), dict(zip(map(int, res.substructures), res.full_node_names)))
    hosted = {i: (service.rsplit("/", 1)[0], name) for service, (_, rows) in hosts.items() for i, name in rows.items()}
    indices = sorted({int(n.split("_")[1]) for n in names} | set(hosted))
    latest, unchecked, forged = {}, {}, {}

    def keep_newest(i, m):  # the newest authentic command of each controller in the LISTEN s we listen
        if message_auth.authentic(signer, m, ros_graph.control_topic(i)):
            kept = latest
        elif unbound:  # signed for a run this tool cannot name: neither the run's nor forged, unchecked
            kept = unchecked
        else:
            forged[i] = forged.get(i, 0) + 1
            return
        if i not in kept or m.step > kept[i].step:
            kept[i] = m

    ex.add_node(node)
    for i in indices:
        node.create_subscription(
            ControlCommand,
            ros_graph.control_topic(i),
            lambda m, i=i: keep_newest(i, m),
            ros_graph.qos_profiles()["control"],
        )
    end = time.monotonic() + LISTEN
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    checked = f"checked with {found.path} for run {found.run_id}" if found.run_id else None
    if found.key is None:
        checked = "NOT checked: no run key (give --key DIR/run.key)"
    elif found.run_id is None:
        checked = "NOT checked against a run: no run id (give --run-id DIR/run.id or --key DIR)"
    print(f"controllers on the graph: {len(indices)} ({checked})")
    for i in indices:
        m = latest.get(i)
        line = f"  {ros_graph.NAMESPACE}/controller_{i}: "
        if m is not None:
            line += f"law {m.law}, step {m.step}, U = {m.u:.6g} N"
        elif i in unchecked:
            m = unchecked[i]
            line += f"law {m.law}, step {m.step}, U = {m.u:.6g} N (NOT checked: no run id)"
        else:
            line += "no authentic command yet"
        if i in hosted:
            line += f"; hosted by {hosted[i][0]} (its signed answer)"
        if forged.get(i):
            line += f"; {forged[i]} command{'s' * (forged[i] != 1)} without the run's MAC ignored"
        print(line)
    for service, (incarnation, rows) in hosts.items():
        print(f"  host {service.rsplit('/', 1)[0]} (incarnation {incarnation}): {len(rows)} controllers")
    for service, why in unchecked_hosts:
        print(f"  {service}: {why}")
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
