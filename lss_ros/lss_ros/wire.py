"""The lockstep messages in their serialized (CDR) form, encoded and decoded with ``struct``.

The lockstep path never builds a Python message object: the plant, the
controllers and the assembly manager publish bytes (rclpy's ``publish``
takes an already-serialized message) and read raw subscriptions
(``raw=True``). A message object costs about 25 µs per delivery here, the
bytes about 8 µs (measured with 18 topics each way in one process).

Each message's tuple, encoder, decoders and signed bytes are derived from
its field table in :mod:`lss_ros.message_layouts` (the CDR layout is
described there). The encoders write an empty ``header.frame_id`` (the
project's nodes always do); the decoders read any frame_id (a foreign
publisher's) on a general path that reads field by field, and take a fast
path when it is empty: the fixed-size fields in one ``struct`` each, and a
plant step's four arrays in one. Between processes Fast DDS pads a payload
to a multiple of 4 bytes (a 77-byte command arrives as 80 bytes, the
encapsulation options still ``00 00``): the decoders read past up to 3
trailing bytes, on the fast path as on the general one.
:func:`signed_bytes` (a wire tuple) and :func:`signed_bytes_of` (an rclpy
message object) give the bytes its MAC covers: the same for the same
message. ``tests/lockstep/test_wire.py`` checks every encoder and decoder
against rclpy's own serialization.
"""

from __future__ import annotations

import collections
import math
import struct

import numpy as np

from lss_ros import message_layouts as layouts
from lss_ros.cdr import (
    _CDR_LE,
    _EMPTY_FRAME_ID,
    _HEADER,
    _MAX_PADDING,
    _NS,
    _NUL,
    _U32,
    ENCAPSULATION,
    DecodeError,
    _bool_offsets,
    _groups,
    _new,
    _Reader,
    _reader,
    _Run,
    _value_writer,
    _Writer,
    mac_starts,
    signed_bytes_of,  # noqa: F401 - part of this module's API (message_auth signs objects)
)
from lss_ros.message_layouts import PRIMITIVES, Layout, fixed_format, item_type, size_of


# -- a lockstep message's codec, from its field table --------------------------------------------------------
class _Codec:
    """Encoder, decoders and signed bytes of one lockstep message, all built from its field table.

    ``general`` reads field by field (any frame_id); ``decode`` takes a fast path when the frame_id
    is empty, by the table's shape: every field of fixed size (one struct for the message); one
    string among fixed-size fields (a struct up to its length, then the rest); anything else (a
    struct for the fixed-size head, then runs of same-typed sequences in one struct each, strings,
    ...). ``encode`` writes the message, ``signed_bytes`` what its MAC covers.
    """

    def __init__(self, layout: Layout, cls) -> None:
        self.layout, self.cls = layout, cls
        fixed, rest = layout.lockstep_parts()
        self.readers = tuple(_reader(f) for f in layout.fields[:-1])
        kind = layout.signed_kind
        prefix, end = fixed_format(fixed, layouts.HEADER_END)
        k = len(fixed)  # the tuple: stamp_ns, the k fixed-size fields, the rest, mac
        if not rest:
            full = struct.Struct(f"<4s{_HEADER}{prefix}16s")
            self.decode = _fixed_decoder(full, cls, self.general, _bool_offsets(fixed))
            n = len(layout.fields)
            self.encode = _fixed_encoder(full, ENCAPSULATION, n, True)
            self.signed_bytes = _fixed_encoder(struct.Struct(f"<{len(kind)}s{_HEADER}{prefix}"), kind, n, False)
        elif rest[0].type == "string" and all(layouts.is_fixed(f.type) for f in rest[1:]):
            # One string, then fixed-size fields (a command: its law, then the MAC).
            pad = -end % 4
            head = f"{_HEADER}{prefix}{pad}xI" if pad else f"{_HEADER}{prefix}I"
            # The fields after the string: where they are padded depends on where the string ends (mod 8).
            tails = tuple(struct.Struct("<" + fixed_format(rest[1:], r)[0]) for r in range(8))
            after_bools = any(f.type == "bool" for f in rest[1:])
            self.decode = _string_decoder(struct.Struct(f"<4s{head}"), tails, cls, self.general, after_bools)
            n = len(layout.fields)
            self.encode = _string_encoder(struct.Struct(f"<4s{head}"), ENCAPSULATION, k, n, tails, True)
            self.signed_bytes = _string_encoder(struct.Struct(f"<{len(kind)}s{head}"), kind, k, n, tails, False)
        else:
            steps = _steps(rest, k + 1)
            self.decode = _sequence_decoder(struct.Struct(f"<4s{_HEADER}{prefix}"), self.readers[: k + 1], steps, cls)
            self.encode = _sequence_encoder(struct.Struct(f"<{_HEADER}{prefix}"), ENCAPSULATION, k, steps, True)
            self.signed_bytes = _sequence_encoder(struct.Struct(f"<{_HEADER}{prefix}"), kind, k, steps, False)
        bools = _bool_offsets(fixed)
        if rest and bools:  # (no lockstep message has one yet) a bool's byte is checked before a struct reads it
            self.decode = _checking_bools(self.decode, self.general, bools)

    def general(self, data: bytes):
        """Decode field by field (any frame_id, any trailing bytes); DecodeError on anything else."""
        r = _Reader(data)
        return _new(self.cls, (*[read(r) for read in self.readers], r.raw(16)))


