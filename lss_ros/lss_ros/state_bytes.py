"""The assembly state from its received bytes: its MAC checked before it is decoded.

The manager publishes each state as exactly the bytes its MAC covers (:func:`state_encoded`); a reader
checks them in a few µs (:func:`state_authentic_fast`) and any other serialization in full on its bytes
(:func:`state_authentic_bytes`), so a forged state costs a reader a MAC, not a decoding
(:mod:`lss_ros.authentic_reader`). The signing and the keys are :mod:`lss_ros.message_auth`'s.
"""

from __future__ import annotations

import struct

import numpy as np

from lss_core.auth import TOPIC, Signer
from lss_ros import ros_graph, wire
from lss_ros.message_auth import _object_key

_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")
_STATE_KIND: bytes | None = None
#: Substructures of a state read from raw bytes at most (a larger count is malformed here: refused).
MAX_STATE_SUBSTRUCTURES = 1_000_000


class _RawHeader:
    __slots__ = ("frame_id",)

    def __init__(self, frame_id: str) -> None:
        self.frame_id = frame_id


class _RawState:
    """What :func:`_object_key` reads of a state (``finished``, ``header.frame_id``), read from its bytes."""

    __slots__ = ("finished", "header")

    def __init__(self, finished: bool, frame_id: str) -> None:
        self.finished = finished
        self.header = _RawHeader(frame_id)


_RawState.__name__ = "AssemblyState"


def state_signed_bytes(data: bytes):
    """(what the MAC of an ``lss_msgs/AssemblyState`` covers, its MAC, finished, frame_id) read from its CDR bytes
    ``data`` without decoding it into an object, or None when they are not a well-formed state.

    The same bytes as :func:`lss_ros.cdr.signed_bytes_of` of the decoded message (the type's kind, the
    payload with ``header.frame_id`` empty and zeros for the alignment padding, the ``mac`` left out):
    about 10 µs where decoding and encoding again take about 110 µs, so a reader refuses a flood of
    forged states at the cost of its MACs (:func:`lss_ros.authentic_reader.message_check`).
    """
    view = memoryview(data)
    size = len(data)
    if size < 4 or bytes(view[:2]) != b"\x00\x01":
        return None
    out = bytearray(_state_kind())
    origin = len(out)
    u32 = _U32.unpack_from
    try:
        pos = 4  # the payload's start (the reader's alignment is relative to it, as the writer's to origin)

        def align(n):
            nonlocal pos
            pos += -(pos - 4) % n
            out.extend(bytes(-(len(out) - origin) % n))

        def string():
            nonlocal pos
            align(4)
            (n,) = u32(data, pos)
            if n < 1 or pos + 4 + n > size or data[pos + 4 + n - 1] != 0:
                raise ValueError("string")
            out.extend(view[pos : pos + 4 + n])
            text = bytes(view[pos + 4 : pos + 3 + n])
            pos += 4 + n
            return text

        # header: stamp, then frame_id (written empty in what the MAC covers)
        out.extend(view[pos : pos + 8])
        _STAMP.unpack_from(data, pos)
        pos += 8
        (n,) = u32(data, pos)
        if n < 1 or pos + 4 + n > size or data[pos + 4 + n - 1] != 0:
            return None
        frame_id = bytes(view[pos + 4 : pos + 3 + n]).decode("utf-8")
        pos += 4 + n
        out.extend(b"\x01\x00\x00\x00\x00")
        align(4)  # stage
        out.extend(view[pos : pos + 4])
        u32(data, pos)
        pos += 4
        align(4)
        (count,) = u32(data, pos)
        if count > MAX_STATE_SUBSTRUCTURES:
            return None
        out.extend(view[pos : pos + 4])
        pos += 4
        for _ in range(count):
            align(4)  # index
            u32(data, pos)
            out.extend(view[pos : pos + 4])
            pos += 4
            string()  # type_name
            align(4)
            (k,) = u32(data, pos)
            out.extend(view[pos : pos + 4])
            pos += 4
            if k:
                if pos + 4 * k > size:
                    return None
                out.extend(view[pos : pos + 4 * k])
                pos += 4 * k
            for _ in range(2):  # x_offset, attached_at
                align(8)
                _F64.unpack_from(data, pos)
                out.extend(view[pos : pos + 8])
                pos += 8
        align(8)  # stage_started_at
        _F64.unpack_from(data, pos)
        out.extend(view[pos : pos + 8])
        pos += 8
        string()  # plan
        if pos >= size or data[pos] > 1:
            return None
        finished = data[pos] == 1
        out.append(data[pos])
        pos += 1
        string()  # plan_hash
        if pos + 16 > size or any(view[pos + 16 :]) or size - pos - 16 > 3:
            return None
        mac = bytes(view[pos : pos + 16])
    except (struct.error, ValueError, IndexError):
        return None
    return bytes(out), mac, finished, frame_id


def state_authentic_bytes(signer: Signer, data: bytes, channel: str | None = None) -> bool:
    """Whether the CDR bytes ``data`` are an ``lss_msgs/AssemblyState`` with the run's MAC for ``channel``
    (default its topic), checked before any decoding (:func:`state_signed_bytes`): the same verdict as
    :func:`authentic` of the decoded message. Always true when the run is unauthenticated."""
    if not signer.enabled:
        return True
    found = state_signed_bytes(data)
    if found is None:
        return False
    signed, mac, finished, frame_id = found
    key = _object_key(signer, _RawState(finished, frame_id), channel or ros_graph.ASSEMBLY_STATE_TOPIC)
    return key.verify_of(mac, signed)


