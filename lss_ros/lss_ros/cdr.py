"""CDR field by field: the general reader and writer of the lockstep messages, and the signed bytes.

:mod:`lss_ros.wire` builds each message's fast paths from its field table
(:mod:`lss_ros.message_layouts`); what every path shares lives here: the
encapsulation and header constants, :class:`DecodeError`, the general
``_Reader``/``_Writer`` that read and write any table field by field (a
foreign publisher's frame_id, the transport's padding), the per-type readers
and writers, and :func:`signed_bytes_of`, the bytes an rclpy message
object's MAC covers.
"""

from __future__ import annotations

import functools
import struct

from lss_ros import message_layouts as layouts
from lss_ros.message_layouts import HEADER, PRIMITIVES, Field, Layout, fixed_format, item_type, size_of

ENCAPSULATION = b"\x00\x01\x00\x00"
_CDR_LE = ENCAPSULATION[:2]
_NS = 1_000_000_000
_NUL = b"\x00"
_U32 = struct.Struct("<I")
#: Bytes Fast DDS may append to a payload (to a multiple of 4) on its way to another process.
_MAX_PADDING = 3
#: The header with an empty frame_id: stamp sec, nanosec, frame_id length 1, NUL (payload offsets 0-13).
_HEADER = "iII1s"
#: An empty header.frame_id at its place (offset 12 with the encapsulation header): length 1, then NUL.
_EMPTY_FRAME_ID = b"\x01\x00\x00\x00\x00"
_new = tuple.__new__


class DecodeError(ValueError):
    """Bytes that are not a message of the expected type."""


def mac_starts(data: bytes, lowest: int = 4):
    """The offsets in ``data`` (a serialized message that ends with a 16-byte MAC) the MAC can start at, not
    below ``lowest``: at the end, then before 1 to :data:`_MAX_PADDING` zero bytes (the transport's padding);
    a nonzero byte ends them."""
    size = len(data)
    for trailing in range(_MAX_PADDING + 1):
        at = size - 16 - trailing
        if at < lowest or (trailing and data[at + 16] != 0):
            return
        yield at


# -- the general path: field by field ---------------------------------------------------------------------
class _Reader:
    """A cursor over a serialized message's payload (offsets relative to the end of the encapsulation)."""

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

    def boolean(self) -> bool:
        value = self.take("<B", 1)
        if value > 1:
            raise DecodeError("bad bool")
        return bool(value)

    def string(self) -> str:
        n = self.take("<I", 4)
        end = self.pos + n
        if n == 0 or end > len(self.data) or self.data[end - 1] != 0:
            raise DecodeError("bad string")
        text = str(self.data[self.pos : end - 1], "utf-8", "replace")
        self.pos = end
        return text

    def strings(self) -> tuple:
        """A sequence of strings: its count, then each string (length, UTF-8, NUL), 4-aligned."""
        n = self.take("<I", 4)
        data, pos, size = self.data, self.pos, len(self.data)
        if n > size:
            raise DecodeError("message ends early")
        out = []
        for _ in range(n):
            pos += -pos % 4
            if pos + 4 > size:
                raise DecodeError("message ends early")
            (length,) = _U32.unpack_from(data, pos)
            end = pos + 4 + length
            if length == 0 or end > size or data[end - 1] != 0:
                raise DecodeError("bad string")
            out.append(str(data[pos + 4 : end - 1], "utf-8", "replace"))
            if len(out) == 1 and n > 2:
                # A host's batch names one law n times: when the rest is the first string's record
                # repeated (zero padding), it is read in one comparison instead of n - 1 decodings.
                stride = 4 + length + (-(4 + length) % 4)
                last = pos + stride * (n - 1)
                whole = last + 4 + length
                if whole <= size:
                    record = bytes(data[pos:end]) + bytes(stride - 4 - length)
                    if data[pos:last] == record * (n - 1) and data[last:whole] == record[: 4 + length]:
                        self.pos = whole
                        return tuple(out) * n
            pos = end
        self.pos = pos
        return tuple(out)

    def header(self) -> int:
        """A std_msgs/Header: its stamp in ns (the frame_id, of any length, is read past)."""
        sec, nsec = self.take("<i", 4), self.take("<I", 4)
        self.string()
        return sec * _NS + nsec

    def items(self, code: str, size: int, n: int) -> tuple:
        """n primitives (struct code ``code`` of ``size`` bytes), aligned; a bool is 0 or 1."""
        if not n:
            return ()
        self._align(size)
        end = self.pos + size * n
        if end > len(self.data):
            raise DecodeError("message ends early")
        if code == "?":
            values = struct.unpack_from(f"<{n}B", self.data, self.pos)
            if max(values) > 1:
                raise DecodeError("bad bool")
            values = tuple(v == 1 for v in values)
        else:
            values = struct.unpack_from(f"<{n}{code}", self.data, self.pos)
        self.pos = end
        return values

    def sequence(self, code: str, size: int) -> tuple:
        """A sequence of primitives: its count, then the items."""
        n = self.take("<I", 4)
        if n > len(self.data):
            raise DecodeError("message ends early")
        return self.items(code, size, n)

    def raw(self, n: int) -> bytes:
        end = self.pos + n
        if end > len(self.data):
            raise DecodeError("message ends early")
        out = bytes(self.data[self.pos : end])
        self.pos = end
        return out


