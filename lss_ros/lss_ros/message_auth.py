"""The MACs of lss_msgs messages, requests, answers and diagnostics (see :mod:`lss_core.auth`).

:func:`sign` sets a message object's ``mac`` field, :func:`authentic` checks it;
:func:`signed` and :func:`wire_authentic` do the same for the lockstep path's
:mod:`lss_ros.wire` tuples. A MAC covers a tag naming the channel and the
direction (:func:`lss_core.auth.channel_tag`), then the message's type name and
its CDR bytes but the ``mac`` field (:mod:`lss_ros.message_layouts` says
exactly which bytes): every field, the header's stamp too, and none of what the
transport adds. It is made with the run's key (``HMAC(key, "lss run " +
run_id)``, :meth:`lss_core.auth.RunKey.for_run`). A message object and its wire
tuple have the same MAC.

The channel:

- a message on a topic is bound to its topic (:func:`topic_of`: each type
  goes on one topic, or one per substructure named by its ``substructure``
  field); a reader that knows the topic it read passes it (``channel=``), so
  a message moved to another topic of the same type is refused;
- a request is bound to its service (``service=``; AppendSubstructure and
  SwitchControlLaw have one each, :func:`service_of`), so a ``pause`` signed for
  ``/lss/plant/control`` is refused at ``/lss/assembly_manager/control``;
- a server's answer (:func:`sign_answer`) is bound to the service, the
  direction and the request's nonce: a client takes only the answer to its own
  request from a holder of the key (:func:`answer_refusal`);
- a host's ``list_controllers`` answer (:func:`list_answer`) is signed for the
  run its request names and says the host's incarnation: a live host's word,
  which a replayed announcement is not (the manager takes an announcement once
  the host's own answer names its incarnation), and the runs that asked a host
  of no run yet are the only ones whose finished state it takes
  (:func:`run_asked`);
- the plant's ``/diagnostics`` status carries its MAC and a sequence number in
  two ``KeyValue`` s (:func:`signed_diagnostics`, :class:`DiagnosticsReader`):
  a status that is forged, replayed or of another run is dropped.
"""

from __future__ import annotations

import itertools
import os
import time
import weakref

import numpy as np
from lss_msgs.srv import (
    AppendSubstructure,
    ListControllers,
    LoadController,
    ManagerControl,
    SwitchControlLaw,
    UnloadController,
)

from lss_core.auth import ANSWER, MAC_BYTES, NO_MAC, REQUEST, TOPIC, ReplayGuard, RunKey, Signer, new_nonce
from lss_ros import ros_graph, wire

#: The request types: each signed one gets a new nonce and issue time (:func:`sign`), checked by
#: :func:`request_refusal`.
REQUESTS = (
    AppendSubstructure.Request,
    ListControllers.Request,
    LoadController.Request,
    UnloadController.Request,
    ManagerControl.Request,
    SwitchControlLaw.Request,
)
#: This process's memory of the requests it took (every server of the process shares it: a nonce is
#: random and used once, whatever the service).
_GUARD = ReplayGuard()
#: A request of these types names no service of its own: a server that passes none (a call site not yet
#: given ``service=``) takes it signed for any of these (or for none, as before services were bound).
_SERVICES_OF_UNBOUND = {ManagerControl.Request: (ros_graph.PLANT_CONTROL_SERVICE, ros_graph.MANAGER_CONTROL_SERVICE)}


def service_of(request) -> str | None:
    """The one service a request of this type goes to (None: several, the caller names it)."""
    if isinstance(request, AppendSubstructure.Request):
        return ros_graph.APPEND_SERVICE
    if isinstance(request, SwitchControlLaw.Request) and int(request.substructure) >= 1:
        return ros_graph.switch_law_service(int(request.substructure))
    return None  # (a switch for substructure 0, "this controller": its server names its service)


