"""The lockstep wire format (lss_ros.wire) agrees with rclpy's serialization, and its MACs cover its bytes.

rclpy's serialize_message/deserialize_message are the reference: every
encoder's bytes must deserialize to the same fields, and every decoder must
read what rclpy serializes (with any frame_id a foreign publisher may set).
A MAC covers the type name and the CDR payload but the MAC field: every byte
a decoder reads, none it passes over (see lss_ros.message_layouts).
"""

import math
import struct

import numpy as np
import pytest

from lss_core.auth import NO_MAC, TOPIC, RunKey, Signer, channel_tag
from lss_ros import message_auth, message_layouts, wire

MAC = bytes(range(16))


def _message(cls, frame_id="", stamp_ns=0, **fields):
    msg = cls()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = frame_id
    for k, v in fields.items():
        setattr(msg, k, v)
    msg.mac = np.frombuffer(MAC, dtype=np.uint8)
    return msg


def _roundtrip(data, cls):
    from rclpy.serialization import deserialize_message

    return deserialize_message(data, cls)


def _serialize(msg):
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


MEASUREMENT = wire.Measurement(12_000_000_345, 4, 2, 2**40 + 7, 1.5e-3, -2.0, 3.25, 1e-9, MAC)
COMMAND = wire.Command(7_500_000_000, 3, 2**33 + 1, -1.25e-3, "pd_consensus", MAC)


def test_a_measurement_encodes_as_rclpy_reads_it():
    from lss_msgs.msg import SubstructureMeasurement

    m = _roundtrip(wire.encode_measurement(MEASUREMENT), SubstructureMeasurement)
    got = (_stamp_ns(m), m.stage, m.substructure, m.step, m.y, m.ydot, m.tip_z, m.tip_zdot, m.mac.tobytes())
    assert got == tuple(MEASUREMENT) and m.header.frame_id == ""


@pytest.mark.parametrize("frame_id", ["", "a", "abcdefg"])
def test_a_measurement_decodes_from_rclpy(frame_id):
    from lss_msgs.msg import SubstructureMeasurement

    f = MEASUREMENT
    msg = _message(SubstructureMeasurement, frame_id, f.stamp_ns, stage=f.stage, substructure=f.substructure,
                   step=f.step, y=f.y, ydot=f.ydot, tip_z=f.tip_z, tip_zdot=f.tip_zdot)  # fmt: skip
    assert wire.decode_measurement(_serialize(msg)) == f


@pytest.mark.parametrize("law", ["pd_consensus", "off", "x" * 7, ""])
def test_a_command_round_trips_through_rclpy(law):
    from lss_msgs.msg import ControlCommand

    c = COMMAND._replace(law=law)
    m = _roundtrip(wire.encode_command(c), ControlCommand)
    assert (_stamp_ns(m), m.substructure, m.step, m.u, m.law, m.mac.tobytes()) == tuple(c)
    for frame_id in ("", "abc"):
        msg = _message(ControlCommand, frame_id, c.stamp_ns, substructure=c.substructure, step=c.step, u=c.u, law=law)
        assert wire.decode_command(_serialize(msg)) == c


@pytest.mark.parametrize("finish", [False, True])
def test_an_ack_round_trips_through_rclpy(finish):
    from lss_msgs.msg import StepAck

    a = wire.Ack(3_000_000_001, 99, finish, MAC)
    m = _roundtrip(wire.encode_ack(a), StepAck)
    assert (_stamp_ns(m), m.step, m.finish, m.mac.tobytes()) == tuple(a)
    assert wire.decode_ack(_serialize(_message(StepAck, "frame", a.stamp_ns, step=99, finish=finish))) == a