class _Writer:
    """XCDR1 little-endian, aligned relative to ``origin`` (the end of what precedes the payload:
    the encapsulation header, or what a MAC covers first)."""

    __slots__ = ("origin", "out")

    def __init__(self, prefix: bytes = ENCAPSULATION) -> None:
        self.out = bytearray(prefix)
        self.origin = len(prefix)

    def _align(self, n: int) -> None:
        pad = -(len(self.out) - self.origin) % n
        if pad:
            self.out += _ZEROS[pad]

    def put(self, fmt: str, size: int, value) -> None:
        self._align(size)
        self.out += struct.pack(fmt, value)

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + _NUL
        self._align(4)
        self.out += _U32.pack(len(data))
        self.out += data

    def strings(self, texts) -> None:
        """A sequence of strings: its count, then each string (length, UTF-8, NUL), 4-aligned."""
        if len(texts) > 4:
            self._many_strings(texts)
            return
        self._align(4)
        self.out += _U32.pack(len(texts))
        out, origin = self.out, self.origin
        for text in texts:
            data = text.encode("utf-8")
            out += _ZEROS[-(len(out) - origin) % 4]
            out += _U32.pack(len(data) + 1)
            out += data
            out += _NUL

    def _many_strings(self, texts) -> None:
        """:meth:`strings` in one struct, cached by the strings' lengths (a batch's laws repeat from
        step to step): a third of the time of one string at a time for 9, and less for more. One string
        n times (a host's batch of one law) is its record repeated: O(n) in C, no Python per string."""
        first = texts[0]
        if texts.count(first) == len(texts):
            self._align(4)
            data = first.encode("utf-8")
            record = _U32.pack(len(data) + 1) + data + _NUL
            self.out += _U32.pack(len(texts))
            self.out += (record + _ZEROS[-len(record) % 4]) * (len(texts) - 1)
            self.out += record
            return
        data = [text.encode("utf-8") for text in texts]
        key = ((len(self.out) - self.origin) % 4, *map(len, data))
        cached = _STRINGS.get(key)
        if cached is None:
            # Each string's length is 4-aligned: a string ends padded to 4 but the last.
            fmt = [f"<{-key[0] % 4}xI"]
            fmt += [f"I{n}s{1 + -(n + 1) % 4}x" for n in key[1:-1]]
            fmt.append(f"I{key[-1]}sx")
            if len(_STRINGS) > 64:
                _STRINGS.clear()
            cached = _STRINGS[key] = (struct.Struct("".join(fmt)), [n + 1 for n in key[1:]])
        s, lengths = cached
        args = [None] * (2 * len(data))
        args[::2] = lengths
        args[1::2] = data
        self.out += s.pack(len(data), *args)

    def items(self, code: str, size: int, values) -> None:
        if len(values):
            self._align(size)
            self.out += struct.pack(f"<{len(values)}{code}", *values)

    def sequence(self, code: str, size: int, values) -> None:
        self.put("<I", 4, len(values))
        self.items(code, size, values)

    def message(self, layout: Layout, msg, skip_mac: bool = False) -> None:
        """An rclpy message object's fields (``layout``'s); its ``mac`` field left out with ``skip_mac``."""
        for (name, write), f in zip(_object_writers(layout), layout.fields):
            if skip_mac and f == _MAC:
                continue
            write(self, getattr(msg, name))