_OBJECT_TOPICS = {
    "AssemblyState": lambda m: ros_graph.ASSEMBLY_STATE_TOPIC,
    "ControllerHostAnnouncement": lambda m: ros_graph.CONTROLLER_HOSTS_TOPIC,
    "PlantStep": lambda m: ros_graph.PLANT_STEP_TOPIC,
    "StepAck": lambda m: ros_graph.STEP_ACK_TOPIC,
    "ControlCommandBatch": lambda m: ros_graph.COMMAND_BATCH_TOPIC,
    "ControlCommand": lambda m: ros_graph.control_topic(int(m.substructure)),
    "SubstructureMeasurement": lambda m: ros_graph.measurement_topic(int(m.substructure)),
}


def topic_of(msg) -> str | None:
    """The topic a message (an rclpy object or a :mod:`lss_ros.wire` tuple) goes on; None: a type of no topic here."""
    found = _OBJECT_TOPICS.get(type(msg).__name__)
    if found is None:
        found = _OBJECT_TOPICS.get(_WIRE_NAMES.get(type(msg), ""))
    return found(msg) if found is not None else None


_WIRE_NAMES = {cls: codec.layout.type_name.rsplit("/", 1)[1] for cls, codec in wire.CODECS.items()}


def _announcement(msg) -> bool:
    return type(msg).__name__ == "ControllerHostAnnouncement"


def _object_key(signer: Signer, msg, channel: str | None) -> RunKey | None:
    """The key that signs (and checks) ``msg``: bound to its channel, or unbound if it has none."""
    if isinstance(msg, REQUESTS):
        service = channel or service_of(msg)
        return signer.key if service is None else signer.channel_key(REQUEST, service)
    topic = channel or topic_of(msg)
    if signer.run_id is None and signer.base is not None and type(msg).__name__ == "AssemblyState" and msg.finished:
        # A host that no run loaded yet (it joins on its first load) still learns that the run it waits
        # for is over: the state names its run in header.frame_id, which the MAC does not cover but the
        # key does (a replay of an earlier run's final state can end a host that waits: availability only).
        try:
            return Signer(signer.base, str(msg.header.frame_id)).channel_key(TOPIC, topic)
        except ValueError:
            pass
    if _announcement(msg):
        # A host announces itself before it knows the run (an external host learns it from its first
        # load): its announcement is signed with the key file's key, bound to the topic, to no run.
        return signer.base_channel_key(TOPIC, topic)
    return signer.key if topic is None else signer.channel_key(TOPIC, topic)


def _tag(direction, channel, nonce=0):
    from lss_core.auth import channel_tag

    return channel_tag(direction, channel, nonce)


def _mac_array(mac: bytes):
    return np.frombuffer(mac, dtype=np.uint8)


def sign(signer: Signer, msg, channel: str | None = None):
    """Set ``msg.mac`` (zeros when the run is unauthenticated); returns ``msg``.

    ``channel``: the topic or service it goes to (default :func:`topic_of` / :func:`service_of`; a
    ManagerControl, LoadController or UnloadController request names its service). A request is given
    a new nonce and the wall clock first (and a load the signer's run id): sign each request once,
    and sign a new one to ask again (the same request sent twice is refused as replayed).
    """
    if not signer.enabled:
        msg.mac = _mac_array(NO_MAC)
        return msg
    if isinstance(msg, REQUESTS):
        msg.nonce, msg.issued_ns = new_nonce(), time.time_ns()
        if isinstance(msg, (LoadController.Request, ListControllers.Request)):
            msg.run_id = signer.run_id or ""
    if type(msg).__name__ == "AssemblyState":
        msg.header.frame_id = signer.run_id or ""  # the run it is of, for a host that joins no run yet
    msg.mac = _mac_array(_object_key(signer, msg, channel).mac_of(wire.signed_bytes_of(msg)))
    return msg


def authentic(signer: Signer, msg, channel: str | None = None) -> bool:
    """Whether ``msg.mac`` is the run's MAC of the message on ``channel`` (default :func:`topic_of`).

    Always true when the run is unauthenticated.
    """
    if not signer.enabled:
        return True
    key = _object_key(signer, msg, channel)
    return key.verify_of(np.asarray(msg.mac, dtype=np.uint8).tobytes(), wire.signed_bytes_of(msg))