@pytest.mark.parametrize("n", [0, 1, 2, 3, 18])
def test_a_plant_step_round_trips_through_rclpy(n):
    from lss_msgs.msg import PlantStep

    rng = np.random.default_rng(n)
    arrays = [tuple(float(x) for x in rng.normal(size=n)) for _ in range(4)]
    names = [("off", "pd_consensus", "", "timeout:hold_last", "dvf")[k % 5] for k in range(n)]  # odd lengths
    laws, law_index = wire.law_table(names)
    p = wire.PlantStep(5_000_000_000, 500, n, *arrays, laws, law_index, MAC)
    assert [p.law_of(j) for j in range(1, n + 1)] == names
    m = _roundtrip(wire.encode_plant_step(p), PlantStep)
    got = (_stamp_ns(m), m.step, m.stage, tuple(m.y), tuple(m.ydot), tuple(m.tip_z), tuple(m.u_applied),
           tuple(m.laws), tuple(m.law_index))  # fmt: skip
    assert got == tuple(p)[:-1] and m.mac.tobytes() == MAC
    assert [m.laws[i] for i in m.law_index] == names
    msg = _message(PlantStep, "xy", p.stamp_ns, step=500, stage=n, y=arrays[0], ydot=arrays[1], tip_z=arrays[2],
                   u_applied=arrays[3], laws=list(laws), law_index=list(law_index))  # fmt: skip
    assert wire.decode_plant_step(_serialize(msg)) == p
    assert wire.well_formed_step(p)
    assert not wire.well_formed_step(p._replace(law_index=(*law_index, 0)))
    if n:
        assert not wire.well_formed_step(p._replace(law_index=(len(laws), *law_index[1:])))  # points past laws


def test_the_law_table_names_each_law_once_in_order_of_first_use():
    assert wire.law_table(["b", "a", "b", "", "a"]) == (("b", "a", ""), (0, 1, 0, 2, 1))
    assert wire.law_table([]) == ((), ())


def test_the_clock_encodes_as_rclpy_reads_it():
    from rosgraph_msgs.msg import Clock

    c = _roundtrip(wire.encode_clock(7_000_000_009), Clock)
    assert (c.clock.sec, c.clock.nanosec) == (7, 9)


@pytest.mark.parametrize(
    "decode", [wire.decode_measurement, wire.decode_command, wire.decode_ack, wire.decode_plant_step]
)
def test_what_is_not_the_message_is_a_decode_error(decode):
    for data in (b"", b"\x00\x01\x00\x00", b"\x01\x00\x00\x00" + bytes(64)):
        with pytest.raises(wire.DecodeError):
            decode(data)


def test_a_cut_message_is_a_decode_error():
    for data, decode in [
        (wire.encode_measurement(MEASUREMENT), wire.decode_measurement),
        (wire.encode_command(COMMAND), wire.decode_command),
        (wire.encode_ack(wire.Ack(0, 1, True, MAC)), wire.decode_ack),
        (wire.encode_plant_step(wire.PlantStep(0, 1, 2, (1.0, 2.0), (1.0, 2.0), (1.0, 2.0), (0.0, 0.0),
                                               ("pd_consensus",), (0, 0), MAC)), wire.decode_plant_step),
    ]:  # fmt: skip
        with pytest.raises(wire.DecodeError):
            decode(data[:-5])


def _padded_to_4(data: bytes) -> bytes:
    """``data`` as another process receives it from Fast DDS: zero-padded to a multiple of 4 bytes
    (seen here: a 77-byte ControlCommand arrived as 80 bytes, its encapsulation options still 00 00)."""
    return data + bytes(-len(data) % 4)


@pytest.mark.parametrize("law", ["pd_consensus", "pd", "abc", "abcd"])
def test_what_fast_dds_pads_on_its_way_between_processes_decodes_on_the_fast_path(law, monkeypatch):
    step = wire.PlantStep(5_000_000_007, 9, 3, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0),
                          (0.5, 0.25, 0.125), (law, ""), (0, 1, 0), MAC)  # fmt: skip
    cases = [
        (wire.encode_command(COMMAND._replace(law=law)), wire.decode_command, COMMAND._replace(law=law)),
        (wire.encode_ack(wire.Ack(3, 8, True, MAC)), wire.decode_ack, wire.Ack(3, 8, True, MAC)),
        (wire.encode_measurement(MEASUREMENT), wire.decode_measurement, MEASUREMENT),
        (wire.encode_plant_step(step), wire.decode_plant_step, step),
    ]

    def general_path(self):
        raise AssertionError("the general path ran")

    monkeypatch.setattr(wire._Reader, "header", general_path)  # the fast paths never read a header with it
    for data, decode, fields in cases:
        for padded in {data, _padded_to_4(data), data + bytes(3)}:
            assert decode(padded) == fields


