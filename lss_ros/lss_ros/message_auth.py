"""The MACs of lss_msgs messages and requests (see :mod:`lss_core.auth`).

:func:`sign` sets a message object's ``mac`` field, :func:`authentic` checks it;
:func:`signed` and :func:`wire_authentic` do the same for the lockstep path's
:mod:`lss_ros.wire` tuples. A MAC covers the message's type name and its CDR
bytes but the ``mac`` field (:mod:`lss_ros.message_layouts` says exactly which
bytes): every field, the header's stamp too, and none of what the transport
adds. A message object and its wire tuple have the same MAC.
"""

from __future__ import annotations

import time

import numpy as np
from lss_msgs.srv import AppendSubstructure, LoadController, ManagerControl, SwitchControlLaw, UnloadController

from lss_core.auth import NO_MAC, ReplayGuard, Signer, new_nonce
from lss_ros import wire

#: The request types: each signed one gets a new nonce and issue time (:func:`sign`), checked by
#: :func:`request_refusal`.
REQUESTS = (
    AppendSubstructure.Request,
    LoadController.Request,
    UnloadController.Request,
    ManagerControl.Request,
    SwitchControlLaw.Request,
)
#: This process's memory of the requests it took (every server of the process shares it: a nonce is
#: random and used once, whatever the service).
_GUARD = ReplayGuard()


def sign(signer: Signer, msg):
    """Set ``msg.mac`` (zeros when the run is unauthenticated); returns ``msg``.

    A request is given a new nonce and the wall clock first: sign each request once, and sign a new one
    to ask again (the same request sent twice is refused as replayed).
    """
    if not signer.enabled:
        msg.mac = np.frombuffer(NO_MAC, dtype=np.uint8)
        return msg
    if isinstance(msg, REQUESTS):
        msg.nonce, msg.issued_ns = new_nonce(), time.time_ns()
    msg.mac = np.frombuffer(signer.mac_of(wire.signed_bytes_of(msg)), dtype=np.uint8)
    return msg


def authentic(signer: Signer, msg) -> bool:
    """Whether ``msg.mac`` is the run's MAC of the message (always true when the run is unauthenticated)."""
    if not signer.enabled:
        return True
    return signer.verify_of(np.asarray(msg.mac, dtype=np.uint8).tobytes(), wire.signed_bytes_of(msg))


def request_refusal(signer: Signer, request, guard: ReplayGuard | None = None) -> str | None:
    """None if a server may act on ``request``, else why it is refused (the text for the response).

    Refused: a MAC that is not the run's, a nonce this process took before, an issue time outside the
    window (:class:`lss_core.auth.ReplayGuard`). Call it once per request. An unauthenticated run
    refuses nothing.
    """
    if not signer.enabled:
        return None
    if not authentic(signer, request):
        return "refused: the request is not signed with the run's key"
    return (guard or _GUARD).check(int(request.nonce), int(request.issued_ns), time.time_ns())


def node_signer(logger=None) -> Signer:
    """The signer of a node process, from ``$LSS_RUN_KEY_FILE`` (ValueError on an unreadable key file)."""
    from lss_core.auth import KEY_FILE_ENV, RunKey

    signer = Signer(RunKey.from_environment())
    if logger is not None and not signer.enabled:
        logger.warning(f"{KEY_FILE_ENV} is not set: this run is not authenticated (any peer can set a force)")
    return signer


# -- the lockstep path: MACs of raw-decoded messages (lss_ros.wire) ---------------------------------------
# Signer.key is read directly, not through Signer.mac_of: one call less per message (the plant signs ~20
# messages a step at N = 18, every controller checks the plant step).
_SIGNED_BYTES = wire.SIGNED_BYTES
_new = tuple.__new__


def signed(signer: Signer, fields):
    """``fields`` (a :mod:`lss_ros.wire` tuple) with its ``mac`` set (zeros when the run is unauthenticated)."""
    key = signer.key
    mac = NO_MAC if key is None else key.mac_of(_SIGNED_BYTES[type(fields)](fields))
    return _new(type(fields), (*fields[:-1], mac))


def wire_authentic(signer: Signer, fields) -> bool:
    """Whether a raw-decoded message (a :mod:`lss_ros.wire` tuple) carries the run's MAC."""
    key = signer.key
    return key is None or key.verify_of(fields.mac, _SIGNED_BYTES[type(fields)](fields))
