"""The lockstep messages in their serialized (CDR) form, encoded and decoded with ``struct``.

The lockstep path never builds a Python message object: the plant, the
controllers and the assembly manager publish bytes (rclpy's ``publish``
takes an already-serialized message) and read raw subscriptions
(``raw=True``). A message object costs about 25 µs per delivery here, the
bytes about 8 µs (measured with 18 topics each way in one process).

The layout is XCDR1 little-endian, as Fast DDS writes it: a 4-byte
encapsulation header (``00 01 00 00``), then the fields, each primitive
aligned to its size relative to the end of the header; a string is a uint32
length counting its terminating NUL, then the bytes; a sequence is a uint32
count, then the items; ``uint8[16]`` is 16 bytes with no count. The
encoders write an empty ``header.frame_id`` (the project's nodes always do);
the decoders read any frame_id (a foreign publisher's), taking a fixed-size
fast path when it is empty. Between processes Fast DDS pads a payload to a
multiple of 4 bytes (a 77-byte command arrives as 80 bytes, the
encapsulation options still ``00 00``): the decoders read past up to 3
trailing bytes, on the fast path as on the general one.
``tests/lockstep/test_wire.py`` checks every encoder and decoder against
rclpy's own serialization.
"""

from __future__ import annotations

import functools
import math
import struct
from typing import NamedTuple

ENCAPSULATION = b"\x00\x01\x00\x00"
_CDR_LE = ENCAPSULATION[:2]


class DecodeError(ValueError):
    """Bytes that are not a message of the expected type."""


class _Reader:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[:2] != _CDR_LE:
            raise DecodeError("not little-endian CDR")
        self.data = memoryview(data)[4:]
        self.pos = 0

    def _align(self, n: int) -> None:
        self.pos += -self.pos % n

    def take(self, fmt: str, size: int):
        self._align(size)
        end = self.pos + size
        if end > len(self.data):
            raise DecodeError("message ends early")
        (value,) = struct.unpack_from(fmt, self.data, self.pos)
        self.pos = end
        return value

    def string(self) -> str:
        n = self.take("<I", 4)
        end = self.pos + n
        if n == 0 or end > len(self.data) or self.data[end - 1] != 0:
            raise DecodeError("bad string")
        text = bytes(self.data[self.pos : end - 1]).decode("utf-8", errors="replace")
        self.pos = end
        return text

    def strings(self) -> tuple:
        """A sequence of strings: its count, then each string."""
        n = self.take("<I", 4)
        if n > len(self.data):
            raise DecodeError("message ends early")
        return tuple(self.string() for _ in range(n))

    def header(self) -> int:
        """A std_msgs/Header: its stamp in ns (the frame_id, of any length, is read past)."""
        sec, nsec = self.take("<i", 4), self.take("<I", 4)
        self.string()
        return sec * 1_000_000_000 + nsec

    def sequence(self, fmt: str, size: int) -> tuple:
        """A sequence of primitives (struct format ``fmt`` of ``size`` bytes): its count, then the items."""
        n = self.take("<I", 4)
        if not n:
            return ()
        self._align(size)
        end = self.pos + size * n
        if end > len(self.data):
            raise DecodeError("message ends early")
        values = struct.unpack_from(f"<{n}{fmt}", self.data, self.pos)
        self.pos = end
        return values

    def raw(self, n: int) -> bytes:
        end = self.pos + n
        if end > len(self.data):
            raise DecodeError("message ends early")
        out = bytes(self.data[self.pos : end])
        self.pos = end
        return out


# header (stamp sec, nanosec, frame_id "" = length 1 + NUL) ends at offset 13 of the payload.
_HEADER = "iII1s"
_MEASUREMENT = struct.Struct("<4s" + _HEADER + "3xIIQdddd16s")
_COMMAND_HEAD = struct.Struct("<4s" + _HEADER + "3xI4xQdI")  # then the law's bytes + NUL, then the MAC
_ACK = struct.Struct("<4s" + _HEADER + "3xQ?16s")
_CLOCK = struct.Struct("<4siI")
_STEP_HEAD = struct.Struct("<4s" + _HEADER + "3xQI")  # then y, ydot, tip_z, u_applied, laws, law_index, the MAC
_NUL = b"\x00"
#: Bytes Fast DDS may append to a payload (to a multiple of 4) on its way to another process.
_MAX_PADDING = 3