def _fixed_decoder(s: struct.Struct, cls, general, bools):
    lo, hi = s.size, s.size + _MAX_PADDING
    cdr, empty, ns = _CDR_LE, _EMPTY_FRAME_ID, _NS
    # A bool's byte must be 0 or 1 (struct would read any other value as true): checked in place.
    b = bools[0] if len(bools) == 1 else None

    def decode(data):
        if lo <= len(data) <= hi and data[:2] == cdr and data[12:17] == empty:
            v = s.unpack_from(data)
            return _new(cls, (v[1] * ns + v[2], *v[5:]))
        return general(data)

    def decode_with_a_bool(data):
        if lo <= len(data) <= hi and data[:2] == cdr and data[12:17] == empty and data[b] <= 1:
            v = s.unpack_from(data)
            return _new(cls, (v[1] * ns + v[2], *v[5:]))
        return general(data)

    def decode_with_bools(data):
        if lo <= len(data) <= hi and data[:2] == cdr and data[12:17] == empty and max(data[o] for o in bools) <= 1:
            v = s.unpack_from(data)
            return _new(cls, (v[1] * ns + v[2], *v[5:]))
        return general(data)

    return decode_with_a_bool if b is not None else decode_with_bools if bools else decode


def _checking_bools(decode, general, offsets):
    """``decode``, but a message whose bool bytes (at ``offsets``, empty frame_id) are not 0 or 1 goes to
    the general path, which refuses it."""

    def checked(data):
        if data[12:17] == _EMPTY_FRAME_ID and len(data) > offsets[-1] and max(data[o] for o in offsets) > 1:
            return general(data)
        return decode(data)

    return checked


def _compiled(source: str, **env):
    """The function ``f`` that ``source`` defines, with ``env`` as its globals.

    The encoders name each item of the tuple they pack (``t[1], t[2], ...``), written out here from
    the field table: a call that spreads them instead (``s.pack(..., *t[1:])``) costs about 0.25 µs
    more per message on this machine, a third of an acknowledgement's encoding.
    """
    namespace = dict(env)
    exec(source, namespace)
    return namespace["f"]


def _items(first: int, stop: int) -> list[str]:
    return [f"t[{i}]" for i in range(first, stop)]


def _stamp_items(prefix_arg: str | None) -> list[str]:
    """The header's struct items from ``t[0]`` (the stamp in ns): sec, nanosec, frame_id length 1, NUL."""
    lead = [prefix_arg] if prefix_arg else []
    return [*lead, f"t[0] // {_NS}", f"t[0] % {_NS}", "1", "nul"]


