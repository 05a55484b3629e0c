"""The lockstep wire format (lss_ros.wire) agrees with rclpy's serialization, and its MACs with canonical().

rclpy's serialize_message/deserialize_message are the reference: every
encoder's bytes must deserialize to the same fields, and every decoder must
read what rclpy serializes (with any frame_id a foreign publisher may set).
"""

import math
import struct

import numpy as np
import pytest

from lss_core.auth import RunKey, Signer, canonical
from lss_ros import message_auth, wire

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


# -- MACs of the wire tuples --------------------------------------------------------------------------------
def _plant_step_fields(f):
    """What a plant step's MAC covers: the values, then the law names NUL-separated (a CDR string holds
    no NUL) and the law indices as little-endian uint16, each length-prefixed as canonical() does bytes."""
    laws = "\0".join(f.laws).encode("utf-8")
    index = b"".join(i.to_bytes(2, "little") for i in f.law_index)
    return (f.step, f.stage, list(f.y), list(f.ydot), list(f.tip_z), list(f.u_applied), laws, index)


CASES = [
    (MEASUREMENT, "measurement", lambda f: (f.stage, f.substructure, f.step, f.y, f.ydot, f.tip_z, f.tip_zdot)),
    (MEASUREMENT._replace(y=math.nan, tip_zdot=-math.inf), "measurement",
     lambda f: (f.stage, f.substructure, f.step, f.y, f.ydot, f.tip_z, f.tip_zdot)),
    (COMMAND, "command", lambda f: (f.substructure, f.step, f.u, f.law)),
    (COMMAND._replace(law="λ-law", u=-math.nan), "command", lambda f: (f.substructure, f.step, f.u, f.law)),
    (wire.Ack(0, 41, True, MAC), "step_ack", lambda f: (f.step, f.finish)),
    (wire.Ack(0, 41, False, MAC), "step_ack", lambda f: (f.step, f.finish)),
    (wire.PlantStep(0, 9, 3, (0.1, 0.2, 0.3), (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (0.0, -1.0, math.nan),
                    ("λ-law", "timeout:zero"), (1, 0, 0), MAC), "plant_step", _plant_step_fields),
    (wire.PlantStep(0, 0, 0, (), (), (), (), (), (), MAC), "plant_step", _plant_step_fields),
    # The plant's own arrays (numpy), a NaN with a payload, infinities.
    (wire.PlantStep(0, 9, 3, np.array([0.1, -0.0, 1e300]), (1.0, 2.5, np.float64(3.0)),
                    (struct.unpack("<d", bytes.fromhex("010000000000f87f"))[0], math.inf, -math.inf),
                    np.zeros(3), ("pd_consensus",), (0, 0, 0), MAC), "plant_step", _plant_step_fields),
]  # fmt: skip


@pytest.mark.parametrize("fields, kind, of", CASES)
def test_the_fast_encodings_equal_canonical(fields, kind, of):
    assert message_auth._CANONICAL[type(fields)](fields) == canonical(kind, of(fields))


@pytest.mark.parametrize("fields, kind, of", CASES)
def test_a_signed_wire_message_checks_and_a_changed_one_does_not(fields, kind, of):
    signer, other = Signer(RunKey.generate()), Signer(RunKey.generate())
    good = message_auth.signed(signer, fields)
    assert message_auth.wire_authentic(signer, good) and not message_auth.wire_authentic(other, good)
    assert good.mac == signer.mac(kind, *of(fields))  # the same MAC as the message-object path
    changed = good._replace(step=good.step + 1)
    assert not message_auth.wire_authentic(signer, changed)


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
