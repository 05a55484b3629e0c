"""The live 3-D view as a ``visualization_msgs/MarkerArray`` (needs the ROS message packages).

Trusses are drawn as line lists of their rods, panels as line lists of their
mesh and triangle lists of their surface (:mod:`lss_core.visualization`).

:func:`truss_marker_array` builds the message from a
:class:`~lss_core.dynamics.simulation.StructureSimulator` (the marker data
come from :mod:`lss_core.visualization`). :func:`truss_marker_array_cdr`
returns the same message already serialized (CDR; it deserializes to what
``rclpy.serialization.serialize_message`` of the message gives), built with
NumPy. ``Publisher.publish`` takes the bytes as they are, which costs a small part of
building the message object and having ``publish`` convert it.

Each marker: frame ``lss`` (:data:`~lss_core.visualization.FRAME_ID`),
action ADD, identity pose, lifetime 0 (until replaced), the given stamp.
"""

from __future__ import annotations

import struct
import weakref

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from lss_core.visualization import (
    FRAME_ID,
    LINE_LIST,
    SPHERE_LIST,
    TRIANGLE_LIST,
    MarkerData,
    TrussView,
    node_displacements,
)

__all__ = ["marker_array", "marker_array_cdr", "truss_marker_array", "truss_marker_array_cdr", "view_of"]

_TYPES = {LINE_LIST: Marker.LINE_LIST, SPHERE_LIST: Marker.SPHERE_LIST, TRIANGLE_LIST: Marker.TRIANGLE_LIST}
_views: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def view_of(sim) -> TrussView:
    """The :class:`TrussView` of a simulator, rebuilt only when a substructure was appended."""
    key = (sim.method, sim.n_present)
    cached = _views.get(sim)
    if cached is None or cached[0] != key:
        cached = (key, TrussView.from_simulator(sim))
        _views[sim] = cached
    return cached[1]


def _stamp(stamp) -> tuple[int, int]:
    if stamp is None:
        return 0, 0
    if isinstance(stamp, Time):
        return int(stamp.sec), int(stamp.nanosec)
    ns = int(stamp)  # ns since the epoch of the clock
    return ns // 1_000_000_000, ns % 1_000_000_000


# ---------------------------------------------------------------- message


def _fast_points_supported() -> bool:
    slots = set(getattr(Point, "__slots__", ()))
    return {"_x", "_y", "_z", "_check_fields"} <= slots


_FAST_POINTS = _fast_points_supported()


def _points(xyz: np.ndarray) -> list:
    """geometry_msgs/Point objects, filled through their slots (3x faster than Point(x=, y=, z=))."""
    rows = xyz.tolist()
    if not _FAST_POINTS:  # pragma: no cover - other generated code
        return [Point(x=x, y=y, z=z) for x, y, z in rows]
    new = Point.__new__
    out = []
    append = out.append
    for x, y, z in rows:
        p = new(Point)
        p._check_fields = False
        p._x = x
        p._y = y
        p._z = z
        append(p)
    return out


def marker_array(data, stamp=None) -> MarkerArray:
    """A MarkerArray from :class:`~lss_core.visualization.MarkerData` items."""
    sec, nanosec = _stamp(stamp)
    markers = []
    for d in data:
        m = Marker()
        m.header.frame_id = FRAME_ID
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        m.ns, m.id, m.type, m.action = d.ns, int(d.id), _TYPES[d.type], Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in d.scale)
        m.color = ColorRGBA(r=float(d.color[0]), g=float(d.color[1]), b=float(d.color[2]), a=float(d.color[3]))
        m.points = _points(d.points)
        if d.colors is not None:
            m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in np.asarray(d.colors, dtype=np.float64).tolist()]
        markers.append(m)
    return MarkerArray(markers=markers)


def truss_marker_array(sim, exaggeration: float = 100.0, stamp=None) -> MarkerArray:
    """The deformed structure of ``sim`` (displacements times ``exaggeration``) as a MarkerArray.

    ``stamp``: builtin_interfaces/Time, ns, or None (zero).
    """
    return marker_array(view_of(sim).markers(node_displacements(sim), exaggeration), stamp)


# ------------------------------------------------------ serialized (CDR)

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian


class _CdrWriter:
    """XCDR1 little endian, alignment counted from the end of the encapsulation header."""

    def __init__(self) -> None:
        self.parts: list = [_ENCAPSULATION]
        self.size = 0  # bytes after the encapsulation header

    def _put(self, data: bytes) -> None:
        self.parts.append(data)
        self.size += len(data)

    def align(self, n: int) -> None:
        pad = -self.size % n
        if pad:
            self._put(b"\x00" * pad)

    def pack(self, alignment: int, fmt: str, *values) -> None:
        self.align(alignment)
        self._put(struct.pack("<" + fmt, *values))

    def string(self, text: str) -> None:
        raw = text.encode("utf-8")
        self.pack(4, "I", len(raw) + 1)
        self._put(raw + b"\x00")

    def array(self, values: np.ndarray, dtype: str, alignment: int) -> None:
        """A sequence<struct of `dtype` fields>: the count, then the packed elements."""
        values = np.ascontiguousarray(values, dtype=dtype)
        count = values.shape[0] if values.ndim else 0
        self.pack(4, "I", count)
        if count:
            self.align(alignment)
            self._put(values.tobytes())

    def getvalue(self) -> bytes:
        return b"".join(self.parts)