def _fixed_encoder(s: struct.Struct, prefix: bytes, n: int, with_mac: bool):
    """Packs a tuple of ``n`` items (the last its MAC, left out without ``with_mac``) with ``prefix``."""
    args = ", ".join([*_stamp_items("prefix"), *_items(1, n if with_mac else n - 1)])
    return _compiled(f"def f(t):\n    return s.pack({args})\n", s=s, prefix=prefix, nul=_NUL)


def _string_decoder(head: struct.Struct, tails, cls, general, after_bools: bool):
    hsize, top = head.size, _MAX_PADDING + 16
    cdr, empty, ns = _CDR_LE, _EMPTY_FRAME_ID, _NS
    only_mac = len(tails[0].format) == 1

    def decode(data):
        if len(data) > hsize + 16 and data[:2] == cdr and data[12:17] == empty:
            v = head.unpack_from(data)
            end = hsize + v[-1]
            if v[-1] and end + 16 <= len(data) and data[end - 1] == 0:
                text = data[hsize : end - 1].decode("utf-8", errors="replace")
                if only_mac:
                    if len(data) <= end + top:
                        return _new(cls, (v[1] * ns + v[2], *v[5:-1], text, data[end : end + 16]))
                elif not after_bools:  # a bool after the string: the general path checks its byte
                    tail = tails[(end - 4) % 8]
                    stop = end + tail.size
                    if stop + 16 <= len(data) <= stop + top:
                        return _new(
                            cls,
                            (v[1] * ns + v[2], *v[5:-1], text, *tail.unpack_from(data, end), data[stop : stop + 16]),
                        )
        return general(data)

    return decode


def _string_encoder(head: struct.Struct, prefix: bytes, k: int, n: int, tails, with_mac: bool):
    """Packs a tuple of ``n`` items: the stamp, k fixed-size fields, the string, the fields after it, the MAC."""
    args = ", ".join([*_stamp_items("prefix"), *_items(1, k + 1), "len(text)"])
    lines = [
        "def f(t):",
        f"    text = t[{k + 1}].encode('utf-8') + nul",
        f"    out = head.pack({args}) + text",
    ]
    if len(tails[0].format) > 1:  # fields between the string and the MAC
        lines.append(f"    out += tails[(len(out) - {len(prefix)}) % 8].pack({', '.join(_items(k + 2, n - 1))})")
    lines.append(f"    return out + t[{n - 1}]" if with_mac else "    return out")
    return _compiled("\n".join(lines) + "\n", head=head, prefix=prefix, nul=_NUL, tails=tails)


def _steps(rest, first: int) -> list:
    """``(read, write, i, j)`` of each run of ``rest`` (:func:`_groups`): it holds the tuple's items
    ``i:j``; ``write`` takes them as a list for a run of sequences (:class:`_Run`), else the one item."""
    steps, i = [], first
    for group in _groups(rest):
        f, j = group[0], i + len(group)
        item, kind, _ = item_type(f.type)
        if kind == "seq" and item in PRIMITIVES and item != "bool":  # a bool's byte is checked: field by field
            run = _Run(PRIMITIVES[item], size_of(item), len(group))
            steps.append((run.read, run.write, i, j))
        else:
            steps.append((_reader(f), _value_writer(f.type), i, None))
        i = j
    return steps


def _sequence_decoder(head: struct.Struct, head_readers, steps, cls):
    hsize, empty, ns = head.size, _EMPTY_FRAME_ID, _NS
    reads = tuple((read, j is not None) for read, _, _, j in steps)

    def decode(data):
        r = _Reader(data)
        if len(data) >= hsize and data[12:17] == empty:
            v = head.unpack_from(data)
            out = [v[1] * ns + v[2], *v[5:]]
            r.pos = hsize - 4
        else:
            out = [read(r) for read in head_readers]
        for read, many in reads:
            if many:
                out += read(r)
            else:
                out.append(read(r))
        out.append(r.raw(16))
        return _new(cls, out)

    return decode