def test_a_plant_step_whose_arrays_differ_in_length_decodes_on_the_general_path():
    arrays = [(1.0, 2.0), (3.0, 4.0), (5.0,), (6.0, 7.0)]
    p = wire.PlantStep(0, 1, 2, *arrays, ("pd_consensus",), (0, 0), MAC)
    assert wire.decode_plant_step(wire.encode_plant_step(p)) == p
    assert not wire.well_formed_step(p)


def test_non_finite_values_decode_as_they_are():
    assert math.isnan(wire.decode_command(wire.encode_command(COMMAND._replace(u=math.nan))).u)


# -- what a MAC covers: the CDR bytes of the message but its MAC -------------------------------------------
def _step(n, laws=("pd_consensus",), law_index=None):
    return wire.PlantStep(
        5_000_000_007, 9, n, tuple(0.1 * k for k in range(n)), tuple(1.0 + k for k in range(n)),
        tuple(-2.5 * k for k in range(n)), tuple(1e-3 * k for k in range(n)), laws,
        tuple(law_index if law_index is not None else (0,) * n), MAC,
    )  # fmt: skip


CASES = [
    MEASUREMENT,
    MEASUREMENT._replace(y=math.nan, tip_zdot=-math.inf),
    COMMAND,
    COMMAND._replace(law="λ-law", u=-math.nan),
    COMMAND._replace(law=""),
    wire.Ack(0, 41, True, MAC),
    wire.Ack(3_000_000_001, 41, False, MAC),
    _step(3, ("λ-law", "timeout:zero"), (1, 0, 0)),
    _step(0, ()),
    _step(18),
    # The plant's own arrays (numpy), a NaN with a payload, infinities.
    wire.PlantStep(0, 9, 3, np.array([0.1, -0.0, 1e300]), (1.0, 2.5, np.float64(3.0)),
                   (struct.unpack("<d", bytes.fromhex("010000000000f87f"))[0], math.inf, -math.inf),
                   np.zeros(3), ("pd_consensus",), (0, 0, 0), MAC),
    wire.CommandBatch(3_000_000_007, "/lss/controller_host_1", (1, 2, 3), (1, 3), (7, 7), (0.5, -0.25),
                      ("pd_consensus", "off"), MAC),
    wire.CommandBatch(0, "h", (), (), (), (), (), MAC),
]  # fmt: skip
ENCODE = {
    wire.Measurement: wire.encode_measurement,
    wire.Command: wire.encode_command,
    wire.Ack: wire.encode_ack,
    wire.PlantStep: wire.encode_plant_step,
    wire.CommandBatch: wire.encode_command_batch,
}
DECODE = {
    wire.Measurement: wire.decode_measurement,
    wire.Command: wire.decode_command,
    wire.Ack: wire.decode_ack,
    wire.PlantStep: wire.decode_plant_step,
    wire.CommandBatch: wire.decode_command_batch,
}
_IDS = [f"{type(c).__name__}-{i}" for i, c in enumerate(CASES)]


def _same(a, b) -> bool:
    """Two wire tuples with the same values, floats bit for bit (a NaN equals itself)."""

    def plain(v):
        if isinstance(v, float):
            return struct.pack("<d", v)
        if isinstance(v, (tuple, list, np.ndarray)):
            return tuple(plain(x) for x in v)
        return v

    return type(a) is type(b) and all(plain(x) == plain(y) for x, y in zip(a, b))


def _rclpy_class(cls):
    from lss_msgs import msg

    return getattr(msg, wire.CODECS[cls].layout.type_name.rsplit("/", 1)[1])


def test_each_wire_tuple_has_its_tables_fields_and_the_mac_last():
    for cls, codec in wire.CODECS.items():
        assert cls._fields == codec.layout.names and cls._fields[-1] == "mac"
        assert codec.layout in message_layouts.LOCKSTEP.values()
    assert set(wire.CODECS) == set(ENCODE)


@pytest.mark.parametrize("fields", CASES, ids=_IDS)
def test_a_mac_covers_the_type_name_then_the_cdr_payload_without_the_mac(fields):
    layout = wire.CODECS[type(fields)].layout
    data = ENCODE[type(fields)](fields)
    assert wire.signed_bytes(fields) == layout.signed_kind + data[4:-16] and data[-16:] == fields.mac
    assert layout.signed_kind == message_layouts.cdr_string(layout.type_name)
    key = RunKey.generate()
    tag = channel_tag(TOPIC, message_auth.topic_of(fields))
    assert message_auth.signed(Signer(key), fields).mac == key.mac_of(tag + layout.signed_kind + data[4:-16])


