"""A controller host's announcement is checked on its bytes before it is decoded (issue 21 item 4).

A flood of forged announcements (two forgers paced at 6,000 msg/s) kept the manager of
``--deploy external`` from finding the real host within ``host_wait`` in 3 of 8 tries: each forged
announcement was decoded (42 µs) before its MAC was checked, the manager's reader fell behind, and the
real host's latched announcement waited behind the flood. A host now publishes its announcement as
the bytes its MAC covers and the MAC (``message_auth.announcement_encoded``); the manager's check
takes those bytes without decoding anything else, refuses forged ones on their bytes, and checks
an announcement serialized otherwise in full at most a budget of times a second.
"""

import os

import pytest
from lss_msgs.msg import ControllerHostAnnouncement
from rclpy.serialization import deserialize_message, serialize_message

from lss_core.auth import RunKey, Signer, new_run_id
from lss_ros import message_auth
from lss_ros.authentic_reader import message_check

KEY = RunKey.generate()
HOST = Signer(KEY)  # a host that no run has loaded yet signs with the key file's key, bound to no run
MANAGER = Signer(KEY, new_run_id())


def _announcement(node: str, served: list[int]) -> ControllerHostAnnouncement:
    msg = ControllerHostAnnouncement(node=node, substructures="1-5", served=served, incarnation=2**40 + 7)
    return message_auth.sign(HOST, msg)


@pytest.mark.parametrize("node", ["/lss/h", "/lss/controller_host_good", "/lss/x" * 7])
@pytest.mark.parametrize("served", [[], [1], [1, 2, 3], list(range(1, 8))])
@pytest.mark.parametrize("padding", [0, 1, 2, 3])
def test_the_hosts_bytes_decode_to_its_announcement_and_are_taken_as_they_came(node, served, padding):
    msg = _announcement(node, served)
    data = message_auth.announcement_encoded(msg) + bytes(padding)
    assert deserialize_message(data, ControllerHostAnnouncement) == msg
    assert message_auth.announcement_bytes_authentic(MANAGER, data)
    assert message_check(MANAGER, ControllerHostAnnouncement, full_checks_per_s=0.0)(data) == msg


def test_an_announcement_under_another_key_or_changed_is_refused():
    data = message_auth.announcement_encoded(_announcement("/lss/h", [1, 2]))
    assert not message_auth.announcement_bytes_authentic(Signer(RunKey.generate(), new_run_id()), data)
    assert not message_auth.announcement_bytes_authentic(MANAGER, data, "/lss/other_topic")
    changed = bytearray(data)
    changed[-17] ^= 1  # the last byte before the MAC: the incarnation
    assert not message_auth.announcement_bytes_authentic(MANAGER, bytes(changed))


def test_forged_announcements_are_refused_without_being_decoded(monkeypatch):
    import rclpy.serialization

    decoded = []
    real_deserialize = rclpy.serialization.deserialize_message

    def counting(data, msg_type):
        decoded.append(data)
        return real_deserialize(data, msg_type)

    monkeypatch.setattr(rclpy.serialization, "deserialize_message", counting)
    check = message_check(MANAGER, ControllerHostAnnouncement, full_checks_per_s=0.0)
    forged = ControllerHostAnnouncement(node="/lss/rogue_host", substructures="1-5", served=[1, 2, 3, 4, 5])
    forged.mac = list(os.urandom(16))
    assert [check(serialize_message(forged)) for _ in range(20)] == [None] * 20
    assert decoded == []


def test_an_announcement_serialized_otherwise_is_checked_in_full_within_the_budget():
    """rclpy's serializer leaves what its buffer held in the alignment padding: such bytes are not the ones
    the MAC covers, and are checked on the decoded message, at most the budget's times a second."""
    msg = _announcement("/lss/h", [1])
    data = bytearray(message_auth.announcement_encoded(msg))
    # node: length (4) + "/lss/h" and its NUL (7) from the payload's start (byte 4), then 1 byte of padding
    assert data[15] == 0
    data[15] = 0x55
    data = bytes(data)
    assert deserialize_message(data, ControllerHostAnnouncement) == msg
    assert not message_auth.announcement_bytes_authentic(MANAGER, data)
    check = message_check(MANAGER, ControllerHostAnnouncement, full_checks_per_s=2.0)
    assert [check(data) == msg for _ in range(4)] == [True, True, False, False]
