"""One field table per lockstep message, and the CDR layouts derived from it.

A lockstep message (:data:`LOCKSTEP`) is written here once: its fields in
``.msg`` order with their ``.msg`` types. From that table come the
:mod:`lss_ros.wire` tuple's field names (``header`` is carried as
``stamp_ns``), the fixed-size ``struct`` layouts of the fast decoding and
encoding paths, the general decoder's steps, and the bytes the message's MAC
covers (:mod:`lss_ros.message_auth`). ``tests/msgs/test_lss_msgs.py`` checks
every table against the installed class (``get_fields_and_field_types()``),
so a field added to the ``.msg`` and not here fails there; adding a field
is one line here and one in the ``.msg``.

The layout is XCDR1 little-endian, as Fast DDS writes it: a 4-byte
encapsulation header (``00 01 00 00``), then the fields, each primitive
aligned to its size relative to the end of that header; a string is a
uint32 length counting its terminating NUL, then the bytes; a sequence a
uint32 count, then the items (aligned to their size when there are any);
a fixed array ``T[n]`` the n items, no count.

**What a MAC covers**: the message's type name as a CDR string
(:attr:`Layout.signed_kind`: a MAC of one message type is never one of
another's), then the message's CDR payload as :mod:`lss_ros.wire` writes it,
the ``mac`` field left out: ``header.frame_id`` empty (a wire tuple carries
none; the project's nodes write none), the alignment padding zeros. It is
computed from the values, not from the bytes received, so that nothing a
transport or another serializer may vary enters it: the encapsulation
options, the up to 3 bytes Fast DDS pads a payload with between processes
(a 77-byte command arrives as 80 bytes), and the padding between fields,
which rclpy's serializer leaves as its buffer held it. A ``uint8[16]`` is 16
bytes at alignment 1, so leaving it out moves no later field's alignment:
the bytes are those before the MAC field and those after it.

:func:`layout_of` gives the same table for any rclpy message class (nested
types included), read from the class: the MACs of the messages that travel
as objects (the assembly state, the hosts' announcements, the requests) are
computed from it.
"""

from __future__ import annotations

import functools
import importlib
import re
import struct
from typing import NamedTuple

#: .msg primitive type -> struct code (little-endian, standard sizes).
PRIMITIVES = {
    "bool": "?",
    "byte": "B",
    "char": "B",
    "int8": "b",
    "uint8": "B",
    "int16": "h",
    "uint16": "H",
    "int32": "i",
    "uint32": "I",
    "int64": "q",
    "uint64": "Q",
    "float32": "f",
    "float64": "d",
}
HEADER = "std_msgs/Header"
#: The name and type of every lockstep message's last field.
MAC_FIELD = ("mac", "uint8[16]")
#: A wire tuple carries ``header`` as its stamp, in ns.
STAMP_NS = "stamp_ns"
#: The payload offset where a header with an empty frame_id ends: stamp sec, nanosec, frame_id length 1, NUL.
HEADER_END = 13

_ARRAY = re.compile(r"^(?P<item>.+)\[(?P<bound><=)?(?P<n>\d*)\]$")


class Field(NamedTuple):
    """One field of a message: its name and its type as the ``.msg`` spells it.

    Types: a primitive of :data:`PRIMITIVES`, ``string`` (``string<=N``: bounded, the same bytes),
    ``T[]`` (a sequence; ``T[<=N]`` bounded, the same bytes), ``T[N]`` (a fixed array),
    ``pkg/Type`` (a nested message).
    """

    name: str
    type: str


def size_of(primitive: str) -> int:
    """Bytes (= CDR alignment) of a primitive type."""
    return struct.calcsize("<" + PRIMITIVES[primitive])


def item_type(type_: str) -> tuple[str, str | None, int | None]:
    """``(item, kind, n)`` of a field type: kind None (a scalar), ``"seq"`` or ``"array"`` (n items)."""
    m = _ARRAY.match(type_)
    if m is None:
        return _plain_string(type_), None, None
    item = _plain_string(m["item"])
    if m["n"] and not m["bound"]:
        return item, "array", int(m["n"])
    return item, "seq", None


def _plain_string(type_: str) -> str:
    return "string" if type_.startswith("string<=") else type_


def is_fixed(type_: str) -> bool:
    """Whether every message has the same bytes count for a field of this type (at a given alignment)."""
    item, kind, _ = item_type(type_)
    return item in PRIMITIVES and kind in (None, "array")


def fixed_format(fields, start: int) -> tuple[str, int]:
    """The struct format (no byte-order prefix) of fixed-size ``fields`` laid out from payload offset
    ``start``, with the alignment padding as pad bytes, and the payload offset where they end."""
    fmt, pos = [], start
    for f in fields:
        item, kind, n = item_type(f.type)
        if item not in PRIMITIVES or kind == "seq":
            raise ValueError(f"field {f.name!r} ({f.type}) has no fixed size")
        size = size_of(item)
        pad = -pos % size
        if pad:
            fmt.append(f"{pad}x")
        if kind == "array":
            fmt.append(f"{n}s" if item in ("uint8", "byte", "char") else f"{n}{PRIMITIVES[item]}")
            pos += pad + n * size
        else:
            fmt.append(PRIMITIVES[item])
            pos += pad + size
    return "".join(fmt), pos


def cdr_string(text: str) -> bytes:
    """``text`` as a CDR string: uint32 length (the NUL counted), the UTF-8 bytes, NUL."""
    data = text.encode("utf-8") + b"\0"
    return struct.pack("<I", len(data)) + data