def request_refusal(
    signer: Signer, request, guard: ReplayGuard | None = None, service: str | None = None, incarnation=None
) -> str | None:
    """None if a server may act on ``request`` at ``service``, else why it is refused (the text for the response).

    Refused: a MAC that is not the run's for ``service`` (default :func:`service_of`), a nonce this
    process took before, an issue time outside the window (:class:`lss_core.auth.ReplayGuard`). A
    load (LoadController) names its run: a host that knows no run yet joins the run of the first
    load it takes (its signer, shared by the process's nodes, :meth:`lss_core.auth.Signer.join_run`),
    and refuses a load for another run; ``incarnation``: the host's, which the load must name (a load
    an earlier run sent to an earlier host, replayed, names another). Call it once per request. An
    unauthenticated run refuses nothing.
    """
    if not signer.enabled:
        return None
    joining = None
    if isinstance(request, LoadController.Request):
        asked = str(request.run_id)
        if signer.run_id is not None and asked != signer.run_id:
            return f"refused: the load is for run {asked or '(none)'}, this host serves run {signer.run_id}"
        if signer.run_id is None and asked:
            try:
                joining = Signer(signer.base, asked)
            except ValueError:
                return f"refused: the load's run_id {asked[:40]!r} is not a run id"
        # A host joins a run only on a load that names this host's incarnation (fresh in every process):
        # an earlier run's load to an earlier host, replayed, cannot make it join that run.
        named = int(request.incarnation)
        if incarnation is not None and (named or joining is not None) and named != int(incarnation):
            return (
                f"refused: the load is for incarnation {named} of this host, not {int(incarnation)} "
                "(an earlier run's load, replayed?)"
            )
    checker = joining or signer
    if not _request_authentic(checker, request, service):
        return "refused: the request is not signed with the run's key"
    refused = (guard or _GUARD).check(int(request.nonce), int(request.issued_ns), time.time_ns())
    if refused is None and joining is not None:
        signer.join_run(joining.run_id)
    return refused


def _request_authentic(signer: Signer, request, service: str | None) -> bool:
    if service is not None or service_of(request) is not None:
        return authentic(signer, request, service)
    # A call site that names no service (kept working until every server passes service=).
    if authentic(signer, request, None):
        return True
    return any(authentic(signer, request, s) for s in _SERVICES_OF_UNBOUND.get(type(request), ()))


def sign_answer(signer: Signer, response, request, service: str | None = None):
    """Set ``response.mac``: the server's answer to ``request`` at ``service`` (default :func:`service_of`),
    bound to the request's nonce; returns ``response``. Zeros when the run is unauthenticated."""
    if not signer.enabled:
        response.mac = _mac_array(NO_MAC)
        return response
    response.mac = _mac_array(_answer_key(signer, request, service).mac_of(wire.signed_bytes_of(response)))
    return response


def answer_refusal(signer: Signer, response, request, service: str | None = None) -> str | None:
    """None if ``response`` is the run's answer to ``request`` (as signed and sent) at ``service``, else why not.

    An answer that is unsigned, forged, of another run or service, or to another request (another
    nonce) is refused: a client acts on none of it. An unauthenticated run refuses nothing.
    """
    if not signer.enabled:
        return None
    if response is None:
        return "no answer"
    mac = np.asarray(response.mac, dtype=np.uint8).tobytes()
    if _answer_key(signer, request, service).verify_of(mac, wire.signed_bytes_of(response)):
        return None
    where = service or service_of(request) or "the service"
    unsigned = " (unsigned)" if mac == NO_MAC else ""
    return f"the answer from {where} is not signed with the run's key{unsigned}: not taken (a rogue server?)"


def _answer_key(signer: Signer, request, service: str | None) -> RunKey:
    where = service or service_of(request) or ""
    return signer.key.prefixed(_tag(ANSWER, where, int(request.nonce)))


def answering(signer: Signer, handler, service: str):
    """``handler(request, response)`` of the server of ``service``, its every answer signed (:func:`sign_answer`).

    For ``node.create_service(Type, service, message_auth.answering(signer, self._on_x, service))``:
    the handler checks the request itself (:func:`request_refusal`, ``service=``), as before.
    """

    def serve(request, response):
        return sign_answer(signer, handler(request, response), request, service)

    return serve