def _sequence_encoder(head: struct.Struct, prefix: bytes, k: int, steps, with_mac: bool):
    head_pack = _compiled(
        f"def f(t):\n    return head.pack({', '.join([*_stamp_items(None), *_items(1, k + 1)])})\n", head=head, nul=_NUL
    )
    writes = tuple((write, i, j) for _, write, i, j in steps)

    def encode(t):
        w = _Writer(prefix)
        w.out += head_pack(t)
        for write, i, j in writes:
            write(w, t[i] if j is None else t[i:j])
        if with_mac:
            w.out += t[-1]
        return bytes(w.out)

    return encode


def _tuple_class(layout: Layout, name: str):
    """The wire tuple's base class: a namedtuple of ``layout``'s fields (header as ``stamp_ns``)."""
    return collections.namedtuple(name, layout.names)


def _public(fn, name: str, doc: str):
    """A codec's function as this module's ``name`` (no wrapper: one call less on the lockstep path)."""
    fn.__name__ = fn.__qualname__ = name
    fn.__doc__ = doc
    fn.__module__ = __name__
    return fn


#: wire tuple class -> what its MAC covers (:func:`signed_bytes`)
SIGNED_BYTES: dict = {}


def _codec(layout: Layout, cls) -> _Codec:
    codec = _Codec(layout, cls)
    SIGNED_BYTES[cls] = codec.signed_bytes
    SIGNED_KINDS[cls] = layout.signed_kind
    return codec


def signed_bytes(fields) -> bytes:
    """The bytes the MAC of a wire tuple covers (see :mod:`lss_ros.message_layouts`)."""
    return SIGNED_BYTES[type(fields)](fields)


#: wire tuple class -> the bytes its MAC covers before the payload (Layout.signed_kind)
SIGNED_KINDS: dict = {}


def encoded_with_mac(fields, signed: bytes, mac: bytes) -> bytes:
    """The serialized message of ``fields`` with its MAC ``mac``, from ``signed``, the bytes :func:`signed_bytes`
    gives for ``fields``: a message is its payload between the encapsulation and the MAC, and what a MAC covers
    is the same payload after the type's kind (the alignment of both is relative to where the payload starts).
    So a signed message is encoded once, not twice (0.06 ms of a plant step at N = 1000)."""
    return b"".join((ENCAPSULATION, memoryview(signed)[len(SIGNED_KINDS[type(fields)]) :], mac))


def signed_bytes_in(fields, data: bytes) -> bytes | None:
    """What the MAC of ``fields`` covers, taken from ``data``, the serialized message it was decoded from: the
    type's kind and ``data``'s payload up to the MAC (``fields.mac`` at its end, before up to 3 zero bytes of
    the transport's padding). None when ``data`` does not end so. Only a message signed over these very bytes
    verifies against them; one that does not (a payload written otherwise, with the same fields) is checked
    against :func:`signed_bytes` of its fields instead."""
    mac = fields.mac
    for at in mac_starts(data):
        if data[at : at + 16] == mac:
            return SIGNED_KINDS[type(fields)] + data[4:at]
    return None


# -- SubstructureMeasurement ------------------------------------------------------------------------
class Measurement(_tuple_class(layouts.MEASUREMENT, "Measurement")):
    """The fields of an ``lss_msgs/SubstructureMeasurement`` (stamp in ns, ``mac`` as 16 bytes)."""

    __slots__ = ()


_MEASUREMENT = _codec(layouts.MEASUREMENT, Measurement)
encode_measurement = _public(
    _MEASUREMENT.encode, "encode_measurement", "A :class:`Measurement` serialized (``bytes``, empty frame_id)."
)
decode_measurement = _public(
    _MEASUREMENT.decode,
    "decode_measurement",
    "Decode a serialized ``lss_msgs/msg/SubstructureMeasurement``; DecodeError on anything else.",
)


# -- ControlCommand -----------------------------------------------------------------------------------
class Command(_tuple_class(layouts.COMMAND, "Command")):
    """The fields of an ``lss_msgs/ControlCommand`` (stamp in ns, ``mac`` as 16 bytes)."""

    __slots__ = ()