_EMPTY_FRAME_ID = b"\x01\x00\x00\x00\x00\x00\x00\x00"  # length 1, NUL, padding to 4: payload 8..16


def _state_kind() -> bytes:
    global _STATE_KIND
    if _STATE_KIND is None:
        from lss_msgs.msg import AssemblyState

        from lss_ros.message_layouts import layout_of

        _STATE_KIND = layout_of(AssemblyState).signed_kind
    return _STATE_KIND


def state_of_another_run(signer: Signer, data: bytes) -> bool:
    """Whether the CDR bytes ``data`` of an ``lss_msgs/AssemblyState`` name in their ``header.frame_id`` a run
    other than ``signer``'s (read from the bytes, about 1 µs, no MAC): the run's manager writes its run id
    there (:func:`lss_ros.message_auth.sign`), and a reader bound to a run checks a state with that run's
    key whatever the frame_id says, so such a state can only be refused or be the run's own state with its
    frame_id changed on the way. False when the signer knows no run (a host of no run yet takes a finished
    state of the run it names), the run is unauthenticated, or the bytes are too short to say (the MAC
    check then decides). A flood of forged states that do not name the run costs a reader this, not the
    MACs of :func:`state_authentic_fast` (8.4 µs) or the full checks' budget."""
    run_id = signer.run_id
    if run_id is None or not signer.enabled or len(data) < 16:
        return False
    n = int.from_bytes(data[12:16], "little")  # encapsulation 4 + header.stamp 8: frame_id's length here
    expected = _run_frame_id(run_id)
    return n != len(expected) or data[16 : 16 + n] != expected


_RUN_FRAME_IDS: dict[str, bytes] = {}


def _run_frame_id(run_id: str) -> bytes:
    found = _RUN_FRAME_IDS.get(run_id)
    if found is None:
        found = _RUN_FRAME_IDS[run_id] = run_id.encode("utf-8") + b"\x00"
    return found


def _frame_id_end(data: bytes) -> int | None:
    """Where a state's payload goes on after ``header.frame_id`` (its 4-aligned offset in ``data``), when the
    rest lies 8-aligned alike after an empty frame_id (then it is what the MAC covers after the header)."""
    if len(data) < 36 or data[:2] != b"\x00\x01":
        return None
    n = int.from_bytes(data[12:16], "little")
    after = 16 + n
    after += -(after - 4) % 4
    if n < 1 or after + 16 > len(data) or (after - 20) % 8:
        return None
    return after


def state_encoded(msg) -> bytes | None:
    """The signed state ``msg`` serialized as :func:`state_authentic_fast` takes it: the bytes its MAC covers
    (zero padding), after its ``header.frame_id``, then its MAC. None when its frame_id's length would
    move the rest off that alignment (then publish the object)."""
    signed = wire.signed_bytes_of(msg)
    frame = str(msg.header.frame_id).encode("utf-8") + b"\x00"
    head = bytearray(b"\x00\x01\x00\x00")
    head += signed[len(_state_kind()) : len(_state_kind()) + 8]
    head += len(frame).to_bytes(4, "little") + frame
    head += bytes(-(len(head) - 4) % 4)
    if (len(head) - 20) % 8:
        return None
    return bytes(head) + signed[len(_state_kind()) + 16 :] + np.asarray(msg.mac, dtype=np.uint8).tobytes()


def state_authentic_fast(signer: Signer, data: bytes, channel: str | None = None) -> bool | str:
    """Whether the CDR bytes ``data`` of an ``lss_msgs/AssemblyState`` are, as they came, the run's signed
    bytes for ``channel`` (default its topic) and its MAC (as :func:`state_encoded` writes them, Fast DDS's
    0-3 bytes of padding after): a few µs, no decoding. False says only that this check did not take
    them: a state serialized otherwise (rclpy's serializer leaves its buffer's bytes in the alignment
    padding) is checked by :func:`state_authentic_bytes`.

    A host that no run loaded yet (``signer`` bound to no run) also takes a finished state of the run it
    names (:func:`_object_key`): for bytes signed for the run their ``header.frame_id`` names, the answer
    is ``"if finished"``, and the decoded state is the run's only if it says so."""
    if not signer.enabled:
        return True
    after = _frame_id_end(data)
    if after is None:
        return False
    topic = channel or ros_graph.ASSEMBLY_STATE_TOPIC
    keys = [(signer.channel_key(TOPIC, topic), True)]
    if signer.run_id is None and signer.base is not None and after > 20:
        try:
            named = data[16 : int.from_bytes(data[12:16], "little") + 15].decode("ascii")
            keys.append((Signer(signer.base, named).channel_key(TOPIC, topic), "if finished"))
        except ValueError:
            pass
    head = _state_kind() + data[4:12] + _EMPTY_FRAME_ID
    for at in wire.mac_starts(data, lowest=after):
        signed, mac = head + data[after:at], data[at : at + 16]
        for key, verdict in keys:
            if key.verify_of(mac, signed):
                return verdict
    return False