#: For each host signer that knows no run yet: the runs whose signed, fresh list_controllers request named
#: its incarnation (:func:`list_answer`), i.e. the runs that are waiting for that host now.
_ASKING_RUNS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def run_asked(signer: Signer, run_id: str) -> bool:
    """Whether the run ``run_id`` asked this host (``signer``: a host's, :func:`list_answer`) by a signed, fresh
    request naming its incarnation: a host of no run yet takes a finished state only of such a run (a
    recorder's replay of an earlier run's final state names a run that never asked this host process)."""
    return str(run_id) in _ASKING_RUNS.get(signer, ())


def list_refusal(signer: Signer, request, service: str, incarnation: int) -> tuple[Signer, str | None]:
    """(the signer of the answer, None or why refused) for a host's ``list_controllers`` ``request`` at ``service``.

    A request is taken when it is signed for the run it names (``run_id``; '' signs with the key file's
    key alone), fresh (its nonce never seen, issued within the window: :class:`lss_core.auth.ReplayGuard`)
    and names this host's ``incarnation`` or 0 (a tool that read no announcement). A host that serves a
    run answers only that run's requests. The answer is signed for the run that asked (its client checks
    it with its own key and id), and for this host's own key when the MAC did not verify (then nobody
    but a holder of the host's key can take it). A request that names the incarnation makes its run one
    that asked (:func:`run_asked`). Unauthenticated: (signer, None).
    """
    if not signer.enabled:
        return signer, None
    asked = str(request.run_id)
    try:
        checker = Signer(signer.base, asked) if asked else Signer(signer.base)
    except ValueError:
        return signer, f"refused: the request's run_id {asked[:40]!r} is not a run id"
    if not authentic(checker, request, service):
        return signer, "refused: the request is not signed with the run's key"
    if signer.run_id is not None and asked != signer.run_id:
        return checker, f"refused: the request is for run {asked or '(none)'}, this host serves run {signer.run_id}"
    named = int(request.incarnation)
    if named and named != int(incarnation):
        return checker, (
            f"refused: the request is for incarnation {named} of this host, not {int(incarnation)} "
            "(an earlier run's request, replayed?)"
        )
    refused = _GUARD.check(int(request.nonce), int(request.issued_ns), time.time_ns())
    if refused is None and named and asked and signer.run_id is None:
        _ASKING_RUNS.setdefault(signer, set()).add(asked)
    return checker, refused


def list_answer(signer: Signer, request, response, service: str, incarnation: int, rows):
    """A host's signed answer to ``list_controllers`` (lss_msgs/srv/ListControllers) at ``service``; returns it.

    ``rows``: (full node name, unique id, substructure) of each controller the host holds;
    ``incarnation``: the host's (its announcement's), always in the answer. The request is checked by
    :func:`list_refusal`: refused, the answer says why (``success`` false, empty lists); the answer is
    signed for the run the request names (:func:`sign_answer`, bound to the service and the nonce).
    """
    answer_signer, refused = list_refusal(signer, request, service, incarnation)
    response.incarnation = int(incarnation)
    response.success = refused is None
    response.error_message = refused or ""
    if refused is None:
        response.full_node_names = [str(r[0]) for r in rows]
        response.unique_ids = [int(r[1]) for r in rows]
        response.substructures = [int(r[2]) for r in rows]
    return sign_answer(answer_signer, response, request, service)