@pytest.mark.parametrize("fields", CASES, ids=_IDS)
def test_the_message_object_path_signs_the_same_bytes_frame_id_aside(fields):
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(ENCODE[type(fields)](fields), _rclpy_class(type(fields)))
    assert wire.signed_bytes_of(msg) == wire.signed_bytes(fields)
    signer = Signer(RunKey.generate())
    good = message_auth.signed(signer, fields)
    assert bytes(message_auth.sign(signer, msg).mac) == good.mac
    msg.header.frame_id = "a frame"  # not signed: a wire tuple carries none
    assert message_auth.authentic(signer, msg)


def _changes(type_: str, value):
    """Values of a field of ``type_`` that differ from ``value``."""
    item, kind, _ = message_layouts.item_type(type_)
    if kind == "seq":
        value = tuple(value)
        extra = {"string": "x", "float64": 0.0, "bool": False, "byte": b"\0"}.get(item, 0)
        out = [(*value, extra)]
        if value:
            out += [value[:-1], (*_changes(item, value[0])[:1], *value[1:])]
        return out
    if item == "bool":
        return [not value]
    if item == "byte":  # rclpy holds an octet as bytes of length 1
        return [bytes([value[0] ^ 1])]
    if item == "string":
        return [value + "x", "x" + value] if value else ["x"]
    if item == "float64":
        if math.isnan(value):  # another NaN: the bits are what is signed
            other = struct.unpack("<d", struct.pack("<Q", struct.unpack("<Q", struct.pack("<d", value))[0] ^ 1))[0]
            return [0.0, other]
        return [math.nextafter(value, math.inf), -value if value else 1.0] if math.isfinite(value) else [0.0]
    return [value + 1, value - 1] if value else [value + 1]


@pytest.mark.parametrize("fields", CASES, ids=_IDS)
def test_a_signed_wire_message_checks_and_a_change_of_any_field_the_stamp_included_does_not(fields):
    signer, other = Signer(RunKey.generate()), Signer(RunKey.generate())
    good = message_auth.signed(signer, fields)
    assert message_auth.wire_authentic(signer, good) and not message_auth.wire_authentic(other, good)
    assert message_auth.signed(Signer(None), fields).mac == NO_MAC
    layout = wire.CODECS[type(fields)].layout
    for f, name, value in zip(layout.fields[:-1], layout.names, good):
        for changed in _changes("uint64" if f.type == message_layouts.HEADER else f.type, value):
            bad = good._replace(**{name: changed})
            assert not message_auth.wire_authentic(signer, bad), (name, changed)


@pytest.mark.parametrize("fields", CASES, ids=_IDS)
def test_every_byte_the_decoders_read_is_signed_and_none_they_pass_over(fields):
    """Each byte of the message changed in turn: the MAC still checks exactly when the message decodes
    to the same values (a byte of alignment padding, the encapsulation options); what the transport
    appends (up to 3 bytes to a multiple of 4) changes nothing either."""
    signer = Signer(RunKey.generate())
    good = message_auth.signed(signer, fields)
    data, decode = ENCODE[type(fields)](good), DECODE[type(fields)]
    passed_over = 0
    for i in range(len(data)):
        for flip in (0x01, 0xFF):
            changed = bytearray(data)
            changed[i] ^= flip
            try:
                got = decode(bytes(changed))
            except wire.DecodeError:
                continue
            same = _same(got, good)
            passed_over += same
            assert message_auth.wire_authentic(signer, got) == same, (i, flip, got)
    assert passed_over >= 2 * 2  # the encapsulation options at least
    options = data[:2] + b"\x00\x03" + data[4:]
    for padded in (data + bytes(-len(data) % 4), data + b"\xab" * 3, options):
        assert message_auth.wire_authentic(signer, decode(padded))


