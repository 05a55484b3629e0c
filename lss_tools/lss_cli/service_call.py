"""A signed service call from the command line (``lss control``, ``lss controller switch``).

The run's key from ``--key`` or ``$LSS_RUN_KEY_FILE``, a node of its own in the
run's domain (``--domain``, else ``$ROS_DOMAIN_ID``, else 0; the discovery options), and one call that waits
for the service to appear and for its answer within one timeout.
"""

from __future__ import annotations

import os
import time

from lss_cli.common import domain_id
from lss_cli.discovery import discovery_environment
from lss_core.errors import InputError


def run_key(args):
    """The run's key (``lss_core.auth.RunKey``) from ``args.key`` or the environment; None: unauthenticated."""
    from lss_core.auth import KEY_FILE_ENV, RunKey

    try:
        return RunKey.from_file(args.key) if args.key else RunKey.from_environment()
    except ValueError as exc:
        raise InputError("--key", "key", args.key or os.environ.get(KEY_FILE_ENV), str(exc)) from None


def cli_node(args, name: str, namespace: str | None = None):
    """(context, node) in the run's domain (:func:`lss_cli.common.domain_id`), discovering as ``args`` says."""
    import rclpy
    from rclpy.context import Context

    domain = domain_id(args)  # checked before anything starts
    os.environ.update(discovery_environment(args))  # before rclpy.init: how far this process discovers
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    return ctx, rclpy.create_node(name, namespace=namespace, context=ctx)


def signed_call(ctx, node, srv_type, service: str, request, key, timeout: float):
    """Call ``service`` with ``request`` signed by ``key`` once it is ready, all within ``timeout`` wall s.

    Returns (ready, response): ready False when nothing served ``service`` in time, response None
    when it did not answer in time.
    """
    from rclpy.executors import SingleThreadedExecutor

    from lss_core.auth import Signer
    from lss_ros import message_auth

    client = node.create_client(srv_type, service)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    while not client.service_is_ready() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)
    if not client.service_is_ready():
        return False, None
    future = client.call_async(message_auth.sign(Signer(key), request))
    ex.spin_until_future_complete(future, timeout_sec=max(0.1, deadline - time.monotonic()))
    return True, future.result()