def call_async(signer: Signer, client, request, service: str | None = None, logger=None, on_forged=None):
    """``client.call_async(request)`` (``request`` signed already) whose future completes with an authentic answer.

    An answer that is not the run's to this request (:func:`answer_refusal`: a rogue server of the
    same service name that answers first, unsigned or forged) is dropped and the future waits on
    for the real one: a rogue's ``ok = false`` neither fails the caller nor hides the real answer.
    ``logger``: says the first dropped answer; the future's ``forged`` counts them, and ``on_forged()``
    is called for each (a node's counters). ``service``:
    default the client's service name. Unauthenticated: ``client.call_async(request)``.
    """
    if not signer.enabled:
        return client.call_async(request)
    from rclpy.task import Future

    where = service or getattr(client, "service_name", client.srv_name)

    class AuthenticAnswer(Future):
        forged = 0

        def set_result(self, response):
            why = answer_refusal(signer, response, request, where)
            if why is None:
                super().set_result(response)
                return
            self.forged += 1
            if on_forged is not None:
                on_forged()
            if logger is not None and self.forged == 1:
                logger.warning(f"{why}; waiting for the real answer")

    plain = client.call_async(request)
    guarded = AuthenticAnswer()
    # rclpy 7.1.6 keeps each request's future by sequence number and completes it with the first
    # answer (executors.py _take_client, and the EventsExecutor the same way): the guarded future
    # takes the plain one's place, so a forged answer leaves the request pending.
    with client._lock:
        for seq, future in client._pending_requests.items():
            if future is plain:
                client._pending_requests[seq] = guarded
                break
    guarded.add_done_callback(client.remove_pending_request)
    plain.cancel()
    return guarded


def decode_assembly_state(raw: bytes):
    """An ``lss_msgs/AssemblyState`` from its CDR bytes (as a bag records it), for a tool to check with :func:`authentic`."""
    from lss_msgs.msg import AssemblyState
    from rclpy.serialization import deserialize_message

    return deserialize_message(raw, AssemblyState)


_PROCESS_SIGNERS: dict = {}


def node_signer(logger=None) -> Signer:
    """The signer of a node process, from ``$LSS_RUN_KEY_FILE`` and ``$LSS_RUN_ID`` (ValueError on a bad one).

    Every node of a process gets the same :class:`lss_core.auth.Signer` (for the same variables): a
    controller host and the controllers it loads sign for the run the host joins.
    """
    from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV, run_id_from_environment

    env = (os.environ.get(KEY_FILE_ENV, ""), os.environ.get(RUN_ID_ENV, ""))
    signer = _PROCESS_SIGNERS.get(env)
    if signer is None:
        signer = _PROCESS_SIGNERS[env] = Signer(RunKey.from_environment(), run_id_from_environment())
    if logger is not None and not signer.enabled:
        logger.warning(f"{KEY_FILE_ENV} is not set: this run is not authenticated (any peer can set a force)")
    return signer


# -- the lockstep path: MACs of raw-decoded messages (lss_ros.wire) ---------------------------------------
# The key bound to a message's topic comes from the signer's cache; the MAC is then what it was unbound
# (the tag's hash state is computed once per topic): the plant signs ~20 messages a step at N = 18.
_SIGNED_BYTES = wire.SIGNED_BYTES
_new = tuple.__new__
_FIXED_TOPICS = {
    wire.PlantStep: ros_graph.PLANT_STEP_TOPIC,
    wire.Ack: ros_graph.STEP_ACK_TOPIC,
    wire.CommandBatch: ros_graph.COMMAND_BATCH_TOPIC,
}
#: Substructure topics whose bound keys a signer keeps (a forged index beyond is computed, not kept).
_MAX_CACHED_SUBSTRUCTURE = 10_000
_PER_SUBSTRUCTURE = {wire.Command: ros_graph.control_topic, wire.Measurement: ros_graph.measurement_topic}


def _wire_key(signer: Signer, fields, channel: str | None) -> RunKey:
    cls = type(fields)
    if channel is None:
        channel = _FIXED_TOPICS.get(cls)
        if channel is None:
            i = int(fields.substructure)
            if i > _MAX_CACHED_SUBSTRUCTURE:  # a forged index: not worth a cache entry
                return signer.key.prefixed(_tag(TOPIC, _PER_SUBSTRUCTURE[cls](i)))
            cache = signer._channels
            found = cache.get((cls, i))
            if found is None:
                found = cache[(cls, i)] = signer.channel_key(TOPIC, _PER_SUBSTRUCTURE[cls](i))
            return found
    return signer.channel_key(TOPIC, channel)


def signed(signer: Signer, fields, channel: str | None = None):
    """``fields`` (a :mod:`lss_ros.wire` tuple) with its ``mac`` set for its topic (zeros when unauthenticated)."""
    if signer.key is None:
        return _new(type(fields), (*fields[:-1], NO_MAC))
    mac = _wire_key(signer, fields, channel).mac_of(_SIGNED_BYTES[type(fields)](fields))
    return _new(type(fields), (*fields[:-1], mac))