@pytest.mark.parametrize("fields", CASES, ids=_IDS)
def test_the_fast_and_the_general_path_read_rclpy_s_bytes_alike(fields, monkeypatch):
    """rclpy's serialization (its padding bytes uninitialized, its buffer sometimes longer than the
    message), padded as Fast DDS pads between processes or not: the fast path reads what the general
    path reads."""
    from rclpy.serialization import deserialize_message, serialize_message

    cls = type(fields)
    data = serialize_message(deserialize_message(ENCODE[cls](fields), _rclpy_class(cls)))
    general = wire.CODECS[cls].general
    cases = [data, data + bytes(-len(data) % 4), data + bytes(3)]
    expected = [general(d) for d in cases]
    assert all(_same(e, fields) for e in expected)

    def no_general_path(self):
        raise AssertionError("the general path ran")

    monkeypatch.setattr(wire._Reader, "header", no_general_path)  # the fast paths never read a header with it
    for d, e in zip(cases, expected):
        if len(d) <= len(ENCODE[cls](fields)) + 3:  # rclpy's buffer may run longer: then only the general path
            assert _same(DECODE[cls](d), e)


def test_a_mac_of_one_message_type_is_not_one_of_another():
    """Two messages whose payloads are the same bytes: the type name in front of them tells them apart."""
    ack = wire.Ack(0, 2**32 + 5, True, MAC)
    body = wire.encode_ack(ack)[4:-16]
    signer = Signer(RunKey.generate())
    assert message_auth.signed(signer, ack).mac != signer.mac_of(message_layouts.cdr_string("other") + body)


# -- ControlCommandBatch (a controller host's commands in one message) --------------------------------------
def _batch(n):
    return wire.CommandBatch(
        3_000_000_007,
        "/lss/controller_host_1",
        tuple(range(1, 10)),
        tuple(range(1, n + 1)),
        tuple(2**34 + k for k in range(n)),
        tuple(0.25 * k - 1e-3 for k in range(n)),
        tuple("pd_consensus" if k % 2 else "off" for k in range(n)),
        MAC,
    )


def _batch_message(b, frame_id=""):
    from lss_msgs.msg import ControlCommandBatch

    return _message(ControlCommandBatch, frame_id, b.stamp_ns, host=b.host, hosted=list(b.hosted),
                    substructure=list(b.substructure), step=list(b.step), u=list(b.u), law=list(b.law))  # fmt: skip


@pytest.mark.parametrize("n", [0, 1, 2, 9])
def test_a_command_batch_round_trips_through_rclpy(n):
    from lss_msgs.msg import ControlCommandBatch

    b = _batch(n)
    m = _roundtrip(wire.encode_command_batch(b), ControlCommandBatch)
    got = (_stamp_ns(m), m.host, tuple(m.hosted), tuple(m.substructure), tuple(m.step), tuple(m.u), tuple(m.law))
    assert got == tuple(b)[:-1] and m.mac.tobytes() == MAC
    for frame_id in ("", "ab"):
        assert wire.decode_command_batch(_serialize(_batch_message(b, frame_id))) == b
    assert list(b.commands()) == list(zip(b.substructure, b.step, b.u, b.law))


def test_a_batch_with_arrays_of_different_lengths_or_cut_short_is_a_decode_error():
    b = _batch(3)
    with pytest.raises(wire.DecodeError):
        wire.decode_command_batch(_serialize(_batch_message(b._replace(u=b.u[:2]))))
    with pytest.raises(wire.DecodeError):
        wire.decode_command_batch(wire.encode_command_batch(b)[:-5])
    with pytest.raises(wire.DecodeError):
        wire.decode_command_batch(b"\x00\x01\x00\x00" + bytes(3))


def test_a_signed_batch_checks_on_both_paths_and_any_changed_field_fails():
    signer, other = Signer(RunKey.generate()), Signer(RunKey.generate())
    good = message_auth.signed(signer, _batch(4))
    assert message_auth.wire_authentic(signer, good) and not message_auth.wire_authentic(other, good)
    msg = _batch_message(good)
    msg.mac = np.frombuffer(good.mac, dtype=np.uint8)
    assert message_auth.authentic(signer, msg)  # the message-object path computes the same MAC
    for changed in (
        good._replace(host="/lss/controller_host_2"),
        good._replace(hosted=good.hosted[:-1]),
        good._replace(substructure=(2, 1, 3, 4)),
        good._replace(step=(good.step[0] + 1, *good.step[1:])),
        good._replace(u=(good.u[0] + 1e-12, *good.u[1:])),
        good._replace(law=("off", *good.law[1:]) if good.law[0] != "off" else ("pd_local", *good.law[1:])),
    ):
        assert not message_auth.wire_authentic(signer, changed), changed


