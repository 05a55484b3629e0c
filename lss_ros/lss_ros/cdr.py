"""A small decoder for the lockstep messages' serialized (CDR) form: no Python message object on the hot path.

A subscription created with ``raw=True`` hands its callback the bytes DDS
delivered: a 4-byte encapsulation header (``00 01`` = CDR little-endian)
and the message in XCDR1 (each primitive aligned to its size, relative to
the end of the header; a string is a uint32 length that counts the
terminating NUL, then its bytes). Decoding a ``ControlCommand`` this way is
several times cheaper than deserializing it into the Python class, which
is what lets the plant count a flood of foreign messages and still keep up
(tests/lockstep/test_cdr.py checks it against rclpy's own serialization).
"""

from __future__ import annotations

import struct
from typing import NamedTuple

_CDR_LE = b"\x00\x01"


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

    def raw(self, n: int) -> bytes:
        end = self.pos + n
        if end > len(self.data):
            raise DecodeError("message ends early")
        out = bytes(self.data[self.pos : end])
        self.pos = end
        return out


class Command(NamedTuple):
    """The fields of an ``lss_msgs/ControlCommand`` the plant uses (``mac`` as 16 bytes)."""

    substructure: int
    step: int
    u: float
    law: str
    mac: bytes


def decode_control_command(data: bytes) -> Command:
    """Decode a serialized ``lss_msgs/msg/ControlCommand``; DecodeError on anything else."""
    r = _Reader(data)
    r.take("<i", 4)  # header.stamp.sec
    r.take("<I", 4)  # header.stamp.nanosec
    r.string()  # header.frame_id
    substructure = r.take("<I", 4)
    step = r.take("<Q", 8)
    u = r.take("<d", 8)
    law = r.string()
    mac = r.raw(16)
    return Command(substructure, step, u, law, mac)