def signed_encoded(signer: Signer, fields, channel: str | None = None) -> bytes:
    """``CODECS[type(fields)].encode(signed(signer, fields, channel))`` with one encoding instead of two
    (:func:`lss_ros.wire.encoded_with_mac`: a message is the bytes its MAC covers, re-framed, and its MAC)."""
    if signer.key is None:
        return wire.CODECS[type(fields)].encode(_new(type(fields), (*fields[:-1], NO_MAC)))
    sb = _SIGNED_BYTES[type(fields)](fields)
    return wire.encoded_with_mac(fields, sb, _wire_key(signer, fields, channel).mac_of(sb))


def wire_authentic(signer: Signer, fields, channel: str | None = None, data: bytes | None = None) -> bool:
    """Whether a raw-decoded message (a :mod:`lss_ros.wire` tuple) carries the run's MAC for ``channel``
    (the topic it was read on; default the one its fields name, :func:`topic_of`).

    ``data``: the bytes ``fields`` was decoded from: the MAC is checked against them as they came (no
    encoding of the fields, :func:`lss_ros.wire.signed_bytes_in`) when they are the payload and the MAC,
    else against the fields encoded again, as without ``data``."""
    if signer.key is None:
        return True
    if type(fields) in _PER_SUBSTRUCTURE and channel is None and not 0 < fields.substructure < 2**32:
        return False
    key = _wire_key(signer, fields, channel)
    if data is not None:
        raw = wire.signed_bytes_in(fields, data)
        if raw is not None and key.verify_of(fields.mac, raw):
            return True
    return key.verify_of(fields.mac, _SIGNED_BYTES[type(fields)](fields))


def bytes_authentic(signer: Signer, cls, data: bytes, channel: str | None = None) -> bool:
    """Whether the serialized message ``data`` of the :mod:`lss_ros.wire` type ``cls`` (one of the fixed topics:
    a plant step, an ack, a command batch) is, as it came, the run's signed bytes for ``channel`` (default
    the type's topic) and its MAC, checked before any decoding: a MAC for each place the MAC can end at
    (one, or up to four when the message ends in zero bytes), 2-3 µs each for a small step.

    This is the layout :func:`signed_encoded` writes (the run's nodes publish these messages so): the MAC's
    16 bytes end the payload, then 0-3 zero bytes of the transport's padding. False says only that this
    check did not take ``data``: a message serialized otherwise is checked by :func:`wire_authentic` on its
    decoded fields."""
    if signer.key is None:
        return True
    key = signer.channel_key(TOPIC, channel or _FIXED_TOPICS[cls])
    return _mac_ends(key, wire.SIGNED_KINDS[cls], data)


def _mac_ends(key: RunKey, kind: bytes, data: bytes) -> bool:
    """Whether ``data`` is an encapsulation, a payload and its MAC under ``key`` of ``kind`` + that payload,
    then 0-3 zero bytes (:func:`bytes_authentic`)."""
    if len(data) < 20 or data[:2] != wire.ENCAPSULATION[:2]:
        return False
    return any(key.verify_of(data[at : at + 16], kind + data[4:at]) for at in wire.mac_starts(data))


def announcement_encoded(msg) -> bytes:
    """A signed ``lss_msgs/ControllerHostAnnouncement`` serialized as the bytes its MAC covers and its MAC (a
    host publishes it so), for :func:`announcement_bytes_authentic` to check before decoding. The same
    message as ``rclpy.serialization.serialize_message`` gives, but for the alignment padding (zeros)."""
    from lss_ros.message_layouts import layout_of

    kind = layout_of(type(msg)).signed_kind
    signed = wire.signed_bytes_of(msg)
    return b"".join((wire.ENCAPSULATION, signed[len(kind) :], np.asarray(msg.mac, dtype=np.uint8).tobytes()))