# -- MACs of message objects (the assembly state, the hosts' announcements, the requests) -------------------
def _objects():
    """One of each message that travels as an object, every field set (nested ones and empty arrays too)."""
    from lss_msgs.msg import AssemblyState, ControllerHostAnnouncement, SubstructureInfo
    from lss_msgs.srv import AppendSubstructure, LoadController, ManagerControl, SwitchControlLaw, UnloadController
    from rcl_interfaces.msg import Parameter, ParameterValue

    state = AssemblyState(stage=2, stage_started_at=12.5, plan="c5", finished=True)
    state.header.stamp.sec, state.header.stamp.nanosec = 12, 500_000_001
    state.substructures = [
        SubstructureInfo(index=1, type_name="truss_bay13", neighbours=[2], x_offset=0.0, attached_at=0.0),
        SubstructureInfo(index=2, type_name="a", neighbours=[1], x_offset=19.5, attached_at=12.5),
    ]
    values = [
        ParameterValue(type=2, integer_value=3),
        ParameterValue(type=1, bool_value=True),
        ParameterValue(type=3, double_value=-0.25),
        ParameterValue(type=4, string_value="pd_consensus"),
        ParameterValue(type=5, byte_array_value=[b"\x01", b"\xff"]),
        ParameterValue(type=6, bool_array_value=[True, False, True]),
        ParameterValue(type=7, integer_array_value=[1, -2]),
        ParameterValue(type=8, double_array_value=[1.0, 2.5]),
        ParameterValue(type=9, string_array_value=["a", "bb"]),
    ]
    load = LoadController.Request(node_name="controller_3", node_namespace="/lss", nonce=2**64 - 1, issued_ns=-7)
    load.parameters = [Parameter(name=f"p{i}", value=v) for i, v in enumerate(values)]
    switch = SwitchControlLaw.Request(substructure=3, law="pd", param_names=["kp"], param_values=[], strictness=2)
    switch.timeout.sec, switch.at_step, switch.nonce, switch.issued_ns = 4, 7, 9, 11
    return [
        state,
        ControllerHostAnnouncement(node="/lss/controller_host_b", substructures="1-3", served=[1, 2, 3], incarnation=5),
        AppendSubstructure.Request(type_name="truss_bay13", nonce=1, issued_ns=2),
        load,
        UnloadController.Request(unique_id=42, nonce=3, issued_ns=4),
        ManagerControl.Request(command="pause", nonce=5, issued_ns=6),
        switch,
        SwitchControlLaw.Request(law="off", param_names=["a", "b"], param_values=[1.0, 2.0]),
    ]


def _object_changes(msg):
    """Copies of ``msg`` with one field changed each (each top-level field, and one inside each nested one)."""
    import copy

    layout = message_layouts.layout_of(type(msg))
    out = []
    for f in layout.fields:
        if f.name == "mac":
            continue
        item, kind, _ = message_layouts.item_type(f.type)
        value = getattr(msg, f.name)
        if item in message_layouts.PRIMITIVES or item == "string":
            changed_values = _changes(f.type, value)
        elif kind == "seq":
            changed_values = [list(value)[:-1]] if len(value) else []
            for i in range(len(value)):  # each element: its every field changed in turn
                for inner in _object_changes(value[i]):
                    changed_values.append([*value[:i], inner, *value[i + 1 :]])
        else:
            changed_values = _object_changes(value)
        for v in changed_values:
            c = copy.deepcopy(msg)
            setattr(c, f.name, v)
            out.append((f.name, c))
    if layout.type_name == "std_msgs/msg/Header":
        return [c for name, c in out if name == "stamp"]  # the frame_id is not signed
    return [c for _, c in out]


@pytest.mark.parametrize("msg", _objects(), ids=lambda m: type(m).__name__)
def test_a_message_objects_mac_covers_its_type_name_then_its_cdr_payload_without_the_mac(msg):
    from rclpy.serialization import deserialize_message

    cls = type(msg)
    msg.mac = np.frombuffer(MAC, dtype=np.uint8)
    kind = message_layouts.cdr_string(message_layouts.type_name_of(cls))
    signed = wire.signed_bytes_of(msg)
    assert signed.startswith(kind)
    assert deserialize_message(wire.ENCAPSULATION + signed[len(kind) :] + MAC, cls) == msg