class Layout:
    """A message's fields in order (``.msg`` names and types) and what follows from them.

    ``type_name``: e.g. ``lss_msgs/msg/ControlCommand``. ``names``: the field names of the
    :mod:`lss_ros.wire` tuple (``header`` as ``stamp_ns``). ``signed_kind``: the bytes a MAC
    covers before the payload (the type name as a CDR string: a MAC of one message type is never
    one of another's).
    """

    def __init__(self, type_name: str, fields) -> None:
        self.type_name = type_name
        self.fields = tuple(Field(*f) for f in fields)
        self.names = tuple(STAMP_NS if f.type == HEADER else f.name for f in self.fields)
        self.signed_kind = cdr_string(type_name)
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{type_name}: a field name repeats in {names}")

    def __repr__(self) -> str:
        return f"Layout({self.type_name!r}, {list(self.fields)!r})"

    def lockstep_parts(self) -> tuple[tuple[Field, ...], tuple[Field, ...]]:
        """The fields between the header and the MAC: ``(fixed, rest)``, ``fixed`` the leading run of
        fixed-size fields (at fixed offsets after an empty-frame_id header), ``rest`` from the first
        field of variable size on. ValueError unless the table is a lockstep message's: the header
        first, ``uint8[16] mac`` last, no other nested message."""
        f = self.fields
        if len(f) < 2 or f[0] != Field("header", HEADER) or f[-1] != Field(*MAC_FIELD):
            raise ValueError(f"{self.type_name}: a lockstep message starts with header and ends with uint8[16] mac")
        middle = f[1:-1]
        for x in middle:
            item, _, _ = item_type(x.type)
            if item not in PRIMITIVES and item != "string":
                raise ValueError(f"{self.type_name}: field {x.name!r} ({x.type}) is a nested message")
            if x.name == "mac":
                raise ValueError(f"{self.type_name}: only the last field may be the mac")
        k = next((i for i, x in enumerate(middle) if not is_fixed(x.type)), len(middle))
        return middle[:k], middle[k:]


def _msg_spelling(rosidl: str) -> str:
    """A type as ``get_fields_and_field_types()`` spells it, as the ``.msg`` spells it."""
    m = re.fullmatch(r"sequence<(.+?)(?:, (\d+))?>", rosidl)
    if m:
        return f"{_msg_spelling(m[1])}[{'<=' + m[2] if m[2] else ''}]"
    m = re.fullmatch(r"(.+)\[(\d+)\]", rosidl)
    if m:
        return f"{_msg_spelling(m[1])}[{m[2]}]"
    m = re.fullmatch(r"string<(\d+)>", rosidl)
    if m:
        return f"string<={m[1]}"
    return {"double": "float64", "float": "float32", "boolean": "bool", "octet": "byte"}.get(rosidl, rosidl)


def type_name_of(cls) -> str:
    """``pkg/msg/Name`` (``pkg/srv/Name_Request`` for a request) of an rclpy message class."""
    package, kind = cls.__module__.split(".")[:2]
    return f"{package}/{kind}/{cls.__name__}"


@functools.cache
def layout_of(cls) -> Layout:
    """The field table of an rclpy message class, read from ``get_fields_and_field_types()``."""
    return Layout(type_name_of(cls), [(n, _msg_spelling(t)) for n, t in cls.get_fields_and_field_types().items()])


@functools.cache
def nested_class(type_: str):
    """The rclpy class of a nested message type ``pkg/Type``."""
    package, name = type_.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


# -- the lockstep messages ----------------------------------------------------------------------------------
MEASUREMENT = Layout(
    "lss_msgs/msg/SubstructureMeasurement",
    [
        ("header", HEADER),
        ("stage", "uint32"),
        ("substructure", "uint32"),
        ("step", "uint64"),
        ("y", "float64"),
        ("ydot", "float64"),
        ("tip_z", "float64"),
        ("tip_zdot", "float64"),
        MAC_FIELD,
    ],
)
COMMAND = Layout(
    "lss_msgs/msg/ControlCommand",
    [
        ("header", HEADER),
        ("substructure", "uint32"),
        ("step", "uint64"),
        ("u", "float64"),
        ("law", "string"),
        MAC_FIELD,
    ],
)
ACK = Layout("lss_msgs/msg/StepAck", [("header", HEADER), ("step", "uint64"), ("finish", "bool"), MAC_FIELD])
PLANT_STEP = Layout(
    "lss_msgs/msg/PlantStep",
    [
        ("header", HEADER),
        ("step", "uint64"),
        ("stage", "uint32"),
        ("y", "float64[]"),
        ("ydot", "float64[]"),
        ("tip_z", "float64[]"),
        ("u_applied", "float64[]"),
        ("laws", "string[]"),
        ("law_index", "uint16[]"),
        MAC_FIELD,
    ],
)
COMMAND_BATCH = Layout(
    "lss_msgs/msg/ControlCommandBatch",
    [
        ("header", HEADER),
        ("host", "string"),
        ("hosted", "uint32[]"),
        ("substructure", "uint32[]"),
        ("step", "uint64[]"),
        ("u", "float64[]"),
        ("law", "string[]"),
        MAC_FIELD,
    ],
)
#: Every message the lockstep path sends as bytes (lss_ros.wire), by its rclpy class name.
LOCKSTEP = {
    "SubstructureMeasurement": MEASUREMENT,
    "ControlCommand": COMMAND,
    "StepAck": ACK,
    "PlantStep": PLANT_STEP,
    "ControlCommandBatch": COMMAND_BATCH,
}