_COMMAND = _codec(layouts.COMMAND, Command)
encode_command = _public(
    _COMMAND.encode, "encode_command", "A :class:`Command` serialized (``bytes``, empty frame_id)."
)
decode_command = _public(
    _COMMAND.decode,
    "decode_command",
    "Decode a serialized ``lss_msgs/msg/ControlCommand``; DecodeError on anything else.",
)


# -- StepAck ------------------------------------------------------------------------------------------
class Ack(_tuple_class(layouts.ACK, "Ack")):
    """The fields of an ``lss_msgs/StepAck`` (stamp in ns, ``mac`` as 16 bytes)."""

    __slots__ = ()


_ACK = _codec(layouts.ACK, Ack)
encode_ack = _public(_ACK.encode, "encode_ack", "An :class:`Ack` serialized (``bytes``, empty frame_id).")
decode_ack = _public(
    _ACK.decode, "decode_ack", "Decode a serialized ``lss_msgs/msg/StepAck``; DecodeError on anything else."
)


# -- PlantStep ----------------------------------------------------------------------------------------
class PlantStep(_tuple_class(layouts.PLANT_STEP, "PlantStep")):
    """The fields of an ``lss_msgs/PlantStep``; the arrays as tuples of floats (N each).

    ``laws``: tuple of the law names ``law_index`` (tuple of N ints) points to.
    """

    __slots__ = ()

    def law_of(self, j: int) -> str:
        """The name of what gave 1-based substructure j's ``u_applied``: a law, ``""`` or ``timeout:<policy>``."""
        return self.laws[self.law_index[j - 1]]


_PLANT_STEP = _codec(layouts.PLANT_STEP, PlantStep)
encode_plant_step = _public(
    _PLANT_STEP.encode, "encode_plant_step", "A :class:`PlantStep` serialized (``bytes``, empty frame_id)."
)
decode_plant_step = _public(
    _PLANT_STEP.decode,
    "decode_plant_step",
    "Decode a serialized ``lss_msgs/msg/PlantStep``; DecodeError on anything else.",
)


_STEP_AND_STAGE = struct.Struct("<QI")
#: Where a plant step's ``step`` (uint64) and ``stage`` (uint32) are with an empty frame_id: the header's
#: 13 payload bytes padded to 16, after the 4-byte encapsulation.
_STEP_AND_STAGE_AT = 20


def plant_step_head(data: bytes) -> tuple[int, int]:
    """``(step, stage)`` of a serialized ``lss_msgs/msg/PlantStep`` without reading its arrays: the two
    fixed fields after an empty frame_id (the project's plant writes one), anything else through
    :func:`decode_plant_step` (DecodeError on what is not a plant step). O(1) at any N: the recorder
    counts every step it records."""
    if len(data) >= _STEP_AND_STAGE_AT + 12 and data[:2] == _CDR_LE and data[12:17] == _EMPTY_FRAME_ID:
        return _STEP_AND_STAGE.unpack_from(data, _STEP_AND_STAGE_AT)
    p = decode_plant_step(data)
    return p.step, p.stage


_STAMP = struct.Struct("<iI")
_F64 = np.dtype("<f8")


def decode_plant_step_arrays(data: bytes) -> PlantStep:
    """:func:`decode_plant_step` with ``y``, ``ydot``, ``tip_z`` and ``u_applied`` as read-only float64 NumPy
    arrays over ``data`` (no copy, no Python float per value: 4N values are most of a step's decoding at
    N = 1000) for a reader that computes on whole arrays (a controller host); the same values. A message
    that is not laid out as the project's plant writes it (an empty frame_id) is decoded by
    :func:`decode_plant_step` (tuples); DecodeError on what is not a plant step."""
    size = len(data)
    if size < 48 or data[:2] != _CDR_LE or data[12:17] != _EMPTY_FRAME_ID:
        return decode_plant_step(data)
    sec, nsec = _STAMP.unpack_from(data, 4)
    step, stage = _STEP_AND_STAGE.unpack_from(data, _STEP_AND_STAGE_AT)
    pos = _STEP_AND_STAGE_AT + 12 - 4  # payload offset (CDR aligns on it), after the 4-byte encapsulation
    end_of_payload = size - 4
    arrays = []
    for _ in range(4):
        pos += -pos % 4
        if pos + 4 > end_of_payload:
            raise DecodeError("message ends early")
        (n,) = _U32.unpack_from(data, 4 + pos)
        pos += 4
        if n:
            pos += -pos % 8
        end = pos + 8 * n
        if end > end_of_payload:
            raise DecodeError("message ends early")
        arrays.append(np.frombuffer(data, dtype=_F64, count=n, offset=4 + pos))
        pos = end
    r = _Reader(data)
    r.pos = pos
    laws = r.strings()
    law_index = r.sequence("H", 2)
    return _new(PlantStep, (sec * _NS + nsec, step, stage, *arrays, laws, law_index, r.raw(16)))