@pytest.mark.parametrize("msg", _objects(), ids=lambda m: type(m).__name__)
def test_a_signed_message_object_checks_and_a_change_of_any_field_does_not(msg):
    signer, other = Signer(RunKey.generate()), Signer(RunKey.generate())
    message_auth.sign(signer, msg)
    assert message_auth.authentic(signer, msg) and not message_auth.authentic(other, msg)
    changes = _object_changes(msg)
    assert len(changes) >= len(message_layouts.layout_of(type(msg)).fields) - 1
    for changed in changes:
        assert not message_auth.authentic(signer, changed), changed
    if hasattr(msg, "header"):
        msg.header.frame_id = "another frame"  # not signed
        assert message_auth.authentic(signer, msg)
    assert bytes(message_auth.sign(Signer(None), msg).mac) == NO_MAC


# -- tables of the other shapes (a field added where none of today's messages has one) ---------------------
SHAPES = {
    "fixed, bools": [("header", "std_msgs/Header"), ("a", "bool"), ("b", "uint16"), ("c", "bool"), ("d", "float64")],
    "a bool, a string, fields after it": [
        ("header", "std_msgs/Header"),
        ("flag", "bool"),
        ("name", "string"),
        ("count", "uint32"),
        ("x", "float64"),
        ("small", "int8"),
    ],
    "a string, a bool after it": [("header", "std_msgs/Header"), ("name", "string"), ("ok", "bool")],
    "sequences": [
        ("header", "std_msgs/Header"),
        ("flag", "bool"),
        ("a", "float64[]"),
        ("b", "float64[]"),
        ("tag", "string"),
        ("c", "int16[]"),
        ("d", "int16[]"),
        ("e", "float32[3]"),
        ("f", "bool[]"),
        ("g", "uint64"),
        ("names", "string[]"),
    ],
}


def _shape_values(fields, rng, n):
    """Values for a table's fields (n items per sequence; a string of n characters)."""
    out = []
    for _, type_ in fields:
        item, kind, size = message_layouts.item_type(type_)
        if type_ == message_layouts.HEADER:
            out.append(int(rng.integers(0, 2**40)))
            continue
        one = {
            "bool": lambda: bool(rng.integers(0, 2)),
            "uint16": lambda: int(rng.integers(0, 2**16)),
            "uint32": lambda: int(rng.integers(0, 2**32)),
            "uint64": lambda: int(rng.integers(0, 2**63)),
            "int8": lambda: int(rng.integers(-128, 128)),
            "int16": lambda: int(rng.integers(-(2**15), 2**15)),
            "float64": lambda: float(rng.normal()),
            "float32": lambda: float(np.float32(rng.normal())),
            "string": lambda: "λ" * (n % 2) + "x" * n,
        }[item]
        out.append(one() if kind is None else tuple(one() for _ in range(size if kind == "array" else n)))
    return out


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_a_table_of_another_shape_encodes_and_decodes_on_both_paths(shape, monkeypatch):
    import collections

    fields = [*SHAPES[shape], message_layouts.MAC_FIELD]
    layout = message_layouts.Layout(f"test_msgs/msg/{shape.replace(' ', '_')}", fields)
    cls = collections.namedtuple("T", layout.names)
    codec = wire._Codec(layout, cls)
    rng = np.random.default_rng(7)
    for n in range(9):  # strings of every length mod 8: the fields after one fall at every alignment
        t = cls(*_shape_values(SHAPES[shape], rng, n), MAC)
        data = codec.encode(t)
        assert codec.signed_bytes(t) == layout.signed_kind + data[4:-16] and data[-16:] == MAC
        for d in (data, data + bytes(-len(data) % 4)):
            assert _same(codec.general(d), t) and _same(codec.decode(d), t)
        with pytest.raises(wire.DecodeError):
            codec.decode(data[:-5])
        for i, (name, type_) in enumerate(SHAPES[shape]):
            if type_ == "bool":  # a bool's byte other than 0 or 1 is refused, on the fast path too
                at = next(k for k in range(len(data)) if codec.encode(t._replace(**{name: not t[i]}))[k] != data[k])
                bad = bytearray(data)
                bad[at] = 2
                with pytest.raises(wire.DecodeError):
                    codec.decode(bytes(bad))
