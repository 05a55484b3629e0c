"""A signed service call from the command line (``lss control``, ``lss controller switch``).

The run's key and id (:func:`lss_cli.common.resolve_run_key`: ``--key FILE|DIR`` or ``$LSS_RUN_KEY_FILE``;
``--run-id``, ``DIR/run.id`` or ``$LSS_RUN_ID``), a node of its own in the run's domain (``--domain``, else
``$ROS_DOMAIN_ID``, else 0; the discovery options), and one call that waits for the service to appear and
for its answer within one timeout. The request is signed for the run and the service; only an answer
signed by the run's server to this request is taken (:func:`lss_ros.message_auth.call_async`): a rogue
server's answer is dropped and never printed.
"""

from __future__ import annotations

import os
import sys
import time

from lss_cli.common import domain_id, resolve_run_key
from lss_cli.discovery import discovery_environment
from lss_core.errors import InputError


def run_key(args, command: str):
    """The run's key and id (a :class:`lss_cli.common.RunKeySource`; its ``key`` None: unsigned), found by
    :func:`lss_cli.common.resolve_run_key`; says on stderr which key file and run id ``lss COMMAND`` signs with."""
    found = resolve_run_key(args)
    print(f"lss {command}: {found.describe()}", file=sys.stderr, flush=True)
    return found


def answer_line(ok: bool, message: str, found=None) -> str:
    """A server's answer as one line with one verdict (``ok: ...`` or ``refused: ...``): a message that
    starts with its verdict already keeps it. A request refused as unsigned says where the run's key is."""
    verdict = "ok" if ok else "refused"
    text = message.strip()
    for prefix in (f"{verdict}:", verdict):
        if text.startswith(prefix):
            text = text[len(prefix) :].lstrip(" :")
            break
    line = f"{verdict}: {text}"
    if not ok and "not signed" in text:
        if found is None or found.path is None:
            from lss_core.auth import KEY_FILE_ENV

            line += f" (no key was used: give --key DIR/run.key, DIR being lss run's output directory, or set {KEY_FILE_ENV})"
        elif found.run_id is None:
            line += f" (signed with {found.path} for no run: give --run-id, or --key DIR for DIR/run.id)"
        else:
            line += f" (signed with {found.path} for run {found.run_id}: are they this run's key and id?)"
    return line


def cli_node(args, name: str, namespace: str | None = None):
    """(context, node) in the run's domain (:func:`lss_cli.common.domain_id`), discovering as ``args`` says."""
    import rclpy
    from rclpy.context import Context

    from lss_core.config_paths import dds_profile_environment

    domain = domain_id(args)  # checked before anything starts
    # Before rclpy.init: how far this process discovers, and the run's Fast DDS profile (a participant
    # announced every 0.5 s, not 3 s: the run's services are found within the call's timeout).
    os.environ.update({**dds_profile_environment(), **discovery_environment(args)})
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    return ctx, rclpy.create_node(name, namespace=namespace, context=ctx)


#: Wall s a call without a run id waits on, after an answer it could not check, for one it can.
UNCHECKABLE_GRACE = 0.5


def missing_run_id(found, what: str) -> InputError:
    """The error of a tool that holds the run's key but no run id, so it cannot check ``what`` (e.g. "the
    answer from /lss/plant/control"): it names what is missing and the three ways to give it."""
    from lss_core.auth import RUN_ID_ENV, RUN_ID_FILE

    path = getattr(found, "path", None)
    beside = f"no {RUN_ID_FILE} beside {path}" if path is not None else f"no {RUN_ID_FILE}"
    return InputError(
        "--run-id",
        "run id",
        None,
        f"{what} could not be checked: this tool has the run's key but no run id ({beside}, no --run-id, "
        f"no ${RUN_ID_ENV}), and a run started by lss run signs with its run id: give --run-id DIR/{RUN_ID_FILE} "
        f"or --key DIR (DIR: lss run's output directory, which holds run.key and {RUN_ID_FILE}), or set ${RUN_ID_ENV}",
    )


def lacks_run_id(key) -> bool:
    """Whether ``key`` (a :class:`lss_cli.common.RunKeySource`) is a key with no run id: MACs bound to no run."""
    return getattr(key, "key", None) is not None and getattr(key, "run_id", "") is None


def signed_call(ctx, node, srv_type, service: str, request, key, timeout: float):
    """Call ``service`` with ``request`` signed by ``key`` once it is ready, all within ``timeout`` wall s.

    ``key``: a :class:`lss_cli.common.RunKeySource` (the key and the run id), a bare
    :class:`lss_core.auth.RunKey` (bound to no run) or None (unsigned). Returns (ready, response):
    ready False when nothing served ``service`` in time, response None when no authentic answer came
    in time (answers not signed by the run's server to this request are dropped, and said on stderr).
    A key without a run id whose answer does not verify is an :class:`InputError` saying that the run id
    is missing and how to give it (:func:`missing_run_id`), not a rogue's answer.
    """
    from rclpy.executors import SingleThreadedExecutor

    from lss_core.auth import Signer
    from lss_ros import message_auth

    signer = key.signer() if hasattr(key, "signer") else Signer(key)
    client = node.create_client(srv_type, service)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    while not client.service_is_ready() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)
    if not client.service_is_ready():
        return False, None
    signed = message_auth.sign(signer, request, service)
    future = message_auth.call_async(signer, client, signed, service)
    unbound = lacks_run_id(key)
    first_dropped = None
    while not future.done() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
        if unbound and getattr(future, "forged", 0):
            first_dropped = first_dropped or time.monotonic()
            if time.monotonic() - first_dropped >= UNCHECKABLE_GRACE:
                break  # the server signs for a run this tool does not know: say so, do not wait on
    forged = getattr(future, "forged", 0)
    done = future.done() and not future.cancelled()
    if forged and not done and unbound:
        future.cancel()
        raise missing_run_id(key, f"the answer from {service}")
    if forged:
        run = getattr(key, "run_id", None)
        print(
            f"lss: dropped {forged} answer{'s' * (forged != 1)} from {service} not signed with the run's key"
            + (f" for run {run}" if run else "")
            + " (a rogue server on the domain?)",
            file=sys.stderr,
            flush=True,
        )
    return True, future.result() if done else None