def law_table(names) -> tuple[tuple, tuple]:
    """``(laws, law_index)`` of a plant step for the per-substructure law ``names``: each name once, in
    order of first use, and per substructure its index (``laws[law_index[i]] == names[i]``).

    One name for every substructure (the usual step) costs no Python per substructure."""
    if names and names.count(names[0]) == len(names):
        return (names[0],), (0,) * len(names)
    laws = tuple(dict.fromkeys(names))
    where = {name: i for i, name in enumerate(laws)}
    return laws, tuple(where[name] for name in names)


def measurement_in_step(p: PlantStep, j: int) -> Measurement:
    """Substructure j's (1-based) measurement in plant step ``p``: the values its measurement topic carries.

    ``tip_zdot`` is NaN (a plant step does not carry it; no control law reads it) and ``mac`` is
    zeros: the plant step's own MAC covers the values.
    """
    y, ydot, tip_z = p.y[j - 1], p.ydot[j - 1], p.tip_z[j - 1]
    if type(y) is not float:  # a step decoded as arrays (decode_plant_step_arrays): Python floats, as a topic's
        y, ydot, tip_z = float(y), float(ydot), float(tip_z)
    return Measurement(p.stamp_ns, p.stage, j, p.step, y, ydot, tip_z, math.nan, bytes(16))


def well_formed_step(p: PlantStep) -> bool:
    """Whether every array of ``p`` has one value per attached substructure (``u_applied`` and
    ``law_index`` too), and each law index points into ``laws``."""
    if not len(p.y) == len(p.ydot) == len(p.tip_z) == len(p.u_applied) == len(p.law_index) == p.stage:
        return False
    return not p.law_index or max(p.law_index) < len(p.laws)  # indices are uint16: none is negative


# -- ControlCommandBatch ------------------------------------------------------------------------------
class CommandBatch(_tuple_class(layouts.COMMAND_BATCH, "CommandBatch")):
    """The fields of an ``lss_msgs/ControlCommandBatch``; the per-command arrays as tuples of equal length."""

    __slots__ = ()

    def commands(self):
        """(substructure, step, u, law) of each command, in order."""
        return zip(self.substructure, self.step, self.u, self.law)


_COMMAND_BATCH = _codec(layouts.COMMAND_BATCH, CommandBatch)
encode_command_batch = _public(
    _COMMAND_BATCH.encode, "encode_command_batch", "A :class:`CommandBatch` serialized (``bytes``, empty frame_id)."
)


def decode_command_batch(data: bytes) -> CommandBatch:
    """Decode a serialized ``lss_msgs/msg/ControlCommandBatch``; DecodeError on anything else
    (the per-command arrays of different lengths too)."""
    b = _COMMAND_BATCH.decode(data)
    if not len(b.substructure) == len(b.step) == len(b.u) == len(b.law):
        raise DecodeError("the per-command arrays differ in length")
    return b


#: wire tuple class -> its codec (the tests reach the general path through it)
CODECS = {c.cls: c for c in (_MEASUREMENT, _COMMAND, _ACK, _PLANT_STEP, _COMMAND_BATCH)}


# -- rosgraph_msgs/Clock ------------------------------------------------------------------------------
_CLOCK = struct.Struct("<4siI")


def encode_clock(stamp_ns: int) -> bytes:
    return _CLOCK.pack(ENCAPSULATION, *divmod(stamp_ns, _NS))
