"""A lockstep message is signed with one encoding and checked on the bytes it came in (message_auth, H7's request).

``signed_encoded`` must give exactly the bytes of ``encode(signed(...))``, and ``wire_authentic`` with the
received bytes must take what the run signed and refuse the same bytes with any field changed, a MAC of
another topic or run, whatever padding the transport added.
"""

from __future__ import annotations

import pytest

from lss_core.auth import RunKey, Signer, new_run_id

message_auth = pytest.importorskip("lss_ros.message_auth")
from lss_ros import ros_graph, wire  # noqa: E402

MESSAGES = [
    wire.Command(5, 3, 600, 0.62, "pd_consensus", bytes(16)),
    wire.Ack(6, 600, True, bytes(16)),
    wire.Measurement(7, 5, 2, 600, 1e-3, 2e-3, 3e-3, 0.0, bytes(16)),
    wire.PlantStep(8, 600, 2, (1e-3, 2e-3), (0.0, 0.0), (0.1, 0.2), (0.5, 0.6), ("pd",), (0, 0), bytes(16)),
]
IDS = ["command", "ack", "measurement", "plant step"]


@pytest.mark.parametrize("fields", MESSAGES, ids=IDS)
def test_signed_encoded_is_the_signed_message_encoded(fields):
    run = Signer(RunKey.generate(), new_run_id())
    codec = wire.CODECS[type(fields)]
    assert message_auth.signed_encoded(run, fields) == codec.encode(message_auth.signed(run, fields))
    assert message_auth.signed_encoded(Signer(None), fields) == codec.encode(fields._replace(mac=bytes(16)))


@pytest.mark.parametrize("fields", MESSAGES, ids=IDS)
def test_the_received_bytes_verify_only_as_the_run_signed_them(fields):
    key = RunKey.generate()
    run, later = Signer(key, new_run_id()), Signer(key, new_run_id())
    codec = wire.CODECS[type(fields)]
    data = message_auth.signed_encoded(run, fields)
    got = codec.decode(data)
    assert message_auth.wire_authentic(run, got, data=data)
    assert message_auth.wire_authentic(run, got, data=data + b"\0\0\0")  # the transport's padding
    assert not message_auth.wire_authentic(later, got, data=data)  # another run with the same key
    other = ros_graph.control_topic(4) if type(fields) is wire.Command else ros_graph.STEP_ACK_TOPIC + "_x"
    assert not message_auth.wire_authentic(run, got, channel=other, data=data)
    # A changed byte of the payload: fields that decode otherwise are refused by both paths (a changed byte
    # of CDR alignment padding decodes to the same fields, which the run did sign).
    changed_fields = 0
    for at in range(4, len(data) - 16):
        changed = bytearray(data)
        changed[at] ^= 0x01
        try:
            tampered = codec.decode(bytes(changed))
        except wire.DecodeError:
            continue
        if tampered != got:
            changed_fields += 1
            assert not message_auth.wire_authentic(run, tampered, data=bytes(changed)), at
    assert changed_fields >= 10
