"""``--discovery`` and ``--peer``: how far DDS discovery reaches, for every verb that joins a run's
graph (``lss run``, ``lss host``, ``lss control``, ``lss controller``; with ``--domain`` in
:func:`lss_cli.common.graph_parent`).

They set ROS 2 Jazzy's own variables for every process the command starts:
``ROS_AUTOMATIC_DISCOVERY_RANGE`` (``localhost``, the default: this machine
only; ``subnet``: every host reachable by multicast) and ``ROS_STATIC_PEERS``
(semicolon-separated addresses to discover beyond the range: with
``localhost`` and a peer on each side, two machines find each other and no
one else).
"""

from __future__ import annotations

import ipaddress
import re

from lss_core.errors import InputError

#: --discovery value -> ROS_AUTOMATIC_DISCOVERY_RANGE
RANGES = {"localhost": "LOCALHOST", "subnet": "SUBNET"}
#: A peer: an IPv4 address or a host name (no ';', which separates the list, no spaces).
_PEER = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9.\-]*[A-Za-z0-9])?$")
#: Digits and dots only: meant as an IPv4 address, so it must be one (999.1.1.1 is not).
_NUMERIC = re.compile(r"^[0-9.]+$")


def add_discovery_options(parser) -> None:
    parser.add_argument(
        "--discovery",
        choices=sorted(RANGES),
        default="localhost",
        help="how far DDS discovery reaches (ROS_AUTOMATIC_DISCOVERY_RANGE): this machine only (localhost, "
        "the default) or the subnet by multicast (subnet)",
    )
    parser.add_argument(
        "--peer",
        action="append",
        default=[],
        metavar="ADDR",
        help="an address or host name to discover beyond the range (ROS_STATIC_PEERS); repeatable",
    )


def discovery_environment(args) -> dict[str, str]:
    """The variables for every process: the range, and the static peers (InputError on a bad peer)."""
    for peer in args.peer:
        if not _PEER.match(peer):
            raise InputError(
                "--peer", "peer", peer, "must be an IPv4 address or a host name (letters, digits, '.', '-')"
            )
        if _NUMERIC.match(peer):
            try:
                ipaddress.IPv4Address(peer)
            except ValueError:
                raise InputError("--peer", "peer", peer, "is not an IPv4 address (four numbers 0-255)") from None
    return {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": RANGES[args.discovery],
        "ROS_STATIC_PEERS": ";".join(args.peer),
    }
