"""``lss run``'s options and the checks of their values, made before anything is read or started."""

from __future__ import annotations

import math

from lss_cli.common import (
    DEFAULT_OUT_STEM,
    database_parent,
    domain_id,
    graph_parent,
    out_parent,
    plan_parent,
)
from lss_core import defaults
from lss_core.deployments.base import Deployment
from lss_core.deployments.registry import offered_deployments, parse_deployment
from lss_core.errors import InputError

#: The default plan of ``lss run``.
DEFAULT_PLAN = "assembly10"


def shared_option_parsers() -> list:
    """The options ``lss run`` spells as every verb does (lss_cli.common): --plan, --out, --domain,
    --discovery, --peer and --database; ``add_parser(..., parents=...)`` takes them."""
    return [
        plan_parent(default=DEFAULT_PLAN),
        out_parent(
            "output directory: bag/, summary.json, plan.resolved.yaml, params.yaml, launch.log",
            DEFAULT_OUT_STEM,
            metavar="DIR",
        ),
        graph_parent(),
        database_parent(),
    ]


def add_run_options(p) -> None:
    """The options of ``lss run`` of its own on parser ``p`` (the shared ones: :func:`shared_option_parsers`)."""
    offered = offered_deployments()
    p.add_argument(
        "--deploy",
        type=parse_deploy,
        default=parse_deploy(defaults.DEPLOYMENT),
        metavar="{" + ",".join(cls.syntax for cls in offered) + "}",
        help="; ".join(f"{cls.syntax}: {cls.description}" for cls in offered),
    )
    p.add_argument(
        "--host-wait",
        type=float,
        default=defaults.HOST_WAIT,
        metavar="S",
        help="--deploy external: wall s to wait for hosts that serve every substructure before the run fails "
        "(default %(default)s)",
    )
    p.add_argument(
        "--key",
        metavar="FILE",
        default=None,
        help="the run's key file: used if it exists, else created there (default: a new key in DIR/run.key); "
        "give the same file to `lss host --key` on the other machines",
    )
    p.add_argument(
        "--method", choices=defaults.METHODS, default=defaults.METHOD, help="plant model (default %(default)s)"
    )
    p.add_argument(
        "--t-end",
        type=float,
        default=None,
        metavar="S",
        help="simulated time, s (overrides the plan's t_end; finite, > 0, >= h)",
    )
    p.add_argument(
        "--timeout-policy",
        choices=defaults.TIMEOUT_POLICIES,
        default=defaults.TIMEOUT_POLICY,
        help="a controller command missing after --command-timeout becomes: the last one, zero, or aborts the run",
    )
    p.add_argument(
        "--command-timeout",
        type=float,
        default=defaults.COMMAND_TIMEOUT,
        metavar="S",
        help="wall s to wait for a command (finite, > 0; default %(default)s)",
    )
    p.add_argument(
        "--free-running",
        type=float,
        default=None,
        metavar="RTF",
        help="free-running plant paced at this real-time factor (simulated s per wall s, finite, > 0) instead of "
        "lockstep: it steps with the latest commands and does not wait (hardware-in-the-loop style; not "
        "deterministic)",
    )
    p.add_argument(
        "--swap",
        action="append",
        default=[],
        metavar="T:SUB:LAW[:k=v,...]",
        help="switch substructure SUB's control law to LAW (with parameters k=v) at the first step with t >= T s; "
        "repeatable; added to the plan's swaps",
    )
    p.add_argument("--respawn", action="store_true", help="restart a controller process that dies")
    p.add_argument("--no-record", action="store_true", help="do not record a bag")
    p.add_argument(
        "--record-streams",
        action="store_true",
        help="also record the loop's streams: /lss/substructure_<i>/measurement and /control, the hosts' "
        "command batches and the manager's step acks (the bag always has /lss/plant/step: every measurement, "
        "applied U and the law that computed it, each step; the streams add two messages per substructure "
        "and step, and cost most of the recording)",
    )
    p.add_argument("--no-plots", action="store_true", help="do not write the figures into DIR/plots")


def parse_deploy(text: str) -> Deployment:
    """``process``, ``composed``, ``hosts``, ``hosts:K``, ``external`` -> the Deployment; argparse's type."""
    import argparse

    offered = [cls.syntax for cls in offered_deployments()]
    if str(text).partition(":")[0] not in {s.partition(":")[0] for s in offered}:
        raise argparse.ArgumentTypeError(f"{text!r}: choose {', '.join(offered[:-1])} or {offered[-1]}")
    try:
        return parse_deployment(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def deploy_text(args) -> str:
    """The deployment as the user writes it: process, composed, hosts:K or external."""
    return args.deploy.text()


def _positive_finite(option: str, value, why_zero: str = "") -> None:
    if value is None:
        return
    if not math.isfinite(value) or value <= 0:
        raise InputError(option, option.lstrip("-").replace("-", "_"), value, "must be a finite number > 0" + why_zero)


def check_options(args) -> int:
    """The numeric options and the domain (InputError, before anything is read or started); returns the domain."""
    _positive_finite("--command-timeout", args.command_timeout)
    _positive_finite(
        "--free-running", args.free_running, " (0 would be lockstep: leave out --free-running for lockstep)"
    )
    _positive_finite("--t-end", args.t_end)
    if getattr(args, "host_wait", None) is not None and not (math.isfinite(args.host_wait) and args.host_wait >= 0):
        raise InputError("--host-wait", "host_wait", args.host_wait, "must be a finite number >= 0")
    if getattr(args, "record_streams", False) and args.no_record:
        raise InputError("--record-streams", "record_streams", True, "records into the bag: not with --no-record")
    return domain_id(args)


def records_streams(args) -> bool:
    """Whether the run's recorder records the per-substructure streams (``--record-streams``)."""
    return bool(getattr(args, "record_streams", False) and not args.no_record)
