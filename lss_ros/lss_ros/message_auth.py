"""Which fields of each lss_msgs message and request are authenticated, and how (see :mod:`lss_core.auth`).

:func:`sign` sets a message's ``mac`` field, :func:`authentic` checks it.
Each kind lists every field that can change the run; the header stamp is
left out (it is derived from the step).
"""

from __future__ import annotations

import functools
import math
import struct
import time

import numpy as np
from lss_msgs.msg import (
    AssemblyState,
    ControlCommand,
    ControlCommandBatch,
    ControllerHostAnnouncement,
    PlantStep,
    StepAck,
    SubstructureMeasurement,
)
from lss_msgs.srv import AppendSubstructure, LoadController, ManagerControl, SwitchControlLaw, UnloadController

from lss_core.auth import ReplayGuard, Signer, canonical, new_nonce
from lss_ros import wire


def _state_fields(m):
    subs = [
        (int(s.index), s.type_name, [int(j) for j in s.neighbours], float(s.x_offset), float(s.attached_at))
        for s in m.substructures
    ]
    return (int(m.stage), m.plan, bool(m.finished), float(m.stage_started_at), subs)


def _parameters(params):
    """(name, type, value) of each rcl_interfaces/Parameter, the value as Python (lists as lists)."""
    from rclpy.parameter import parameter_value_to_python

    out = []
    for p in params:
        value = parameter_value_to_python(p.value)
        if hasattr(value, "tolist"):
            value = value.tolist()
        out.append((p.name, int(p.value.type), value if value is not None else ""))
    return out


def _freshness(m):
    """A request's nonce and issue time (both under its MAC: see lss_core.auth.ReplayGuard)."""
    return (int(m.nonce).to_bytes(8, "little"), int(m.issued_ns))  # uint64 as bytes: canonical ints are int64


def _batch_fields(host, hosted, substructure, step, u, law):
    """A command batch's fields, each array packed whole (one struct call, not one tagged value per item):
    length-prefixed by canonical(), so the encoding stays unambiguous; u bit for bit; laws NUL-separated
    (a CDR string holds no NUL)."""
    return (
        host,
        struct.pack(f"<{len(hosted)}I", *hosted),
        struct.pack(f"<{len(substructure)}I", *substructure),
        struct.pack(f"<{len(step)}Q", *step),
        struct.pack(f"<{len(u)}d", *u),
        _names(law),
    )


def _names(names) -> bytes:
    """Names NUL-separated (a CDR string holds no NUL, so the encoding is unambiguous)."""
    return b"\0".join(name.encode("utf-8") for name in names)


def _law_fields(laws, law_index):
    """A plant step's law names and its law indices, packed."""
    return (_names(laws), struct.pack(f"<{len(law_index)}H", *law_index))


#: message class -> (kind, fields of a message)
FIELDS = {
    ControlCommand: ("command", lambda m: (int(m.substructure), int(m.step), float(m.u), m.law)),
    SubstructureMeasurement: (
        "measurement",
        lambda m: (
            int(m.stage),
            int(m.substructure),
            int(m.step),
            float(m.y),
            float(m.ydot),
            float(m.tip_z),
            float(m.tip_zdot),
        ),
    ),
    StepAck: ("step_ack", lambda m: (int(m.step), bool(m.finish))),
    PlantStep: (
        "plant_step",
        lambda m: (
            int(m.step),
            int(m.stage),
            list(m.y),
            list(m.ydot),
            list(m.tip_z),
            list(m.u_applied),
            *_law_fields(m.laws, m.law_index),
        ),
    ),
    AssemblyState: ("assembly_state", _state_fields),
    ControlCommandBatch: (
        "command_batch",
        lambda m: _batch_fields(m.host, m.hosted, m.substructure, m.step, m.u, m.law),
    ),
    ControllerHostAnnouncement: (
        "controller_host",
        lambda m: (m.node, m.substructures, [int(i) for i in m.served], int(m.incarnation)),
    ),
    AppendSubstructure.Request: ("append_substructure", lambda m: (m.type_name, *_freshness(m))),
    LoadController.Request: (
        "load_controller",
        lambda m: (m.node_name, m.node_namespace, _parameters(m.parameters), *_freshness(m)),
    ),
    UnloadController.Request: ("unload_controller", lambda m: (int(m.unique_id), *_freshness(m))),
    ManagerControl.Request: ("control", lambda m: (m.command, *_freshness(m))),
    SwitchControlLaw.Request: (
        "switch_law",
        lambda m: (
            int(m.substructure),
            m.law,
            list(m.param_names),
            [float(v) for v in m.param_values],
            int(m.strictness),
            int(m.at_step),
            *_freshness(m),
        ),
    ),
}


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
    kind, fields = FIELDS[type(msg)]
    if signer.enabled and isinstance(msg, REQUESTS):
        msg.nonce, msg.issued_ns = new_nonce(), time.time_ns()
    msg.mac = np.frombuffer(signer.mac(kind, *fields(msg)), dtype=np.uint8)
    return msg