def _fits(data: bytes, size: int) -> bool:
    """Whether ``data`` is a message of ``size`` bytes, padded by at most :data:`_MAX_PADDING`."""
    return size <= len(data) <= size + _MAX_PADDING


#: An empty header.frame_id at its place (offset 12 with the encapsulation header): length 1, then NUL.
_EMPTY_FRAME_ID = b"\x01\x00\x00\x00\x00"


def _stamp(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


# -- SubstructureMeasurement ------------------------------------------------------------------------
class Measurement(NamedTuple):
    """The fields of an ``lss_msgs/SubstructureMeasurement`` (stamp in ns, ``mac`` as 16 bytes)."""

    stamp_ns: int
    stage: int
    substructure: int
    step: int
    y: float
    ydot: float
    tip_z: float
    tip_zdot: float
    mac: bytes


def encode_measurement(m: Measurement) -> bytes:
    sec, nsec = _stamp(m.stamp_ns)
    return _MEASUREMENT.pack(
        ENCAPSULATION, sec, nsec, 1, _NUL, m.stage, m.substructure, m.step, m.y, m.ydot, m.tip_z, m.tip_zdot, m.mac
    )


def decode_measurement(data: bytes) -> Measurement:
    """Decode a serialized ``lss_msgs/msg/SubstructureMeasurement``; DecodeError on anything else."""
    if _fits(data, _MEASUREMENT.size) and data[:2] == _CDR_LE and data[12:17] == _EMPTY_FRAME_ID:
        _, sec, nsec, _, _, stage, sub, step, y, ydot, tz, tzd, mac = _MEASUREMENT.unpack_from(data)
        return Measurement(sec * 1_000_000_000 + nsec, stage, sub, step, y, ydot, tz, tzd, mac)
    r = _Reader(data)
    stamp = r.header()
    fields = [r.take("<I", 4), r.take("<I", 4), r.take("<Q", 8)] + [r.take("<d", 8) for _ in range(4)]
    return Measurement(stamp, *fields, r.raw(16))


# -- ControlCommand -----------------------------------------------------------------------------------
class Command(NamedTuple):
    """The fields of an ``lss_msgs/ControlCommand`` (stamp in ns, ``mac`` as 16 bytes)."""

    stamp_ns: int
    substructure: int
    step: int
    u: float
    law: str
    mac: bytes


def encode_command(c: Command) -> bytes:
    sec, nsec = _stamp(c.stamp_ns)
    law = c.law.encode("utf-8") + _NUL
    return _COMMAND_HEAD.pack(ENCAPSULATION, sec, nsec, 1, _NUL, c.substructure, c.step, c.u, len(law)) + law + c.mac


def decode_command(data: bytes) -> Command:
    """Decode a serialized ``lss_msgs/msg/ControlCommand``; DecodeError on anything else."""
    head = _COMMAND_HEAD.size
    if len(data) > head + 16 and data[:2] == _CDR_LE and data[12:17] == _EMPTY_FRAME_ID:
        _, sec, nsec, _, _, sub, step, u, n = _COMMAND_HEAD.unpack_from(data)
        if n >= 1 and _fits(data, head + n + 16) and data[head + n - 1] == 0:
            law = data[head : head + n - 1].decode("utf-8", errors="replace")
            return Command(sec * 1_000_000_000 + nsec, sub, step, u, law, data[head + n : head + n + 16])
    r = _Reader(data)
    stamp = r.header()
    sub, step, u = r.take("<I", 4), r.take("<Q", 8), r.take("<d", 8)
    law = r.string()
    return Command(stamp, sub, step, u, law, r.raw(16))


# -- StepAck ------------------------------------------------------------------------------------------
class Ack(NamedTuple):
    stamp_ns: int
    step: int
    finish: bool
    mac: bytes


def encode_ack(a: Ack) -> bytes:
    sec, nsec = _stamp(a.stamp_ns)
    return _ACK.pack(ENCAPSULATION, sec, nsec, 1, _NUL, a.step, a.finish, a.mac)


def decode_ack(data: bytes) -> Ack:
    """Decode a serialized ``lss_msgs/msg/StepAck``; DecodeError on anything else."""
    if _fits(data, _ACK.size) and data[:2] == _CDR_LE and data[12:17] == _EMPTY_FRAME_ID and data[24 + 4] <= 1:
        _, sec, nsec, _, _, step, finish, mac = _ACK.unpack_from(data)
        return Ack(sec * 1_000_000_000 + nsec, step, finish, mac)
    r = _Reader(data)
    stamp = r.header()
    step = r.take("<Q", 8)
    finish = r.take("<B", 1)
    if finish > 1:
        raise DecodeError("bad bool")
    return Ack(stamp, step, bool(finish), r.raw(16))


# -- PlantStep ----------------------------------------------------------------------------------------
class PlantStep(NamedTuple):
    """The fields of an ``lss_msgs/PlantStep``; the arrays as tuples of floats (N each).

    ``laws``: tuple of the law names ``law_index`` (tuple of N ints) points to.
    """

    stamp_ns: int
    step: int
    stage: int
    y: tuple
    ydot: tuple
    tip_z: tuple
    u_applied: tuple
    laws: tuple
    law_index: tuple
    mac: bytes

    def law_of(self, j: int) -> str:
        """The name of what gave 1-based substructure j's ``u_applied``: a law, ``""`` or ``timeout:<policy>``."""
        return self.laws[self.law_index[j - 1]]


def law_table(names) -> tuple[tuple, tuple]:
    """``(laws, law_index)`` of a plant step for the per-substructure law ``names``: each name once, in
    order of first use, and per substructure its index (``laws[law_index[i]] == names[i]``)."""
    laws = tuple(dict.fromkeys(names))
    where = {name: i for i, name in enumerate(laws)}
    return laws, tuple(where[name] for name in names)


def encode_plant_step(p: PlantStep) -> bytes:
    sec, nsec = _stamp(p.stamp_ns)
    out = bytearray(_STEP_HEAD.pack(ENCAPSULATION, sec, nsec, 1, _NUL, p.step, p.stage))
    for values in (p.y, p.ydot, p.tip_z, p.u_applied):
        out += b"\x00" * (-(len(out) - 4) % 4)
        out += struct.pack("<I", len(values))
        if values:
            out += b"\x00" * (-(len(out) - 4) % 8)
            out += struct.pack(f"<{len(values)}d", *values)
    w = _Writer(out)
    w.strings(p.laws)
    w.sequence("H", 2, p.law_index)
    return bytes(w.out) + p.mac


@functools.lru_cache(maxsize=64)
def _step_arrays(n: int) -> struct.Struct:
    """y, ydot, tip_z and u_applied of a plant step with n > 0 values each, from the end of its
    empty-frame_id head (offset 32): each a count, then the doubles at an 8-aligned offset;
    28 + 32 n bytes."""
    return struct.Struct(f"<I{n}d" + f"I4x{n}d" * 3)


def decode_plant_step(data: bytes) -> PlantStep:
    """Decode a serialized ``lss_msgs/msg/PlantStep``; DecodeError on anything else."""
    r = _Reader(data)
    head = _STEP_HEAD.size
    if data[12:17] == _EMPTY_FRAME_ID and len(data) >= head + 4:
        # The fast path (this project's plant): one struct for the head, one for the four arrays.
        (n,) = struct.unpack_from("<I", data, head)
        if n > 0 and head + 28 + 32 * n <= len(data):
            values = _step_arrays(n).unpack_from(data, head)
            if values[:: n + 1] == (n, n, n, n):  # each array's count
                _, sec, nsec, _, _, step, stage = _STEP_HEAD.unpack_from(data)
                y, ydot, tip_z, u = (values[i * (n + 1) + 1 : (i + 1) * (n + 1)] for i in range(4))
                r.pos = head + 24 + 32 * n  # the end of the arrays (r counts from the end of the encapsulation)
                laws = r.strings()
                stamp = sec * 1_000_000_000 + nsec
                return PlantStep(stamp, step, stage, y, ydot, tip_z, u, laws, r.sequence("H", 2), r.raw(16))
    stamp = r.header()
    step, stage = r.take("<Q", 8), r.take("<I", 4)
    arrays = [r.sequence("d", 8) for _ in range(4)]
    laws = r.strings()
    return PlantStep(stamp, step, stage, *arrays, laws, r.sequence("H", 2), r.raw(16))


def measurement_in_step(p: PlantStep, j: int) -> Measurement:
    """Substructure j's (1-based) measurement in plant step ``p``: the values its measurement topic carries.

    ``tip_zdot`` is NaN (a plant step does not carry it; no control law reads it) and ``mac`` is
    zeros: the plant step's own MAC covers the values.
    """
    return Measurement(p.stamp_ns, p.stage, j, p.step, p.y[j - 1], p.ydot[j - 1], p.tip_z[j - 1], math.nan, bytes(16))


def well_formed_step(p: PlantStep) -> bool:
    """Whether every array of ``p`` has one value per attached substructure (``u_applied`` and
    ``law_index`` too), and each law index points into ``laws``."""
    if not len(p.y) == len(p.ydot) == len(p.tip_z) == len(p.u_applied) == len(p.law_index) == p.stage:
        return False
    return not p.law_index or max(p.law_index) < len(p.laws)  # indices are uint16: none is negative


# -- ControlCommandBatch ------------------------------------------------------------------------------
class CommandBatch(NamedTuple):
    """The fields of an ``lss_msgs/ControlCommandBatch``; the per-command arrays as tuples of equal length."""

    stamp_ns: int
    host: str
    hosted: tuple
    substructure: tuple
    step: tuple
    u: tuple
    law: tuple
    mac: bytes

    def commands(self):
        """(substructure, step, u, law) of each command, in order."""
        return zip(self.substructure, self.step, self.u, self.law)


class _Writer:
    """XCDR1 little-endian, aligned relative to the end of the encapsulation header."""

    __slots__ = ("out",)

    def __init__(self, out: bytearray | None = None) -> None:
        self.out = bytearray(ENCAPSULATION) if out is None else out

    def _align(self, n: int) -> None:
        self.out += b"\x00" * (-(len(self.out) - 4) % n)

    def put(self, fmt: str, size: int, value) -> None:
        self._align(size)
        self.out += struct.pack(fmt, value)

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + _NUL
        self.put("<I", 4, len(data))
        self.out += data

    def strings(self, texts) -> None:
        """A sequence of strings: its count, then each string."""
        self.put("<I", 4, len(texts))
        for text in texts:
            self.string(text)

    def sequence(self, fmt: str, size: int, values) -> None:
        self.put("<I", 4, len(values))
        if values:
            self._align(size)
            self.out += struct.pack(f"<{len(values)}{fmt}", *values)


def encode_command_batch(b: CommandBatch) -> bytes:
    sec, nsec = _stamp(b.stamp_ns)
    w = _Writer()
    w.put("<i", 4, sec)
    w.put("<I", 4, nsec)
    w.string("")
    w.string(b.host)
    w.sequence("I", 4, b.hosted)
    w.sequence("I", 4, b.substructure)
    w.sequence("Q", 8, b.step)
    w.sequence("d", 8, b.u)
    w.strings(b.law)
    return bytes(w.out) + b.mac


def decode_command_batch(data: bytes) -> CommandBatch:
    """Decode a serialized ``lss_msgs/msg/ControlCommandBatch``; DecodeError on anything else
    (the per-command arrays of different lengths too)."""
    r = _Reader(data)
    stamp = r.header()
    host = r.string()
    arrays = [r.sequence(fmt, size) for fmt, size in (("I", 4), ("I", 4), ("Q", 8), ("d", 8))]
    laws = r.strings()
    hosted, subs, steps, us = arrays
    if not len(subs) == len(steps) == len(us) == len(laws):
        raise DecodeError("the per-command arrays differ in length")
    return CommandBatch(stamp, host, hosted, subs, steps, us, laws, r.raw(16))


# -- rosgraph_msgs/Clock ------------------------------------------------------------------------------
def encode_clock(stamp_ns: int) -> bytes:
    sec, nsec = _stamp(stamp_ns)
    return _CLOCK.pack(ENCAPSULATION, sec, nsec)