def _write_marker(w: _CdrWriter, d: MarkerData, sec: int, nanosec: int) -> None:
    w.pack(4, "iI", sec, nanosec)  # header.stamp
    _head(w, d)
    w.array(d.points, "<f8", 8)
    w.array(np.zeros((0, 4)) if d.colors is None else d.colors, "<f4", 4)
    _tail(w)


def _head(w: _CdrWriter, d: MarkerData) -> None:
    """A marker's fields after its stamp, up to its points: the same for the same marker every view."""
    w.string(FRAME_ID)
    w.string(d.ns)
    w.pack(4, "iii", int(d.id), _TYPES[d.type], Marker.ADD)
    w.pack(8, "7d", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # pose: position, orientation (x, y, z, w)
    w.pack(8, "3d", *(float(v) for v in d.scale))
    w.pack(4, "4f", *(float(v) for v in d.color))
    w.pack(4, "iI", 0, 0)  # lifetime
    w.pack(1, "?", False)  # frame_locked


def _tail(w: _CdrWriter) -> None:
    """A marker's fields after its colors: the same in every marker."""
    w.string("")  # texture_resource
    w.pack(4, "iI", 0, 0)  # texture.header.stamp
    w.string("")  # texture.header.frame_id
    w.string("")  # texture.format
    w.pack(4, "I", 0)  # texture.data
    w.pack(4, "I", 0)  # uv_coordinates
    w.string("")  # text
    w.string("")  # mesh_resource
    w.string("")  # mesh_file.filename
    w.pack(4, "I", 0)  # mesh_file.data
    w.pack(1, "?", False)  # mesh_use_embedded_materials


#: (what a segment holds, its first byte's offset mod 8) -> its bytes (what _head or _tail writes there)
_SEGMENTS: dict = {}
_ZEROS = tuple(bytes(n) for n in range(8))
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _segment(key, residue: int, write) -> bytes:
    """The bytes ``write(w)`` makes from payload offset ``residue`` (mod 8, the alignment is relative)."""
    seg = _SEGMENTS.get((key, residue))
    if seg is None:
        w = _CdrWriter()
        w.parts, w.size = [], residue
        write(w)
        seg = b"".join(w.parts)
        if len(_SEGMENTS) > 20_000:  # the markers of other structures: keep the latest ones
            _SEGMENTS.clear()
        _SEGMENTS[(key, residue)] = seg
    return seg


def marker_array_cdr(data, stamp=None) -> bytes:
    """The serialized MarkerArray of :class:`~lss_core.visualization.MarkerData` items.

    What does not change from view to view (a marker's name, type, scale and colour, the empty fields
    after its points) is written once and reused: a marker costs a few byte copies, not its 30 fields
    one by one (a view of 1000 substructures, 8.6 MB, took 38-56 ms to serialize field by field).
    """
    sec, nanosec = _stamp(stamp)
    data = list(data)
    stamp_bytes = _STAMP.pack(sec, nanosec)
    parts = [_ENCAPSULATION, _U32.pack(len(data))]
    size = 4  # bytes after the encapsulation header
    for d in data:
        pad = -size % 4
        if pad:
            parts.append(_ZEROS[pad])
        parts.append(stamp_bytes)
        size += pad + 8
        key = (d.ns, int(d.id), d.type, tuple(float(v) for v in d.scale), tuple(float(v) for v in d.color))
        head = _segment(key, size % 8, lambda w, d=d: _head(w, d))
        parts.append(head)
        size += len(head)
        for values, dtype, alignment in (
            (d.points, "<f8", 8),
            (np.zeros((0, 4)) if d.colors is None else d.colors, "<f4", 4),
        ):
            values = np.ascontiguousarray(values, dtype=dtype)
            count = values.shape[0] if values.ndim else 0
            pad = -size % 4
            if pad:
                parts.append(_ZEROS[pad])
            parts.append(_U32.pack(count))
            size += pad + 4
            if count:
                pad = -size % alignment
                if pad:
                    parts.append(_ZEROS[pad])
                parts.append(values.data)  # joined without a copy of its own
                size += pad + values.nbytes
        tail = _segment("tail", size % 8, _tail)
        parts.append(tail)
        size += len(tail)
    return b"".join(parts)


def marker_array_cdr_field_by_field(data, stamp=None) -> bytes:
    """:func:`marker_array_cdr` written field by field (what it must equal; the tests compare the two)."""
    sec, nanosec = _stamp(stamp)
    data = list(data)
    w = _CdrWriter()
    w.pack(4, "I", len(data))
    for d in data:
        _write_marker(w, d, sec, nanosec)
    return w.getvalue()


def truss_marker_array_cdr(sim, exaggeration: float = 100.0, stamp=None) -> bytes:
    """:func:`truss_marker_array`, serialized: pass it to ``Publisher.publish`` as it is."""
    return marker_array_cdr(view_of(sim).markers(node_displacements(sim), exaggeration), stamp)