def authentic(signer: Signer, msg) -> bool:
    """Whether ``msg.mac`` is the run's MAC of the message (always true when the run is unauthenticated)."""
    if not signer.enabled:
        return True
    kind, fields = FIELDS[type(msg)]
    return signer.verify(np.asarray(msg.mac, dtype=np.uint8).tobytes(), kind, *fields(msg))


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


# -- the lockstep path: MACs of raw-decoded messages (lss_ros.wire), packed in one struct call -----------
# Each packer writes exactly what lss_core.auth.canonical writes for the kind's fields (the tests compare
# them); a NaN is first made the one NaN canonical() uses.
def _kind(kind: str) -> bytes:
    data = kind.encode("ascii")
    return b"s" + struct.pack("<I", len(data)) + data


_MEASUREMENT_KIND, _COMMAND_KIND, _ACK_KIND, _STEP_KIND = (
    _kind(k) for k in ("measurement", "command", "step_ack", "plant_step")
)
_MEASUREMENT_FIELDS = struct.Struct("<" + "cq" * 3 + "cd" * 4)
_COMMAND_FIELDS = struct.Struct("<cqcqcdcI")
_ACK_FIELDS = struct.Struct("<cq2s")


def _f(x: float) -> float:
    return math.nan if x != x else x


def measurement_canonical(m: wire.Measurement) -> bytes:
    return _MEASUREMENT_KIND + _MEASUREMENT_FIELDS.pack(
        b"i", m.stage, b"i", m.substructure, b"i", m.step,
        b"f", _f(m.y), b"f", _f(m.ydot), b"f", _f(m.tip_z), b"f", _f(m.tip_zdot),
    )  # fmt: skip


def command_canonical(c: wire.Command) -> bytes:
    law = c.law.encode("utf-8")
    return _COMMAND_KIND + _COMMAND_FIELDS.pack(b"i", c.substructure, b"i", c.step, b"f", _f(c.u), b"s", len(law)) + law


def ack_canonical(a: wire.Ack) -> bytes:
    return _ACK_KIND + _ACK_FIELDS.pack(b"i", a.step, b"b1" if a.finish else b"b0")


@functools.lru_cache(maxsize=64)
def _float_list(n: int) -> struct.Struct:
    """canonical() of a list of n floats: ``l``, the count, then ``f`` and the double of each."""
    return struct.Struct("<cI" + "cd" * n)


def _float_list_canonical(values) -> bytes:
    n = len(values)
    items = [b"f"] * (2 * n)
    # The values straight into every second place (a NaN, rare, first made canonical()'s one NaN):
    # 4 us for a plant step's four arrays at N = 18, against 23 us with one generator over the pairs.
    items[1::2] = [_f(float(v)) for v in values] if any(map(math.isnan, values)) else values
    return _float_list(n).pack(b"l", n, *items)


def plant_step_canonical(p: wire.PlantStep) -> bytes:
    out = [_STEP_KIND, struct.pack("<cqcq", b"i", p.step, b"i", p.stage)]
    for values in (p.y, p.ydot, p.tip_z, p.u_applied):
        out.append(_float_list_canonical(values))
    for field in _law_fields(p.laws, p.law_index):
        out.append(struct.pack("<cI", b"y", len(field)) + field)
    return b"".join(out)


def command_batch_canonical(b: wire.CommandBatch) -> bytes:
    return canonical("command_batch", _batch_fields(b.host, b.hosted, b.substructure, b.step, b.u, b.law))


#: wire tuple type -> its canonical encoder
_CANONICAL = {
    wire.Measurement: measurement_canonical,
    wire.Command: command_canonical,
    wire.Ack: ack_canonical,
    wire.PlantStep: plant_step_canonical,
    wire.CommandBatch: command_batch_canonical,
}


def signed(signer: Signer, fields):
    """``fields`` (a :mod:`lss_ros.wire` tuple) with its ``mac`` set."""
    cls = type(fields)
    return cls(*fields[:-1], signer.mac_of(_CANONICAL[cls](fields)))


def wire_authentic(signer: Signer, fields) -> bool:
    """Whether a raw-decoded message (a :mod:`lss_ros.wire` tuple) carries the run's MAC."""
    return not signer.enabled or signer.verify_of(fields.mac, _CANONICAL[type(fields)](fields))
