"""``lss host``: a controller host for runs on other machines (``lss run --deploy external``).

It runs ``msgs_config/launch/controller_host.launch.yaml`` (``lss launch``;
``ros2 launch`` runs the same file) with the run's key, domain and
discovery settings: one process that announces the substructures it serves
on ``/lss/controller_hosts`` and loads their controllers when the run's
assembly manager asks for them. It exits when the run is over (or on
Ctrl-C), with the launcher's exit status.

The host knows the run's key, not the run: every run picks a new run id, and
a run's MACs are made with a key derived from the two (lss_core.auth). The
host announces itself signed with the key file's key and a fresh random
incarnation, and joins the run of the first load that is signed for that run
and names its incarnation (lss_ros.message_auth.request_refusal); an earlier
run's loads, replayed, name an earlier incarnation and are refused.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import subprocess
import sys

from lss_cli.common import domain_id, graph_parent, resolve_run_key
from lss_cli.discovery import discovery_environment
from lss_core.errors import InputError

_EPILOG = """\
The key is the run.key that `lss run` wrote in its --out DIR (or the file given to
`lss run --key`): copy it to this machine over a channel you trust (scp), never over DDS.
Example, the plant on host A (10.0.0.1), controllers 6-10 on host B (10.0.0.2):
  A$ lss run --plan c10 --deploy external --key run.key --peer 10.0.0.2 --out runs/c10
  B$ lss host --substructures 6-10 --key run.key --peer 10.0.0.1
(and a host for 1-5, on A or elsewhere). Both sides need the same ROS_DOMAIN_ID (--domain)."""


def register(subparsers) -> None:
    import argparse

    p = subparsers.add_parser(
        "host",
        help="serve some substructures' controllers for a run on another machine (--deploy external)",
        description="Start a controller host: it announces the substructures it serves and loads their "
        "controllers when the run's assembly manager asks (lss run --deploy external, on this machine or another).",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        parents=[graph_parent()],  # --domain, --discovery, --peer as every verb spells them
    )
    p.add_argument(
        "--substructures",
        required=True,
        metavar="RANGES",
        help="the substructures this host serves: ranges and lists, e.g. 1-5, 10-18 or 1,3,5-7",
    )
    p.add_argument(
        "--key",
        metavar="FILE|DIR",
        default=None,
        help="the run's key: its file, or the run's directory DIR (DIR/run.key); default $LSS_RUN_KEY_FILE; required",
    )
    p.add_argument(
        "--name",
        default=None,
        help="the host's node name, unique on the domain (default controller_host_<this machine's name>)",
    )
    p.add_argument(
        "--node-parameter-services",
        default="get_parameters",
        metavar="NAMES",
        help="parameter services of each hosted controller node: get_parameters (ros2 param get; the default), "
        "or get_parameters,list_parameters for ros2 param list and dump too (each costs start-up at large N)",
    )
    p.add_argument("--print", dest="print_only", action="store_true", help="print the command, do not run it")
    p.set_defaults(func=run)


def default_name(hostname: str | None = None) -> str:
    """``controller_host_<machine>``, with what a ROS node name cannot hold made ``_``."""
    machine = re.sub(r"[^A-Za-z0-9_]", "_", (hostname or socket.gethostname()).split(".")[0]) or "unnamed"
    return f"controller_host_{machine}"


def check_name(name: str) -> str:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise InputError("--name", "name", name, "must be a ROS node name: letters, digits and '_', not first a digit")
    return name


def run(args) -> int:
    from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV
    from lss_core.config_paths import config_dir, dds_profile_environment
    from lss_core.lockstep.host_ranges import parse_substructures
    from lss_ros.parameter_services import parse_services

    try:
        served = parse_substructures(args.substructures)
    except ValueError as exc:
        raise InputError("--substructures", "substructures", args.substructures, str(exc)) from None
    if not served:
        raise InputError("--substructures", "substructures", args.substructures, "must name at least one substructure")
    found = resolve_run_key(args)  # the one way every command that talks to a run finds its key
    if found.key is None:
        raise InputError(
            "--key", "key", None, "is required: the run.key lss run wrote in its output directory (or its --key FILE)"
        )
    key_file = found.path
    name = check_name(args.name or default_name())
    try:
        services = ",".join(parse_services(args.node_parameter_services))
    except ValueError as exc:
        raise InputError(
            "--node-parameter-services", "node_parameter_services", args.node_parameter_services, str(exc)
        ) from None
    domain = domain_id(args)
    env = {
        **os.environ,
        **dds_profile_environment(),
        **discovery_environment(args),
        "ROS_DOMAIN_ID": str(domain),
        KEY_FILE_ENV: str(key_file),
    }
    # The host learns its run from the manager's first load (named by the run id it carries, signed for it):
    # a run id in this shell's environment is an earlier run's, and the host would refuse the new run's loads.
    env.pop(RUN_ID_ENV, None)
    launch_file = config_dir().parent / "launch" / "controller_host.launch.yaml"
    cmd = [
        sys.executable,
        "-m",
        "lss_cli.main",
        "launch",
        str(launch_file),
        f"substructures:={args.substructures}",
        f"name:={name}",
        f"node_parameter_services:={services}",
    ]
    if args.print_only:
        shown = {
            k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", KEY_FILE_ENV)
        }
        print(" ".join(f"{k}={v!r}" for k, v in shown.items()), *cmd)
        return 0
    print(
        f"lss host: /lss/{name} serves substructures {args.substructures} on domain {domain} "
        f"(discovery {args.discovery}{', peers ' + ', '.join(args.peer) if args.peer else ''}); "
        f"key {key_file} (from {found.source}); it joins the run of the first load signed with it",
        file=sys.stderr,
    )
    from lss_core.processes.parent import die_with_parent

    # Its own session (a Ctrl-C reaches lss host only, which forwards one SIGINT), tied to lss host:
    # if lss host dies, even by SIGKILL, the launcher gets SIGTERM and shuts the host down in order.
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=die_with_parent(signal.SIGTERM))

    def forward(signum, _frame) -> None:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(signal.SIGINT)  # the launcher shuts the host down in order

    previous = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        return proc.wait()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