_ZEROS = tuple(bytes(n) for n in range(8))
#: (offset mod 4, the strings' lengths) -> the struct of a sequence of such strings, their CDR lengths
_STRINGS: dict = {}
_MAC = Field(*layouts.MAC_FIELD)


class _Run:
    """k >= 1 consecutive sequences of one primitive type (a plant step's four arrays): read and
    written as one struct when they have one count, else one by one."""

    __slots__ = ("code", "k", "size", "structs")

    def __init__(self, code: str, size: int, k: int) -> None:
        self.code, self.size, self.k = code, size, k
        self.structs: dict[int, tuple[struct.Struct, tuple]] = {}

    def struct(self, n: int, residue: int) -> tuple[struct.Struct, tuple]:
        """The struct of the k sequences of n > 0 items from a 4-aligned payload offset ``residue``
        mod 8 (each a count, then the items aligned to their size), and the counts as its every
        (n+1)-th value reads them. For k = 1 the struct of the items alone, after the count (their
        values then need no copy without it)."""
        key = n << 3 | residue
        cached = self.structs.get(key)
        if cached is None:
            fmt, pos = ["<"], residue
            for _ in range(self.k):
                count_pad = -pos % 4  # after items of 1 or 2 bytes
                pos += count_pad + 4
                pad = -pos % self.size
                if self.k > 1:
                    fmt.append(f"{count_pad}xI" if count_pad else "I")
                fmt.append(f"{pad}x{n}{self.code}" if pad else f"{n}{self.code}")
                pos += pad + n * self.size
            if len(self.structs) > 64:  # stages come and go: keep the latest few
                self.structs.clear()
            cached = self.structs[key] = (struct.Struct("".join(fmt)), (n,) * self.k)
        return cached

    def read(self, r: _Reader) -> list:
        r.pos += -r.pos % 4
        data, pos, k = r.data, r.pos, self.k
        if pos + 4 <= len(data):
            (n,) = _U32.unpack_from(data, pos)
            if 0 < n <= len(data):
                run, counts = self.struct(n, pos % 8)
                if k == 1:
                    end = pos + 4 + run.size
                    if end <= len(data):
                        r.pos = end
                        return [run.unpack_from(data, pos + 4)]
                elif pos + run.size <= len(data):
                    values = run.unpack_from(data, pos)
                    if values[:: n + 1] == counts:
                        r.pos = pos + run.size
                        m = n + 1
                        return [values[i * m + 1 : (i + 1) * m] for i in range(k)]
        code, size = self.code, self.size
        return [r.sequence(code, size) for _ in range(k)]

    def write(self, w: _Writer, seqs) -> None:
        n = len(seqs[0])
        if n and self.k == 1:
            w._align(4)
            run, _ = self.struct(n, (len(w.out) - w.origin) % 8)
            w.out += _U32.pack(n)
            w.out += run.pack(*seqs[0])
        elif n and all(len(s) == n for s in seqs):
            w._align(4)
            run, _ = self.struct(n, (len(w.out) - w.origin) % 8)
            args = []
            for s in seqs:
                args.append(n)
                args.extend(s)  # not +=: with a numpy array that would add n to each value
            w.out += run.pack(*args)
        else:
            for s in seqs:
                w.sequence(self.code, self.size, s)


