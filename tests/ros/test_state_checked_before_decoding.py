"""An assembly state's MAC is checked on the bytes it came in, before it is decoded (issue 21, leftover 4).

Decoding a state into an rclpy object and encoding it again to check its MAC took about 110 µs, so a flood
of forged states (8,800 a second from two local processes) cost every reader process a core. The manager
now publishes each state as the bytes its MAC covers (``state_bytes.state_encoded``), which a reader
checks in a few µs (``state_authentic_fast``); any other serialization is checked in full on its bytes
(``state_authentic_bytes``, the same verdict as ``authentic`` of the decoded message), at most
``FULL_CHECKS_PER_S`` times a second per reader.
"""

from __future__ import annotations

import copy
import random

import pytest

from lss_core.auth import RunKey, Signer, new_run_id

message_auth = pytest.importorskip("lss_ros.message_auth")
msgs = pytest.importorskip("lss_msgs.msg")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from lss_ros import authentic_reader, ros_graph, state_bytes, wire  # noqa: E402


def _state(rng: random.Random, n: int | None = None, finished: bool | None = None):
    n = rng.randint(0, 9) if n is None else n
    msg = msgs.AssemblyState(
        stage=n,
        plan="pé" * rng.randint(0, 5),
        stage_started_at=rng.random(),
        finished=rng.random() < 0.5 if finished is None else finished,
        plan_hash="a" * rng.choice([0, 7, 64]),
    )
    msg.header.stamp.sec, msg.header.stamp.nanosec = rng.randint(0, 1000), rng.randint(0, 10**9 - 1)
    for i in range(1, n + 1):
        msg.substructures.append(
            msgs.SubstructureInfo(
                index=i,
                type_name="t" * rng.randint(0, 14),
                neighbours=[j for j in (i - 1, i + 1) if 1 <= j <= n][: rng.randint(0, 2)],
                x_offset=rng.random(),
                attached_at=rng.random(),
            )
        )
    return msg


def test_what_the_mac_covers_is_read_from_the_bytes_as_from_the_decoded_message():
    rng = random.Random(7)
    run = Signer(RunKey.generate(), new_run_id())
    for _ in range(500):
        signed = message_auth.sign(run, _state(rng))
        data = serialize_message(signed)  # rclpy's serializer: its padding bytes are what its buffer held
        got = state_bytes.state_signed_bytes(data)
        assert got is not None
        assert got[0] == wire.signed_bytes_of(signed) and got[1] == bytes(signed.mac)
        assert got[2] == signed.finished and got[3] == signed.header.frame_id
        assert state_bytes.state_authentic_bytes(run, data)
    assert state_bytes.state_signed_bytes(b"\x00\x01\x00\x00" + bytes(8)) is None
    assert state_bytes.state_signed_bytes(data[:-20]) is None


def test_the_managers_bytes_are_taken_by_the_fast_check_and_nothing_else_is():
    rng = random.Random(8)
    key = RunKey.generate()
    run, later = Signer(key, new_run_id()), Signer(key, new_run_id())
    for _ in range(200):
        signed = message_auth.sign(run, _state(rng))
        data = state_bytes.state_encoded(signed)
        assert deserialize_message(data, msgs.AssemblyState) == signed
        assert state_bytes.state_authentic_fast(run, data)
        assert state_bytes.state_authentic_fast(run, data + b"\x00\x00\x00")  # Fast DDS's padding
        assert not state_bytes.state_authentic_fast(run, data + b"\x00\x01")
        assert not state_bytes.state_authentic_fast(later, data)  # another run with the same key
        assert not state_bytes.state_authentic_fast(run, data, "/lss/assembly_state_x")
        assert not state_bytes.state_authentic_bytes(later, data)
    # A changed field: refused by both checks.
    changed_fields = 0
    for at in range(4, len(data) - 16):
        tampered = bytearray(data)
        tampered[at] ^= 0x04
        tampered = bytes(tampered)
        try:
            decoded = deserialize_message(tampered, msgs.AssemblyState)
        except Exception:
            continue
        if decoded.header.frame_id == signed.header.frame_id and decoded != signed:
            changed_fields += 1
            assert not state_bytes.state_authentic_fast(run, tampered), at
            assert not state_bytes.state_authentic_bytes(run, tampered), at
    assert changed_fields >= 20


def test_a_host_of_no_run_takes_only_a_finished_state_of_the_run_it_names():
    key = RunKey.generate()
    run, host = Signer(key, new_run_id()), Signer(key)
    check = authentic_reader.message_check(host, msgs.AssemblyState)
    final = message_auth.sign(run, _state(random.Random(9), n=5, finished=True))
    data = state_bytes.state_encoded(final)
    assert state_bytes.state_authentic_fast(host, data) == "if finished"  # the key is the run's it names
    assert state_bytes.state_authentic_bytes(host, data) == message_auth.authentic(host, final) is True
    assert check(data) == final and check(serialize_message(final)) == final
    running = message_auth.sign(run, _state(random.Random(10), n=5, finished=False))
    assert check(state_bytes.state_encoded(running)) is None
    assert check(serialize_message(running)) is None
    assert not state_bytes.state_authentic_bytes(host, serialize_message(running))
    # Signed for no run (a graph started by hand with the key alone): the host's own key takes it.
    unbound = message_auth.sign(host, _state(random.Random(12), n=2, finished=False))
    assert state_bytes.state_authentic_fast(host, state_bytes.state_encoded(unbound)) is True


def test_a_flood_of_forged_states_costs_a_reader_the_fast_check_and_the_real_one_still_passes(monkeypatch):
    run = Signer(RunKey.generate(), new_run_id())
    real = message_auth.sign(run, _state(random.Random(11), n=3, finished=False))
    forged = copy.deepcopy(real)
    forged.stage = 4
    full_calls = []
    original = state_bytes.state_authentic_bytes

    def counted(*args):
        full_calls.append(1)
        return original(*args)

    monkeypatch.setattr(state_bytes, "state_authentic_bytes", counted)
    clock = [0.0]
    monkeypatch.setattr(authentic_reader.time, "monotonic", lambda: clock[0])
    check = authentic_reader.message_check(run, msgs.AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, 100.0)
    bad = serialize_message(forged)
    assert [check(bad) for _ in range(1000)] == [None] * 1000
    assert len(full_calls) == 100  # the burst; the other 900 refused by the fast check alone
    assert check(state_bytes.state_encoded(real)) == real  # the manager's state, in the middle of the flood
    assert check(serialize_message(real)) is None  # another serialization: no full check left this second
    clock[0] += 1.0
    assert check(serialize_message(real)) == real  # ... and one a second later
