"""The raw decoder of ControlCommand agrees with rclpy's serialization, and refuses what is not one."""

import math

import numpy as np
import pytest

from lss_ros.cdr import DecodeError, decode_control_command


def _serialized(**fields):
    from lss_msgs.msg import ControlCommand
    from rclpy.serialization import serialize_message

    msg = ControlCommand()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 12, 345, fields.pop("frame_id", "")
    for k, v in fields.items():
        setattr(msg, k, v)
    return serialize_message(msg)


@pytest.mark.parametrize("frame_id", ["", "a", "abcde"])
@pytest.mark.parametrize("law", ["pd_consensus", "off", "x" * 7])
def test_decoding_equals_the_message_fields(frame_id, law):
    mac = np.arange(16, dtype=np.uint8)
    data = _serialized(frame_id=frame_id, substructure=3, step=2**40 + 7, u=-1.25e-3, law=law, mac=mac)
    c = decode_control_command(data)
    assert (c.substructure, c.step, c.u, c.law, c.mac) == (3, 2**40 + 7, -1.25e-3, law, mac.tobytes())


def test_non_finite_values_decode_as_they_are():
    assert math.isnan(decode_control_command(_serialized(u=math.nan)).u)


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"\x01\x00\x00\x00" + bytes(64)])
def test_what_is_not_a_command_is_a_decode_error(data):
    with pytest.raises(DecodeError):
        decode_control_command(data)


def test_a_cut_command_is_a_decode_error():
    data = _serialized(substructure=1, step=1, u=1.0, law="pd_consensus")
    with pytest.raises(DecodeError):
        decode_control_command(data[:-5])