def announcement_bytes_authentic(signer: Signer, data: bytes, channel: str | None = None) -> bool:
    """Whether ``data`` is, as it came, a controller-host announcement as :func:`announcement_encoded` writes
    it, signed with the key file's key for ``channel`` (default /lss/controller_hosts): a few µs, no
    decoding. False says only that this check did not take it (see :func:`authentic`)."""
    if not signer.enabled:
        return True
    if signer.base is None:
        return False
    from lss_msgs.msg import ControllerHostAnnouncement

    from lss_ros.message_layouts import layout_of

    key = signer.base_channel_key(TOPIC, channel or ros_graph.CONTROLLER_HOSTS_TOPIC)
    return _mac_ends(key, layout_of(ControllerHostAnnouncement).signed_kind, data)


# -- /diagnostics (diagnostic_msgs has no mac field: two KeyValues carry it) ----------------------------
#: The KeyValue of a signed status that holds its sequence number (under the MAC), then the one with the MAC.
DIAGNOSTICS_SEQUENCE_KEY = "lss_sequence"
DIAGNOSTICS_MAC_KEY = "lss_mac"
#: A publisher's statuses are numbered from its start's wall clock in µs on: a restarted one goes on above.
_DIAGNOSTICS_SEQUENCE = itertools.count(time.time_ns() // 1000)


def _diagnostics_bytes(stamp, status) -> bytes:
    return (
        int(stamp.sec).to_bytes(8, "little", signed=True)
        + int(stamp.nanosec).to_bytes(4, "little")
        + (wire.signed_bytes_of(status))
    )


def signed_diagnostics(signer: Signer, array, topic: str = ros_graph.DIAGNOSTICS_TOPIC):
    """``array`` (a diagnostic_msgs/DiagnosticArray) with each status signed; returns it.

    Each status gets two more values: :data:`DIAGNOSTICS_SEQUENCE_KEY` (a number that grows with every
    status the process signs) and :data:`DIAGNOSTICS_MAC_KEY` (the MAC in hex, of the run, the topic,
    the array's stamp and the status with its sequence number). Unauthenticated: left as it is.
    """
    if not signer.enabled:
        return array
    from diagnostic_msgs.msg import KeyValue

    key = signer.channel_key(TOPIC, topic)
    for st in array.status:
        st.values = [*st.values, KeyValue(key=DIAGNOSTICS_SEQUENCE_KEY, value=str(next(_DIAGNOSTICS_SEQUENCE)))]
        mac = key.mac_of(_diagnostics_bytes(array.header.stamp, st))
        st.values = [*st.values, KeyValue(key=DIAGNOSTICS_MAC_KEY, value=mac.hex())]
    return array


class DiagnosticsReader:
    """Takes the statuses of a /diagnostics array that are the run's own (:func:`signed_diagnostics`).

    :meth:`statuses` returns the authentic statuses of an array, their two signature values removed,
    and drops (counts in :attr:`refused`) every status that is unsigned, forged, of another run or
    topic, or not newer than the last one taken of its name (a replay). Unauthenticated: every status.
    """

    def __init__(self, signer: Signer, topic: str = ros_graph.DIAGNOSTICS_TOPIC) -> None:
        self.signer = signer
        self.topic = topic
        #: Statuses dropped so far.
        self.refused = 0
        self._last: dict[str, int] = {}

    def statuses(self, array) -> list:
        if not self.signer.enabled:
            return list(array.status)
        key = self.signer.channel_key(TOPIC, self.topic)
        good = []
        for st in array.status:
            values = list(st.values)
            if len(values) < 2 or values[-1].key != DIAGNOSTICS_MAC_KEY or values[-2].key != DIAGNOSTICS_SEQUENCE_KEY:
                self.refused += 1
                continue
            mac_kv = values.pop()
            st.values = values
            try:
                mac = bytes.fromhex(mac_kv.value)
                sequence = int(values[-1].value)
            except ValueError:
                self.refused += 1
                continue
            if len(mac) != MAC_BYTES or not key.verify_of(mac, _diagnostics_bytes(array.header.stamp, st)):
                self.refused += 1
                continue
            if sequence <= self._last.get(st.name, -1):
                self.refused += 1
                continue
            self._last[st.name] = sequence
            st.values = values[:-1]
            good.append(st)
        return good