# -- how each type of field is read and written -------------------------------------------------------------
def _reader(f: Field):
    """How the general path reads field ``f``: a function of a :class:`_Reader`."""
    if f.type == HEADER:
        return _Reader.header
    item, kind, n = item_type(f.type)
    if item == "string":
        if kind is None:
            return _Reader.string
        if kind == "seq":
            return _Reader.strings
        return lambda r: tuple(r.string() for _ in range(n))
    if item not in PRIMITIVES:
        raise ValueError(f"field {f.name!r}: the lockstep path reads no nested message ({f.type})")
    code, size = PRIMITIVES[item], size_of(item)
    fmt = "<" + code
    if kind is None:
        return _Reader.boolean if code == "?" else lambda r: r.take(fmt, size)
    if kind == "seq":
        return lambda r: r.sequence(code, size)
    if item in ("uint8", "byte", "char"):
        return lambda r: r.raw(n)
    return lambda r: r.items(code, size, n)


def _value_writer(type_: str):
    """How a field of ``type_`` is written: a function of (:class:`_Writer`, value), the value as an
    rclpy message holds it (or as a wire tuple does, for the types a lockstep message has but the header).

    A header's frame_id is written empty, as the lockstep encoders write it (a wire tuple carries
    none): it is not part of what a MAC covers.
    """
    if type_ == HEADER:

        def header(w, h):
            w.put("<i", 4, h.stamp.sec)
            w.put("<I", 4, h.stamp.nanosec)
            w.string("")

        return header
    item, kind, _ = item_type(type_)
    if item == "string":
        if kind is None:
            return _Writer.string
        return _Writer.strings if kind == "seq" else lambda w, v: [w.string(x) for x in v]
    if item not in PRIMITIVES:
        nested = layouts.layout_of(layouts.nested_class(item))
        if kind is None:
            return lambda w, v: w.message(nested, v)

        def messages(w, values):
            if kind == "seq":
                w.put("<I", 4, len(values))
            for v in values:
                w.message(nested, v)

        return messages
    code, size = PRIMITIVES[item], size_of(item)
    fmt = "<" + code
    if item == "byte":  # rclpy holds an octet as bytes of length 1
        plain = lambda v: v[0] if isinstance(v, bytes) else v
        if kind is None:
            return lambda w, v: w.put(fmt, 1, plain(v))
        return lambda w, v: (w.sequence if kind == "seq" else w.items)(code, size, [plain(x) for x in v])
    if kind is None:
        return lambda w, v: w.put(fmt, size, v)
    if kind == "seq":
        return lambda w, v: w.sequence(code, size, v)
    if item == "uint8":
        return lambda w, v: w.out.extend(bytes(v))  # a fixed uint8 array: its bytes (numpy, bytes, ints)
    return lambda w, v: w.items(code, size, v)


@functools.cache
def _object_writers(layout: Layout) -> tuple:
    return tuple((f.name, _value_writer(f.type)) for f in layout.fields)


def signed_bytes_of(msg) -> bytes:
    """The bytes the MAC of an rclpy message object covers (see :mod:`lss_ros.message_layouts`): for a
    lockstep message the same as :func:`signed_bytes` of its wire tuple."""
    layout = layouts.layout_of(type(msg))
    w = _Writer(layout.signed_kind)
    w.message(layout, msg, skip_mac=True)
    return bytes(w.out)


def _groups(fields):
    """``fields`` in runs: consecutive sequences of one primitive type together, every other field alone."""
    out = []
    for f in fields:
        item, kind, _ = item_type(f.type)
        if out and kind == "seq" and item in PRIMITIVES and item != "bool" and out[-1][0].type == f.type:
            out[-1].append(f)
        else:
            out.append([f])
    return out


def _bool_offsets(fields) -> list[int]:
    """Where the bools among fixed-size ``fields`` (after an empty-frame_id header) are, as offsets
    into the message (its encapsulation header included)."""
    out, pos = [], layouts.HEADER_END
    for f in fields:
        start = pos + -pos % size_of(item_type(f.type)[0])
        if f.type == "bool":
            out.append(4 + start)
        pos = fixed_format([f], pos)[1]
    return out
