"""A forged assembly state that does not name the reader's run is refused before any MAC (issue 21 item 2).

The run's manager writes its run id into each state's ``header.frame_id`` (``message_auth.sign``), and a
reader bound to a run checks a state with that run's key whatever the frame_id says. So a state naming no
run or another one is refused from its bytes (``state_bytes.state_of_another_run``, about 1 µs) before the
fast check's MACs (8.4 µs here) or a full check, whose budget (``FULL_CHECKS_PER_S`` a second) a flood of
forged states used to spend: a real state serialized otherwise than the manager writes it was then
refused for as long as the flood lasted.
"""

from __future__ import annotations

import os
import random

import pytest

from lss_core.auth import RunKey, Signer, new_run_id

message_auth = pytest.importorskip("lss_ros.message_auth")
msgs = pytest.importorskip("lss_msgs.msg")

from rclpy.serialization import serialize_message  # noqa: E402

from lss_ros import authentic_reader, ros_graph, state_bytes  # noqa: E402


def _state(n: int, plan: str = "c5forged"):
    msg = msgs.AssemblyState(stage=n, plan=plan, plan_hash="b" * 64)
    for i in range(1, n + 1):
        msg.substructures.append(
            msgs.SubstructureInfo(
                index=i, type_name="truss_bay13", neighbours=[j for j in (i - 1, i + 1) if 1 <= j <= n]
            )
        )
    return msg


def _forged_like_the_forger(rng: random.Random) -> bytes:
    """As ``tests/system/forger.py`` makes them: frame_id empty, a random MAC."""
    msg = _state(3, "c5short")
    msg.mac = list(rng.randbytes(16))
    return serialize_message(msg)


def _counting(monkeypatch) -> dict:
    calls = {"fast": 0, "full": 0}
    fast, full = state_bytes.state_authentic_fast, state_bytes.state_authentic_bytes

    def counted_fast(*args):
        calls["fast"] += 1
        return fast(*args)

    def counted_full(*args):
        calls["full"] += 1
        return full(*args)

    monkeypatch.setattr(state_bytes, "state_authentic_fast", counted_fast)
    monkeypatch.setattr(state_bytes, "state_authentic_bytes", counted_full)
    return calls


def test_a_flood_naming_no_run_or_another_costs_no_mac_and_leaves_the_full_checks_to_the_real_state(monkeypatch):
    key = RunKey.generate()
    run, other = Signer(key, new_run_id()), Signer(key, new_run_id())
    rng = random.Random(21)
    calls = _counting(monkeypatch)
    clock = [0.0]  # no second passes: the full checks' budget is not refilled during the flood
    monkeypatch.setattr(authentic_reader.time, "monotonic", lambda: clock[0])
    check = authentic_reader.message_check(run, msgs.AssemblyState, ros_graph.ASSEMBLY_STATE_TOPIC, 100.0)
    of_another_run = message_auth.sign(other, _state(4))  # signed with the same key file for another run
    flood = [_forged_like_the_forger(rng) for _ in range(500)]
    flood += [serialize_message(of_another_run), state_bytes.state_encoded(of_another_run)] * 250
    assert [check(data) for data in flood] == [None] * 1000
    assert calls == {"fast": 0, "full": 0}  # refused from the frame_id alone
    real = message_auth.sign(run, _state(3))
    by_rclpy = serialize_message(real)  # not as the manager writes it: the full check must take it
    assert not state_bytes.state_authentic_fast(run, by_rclpy)
    assert check(by_rclpy) == real  # in the middle of the flood: the budget was not spent on forged states
    assert check(state_bytes.state_encoded(real)) == real
    assert calls["full"] == 1


def test_only_a_reader_bound_to_a_run_refuses_a_state_by_its_frame_id():
    key = RunKey.generate()
    run_id = new_run_id()
    run, host_of_no_run, unauthenticated = Signer(key, run_id), Signer(key), Signer(None)
    real = message_auth.sign(run, _state(2))
    assert real.header.frame_id == run_id  # what the check relies on
    for data in (serialize_message(real), state_bytes.state_encoded(real)):
        assert not state_bytes.state_of_another_run(run, data)
        assert not state_bytes.state_of_another_run(host_of_no_run, data)  # it may take a finished one
    forged = _forged_like_the_forger(random.Random(22))
    assert state_bytes.state_of_another_run(run, forged)
    assert not state_bytes.state_of_another_run(host_of_no_run, forged)
    assert not state_bytes.state_of_another_run(unauthenticated, forged)
    assert not state_bytes.state_of_another_run(run, forged[:15])  # too short to say: the MAC check decides
    # A run id that is a prefix of the named one, or the other way round, is another run.
    longer = message_auth.sign(run, _state(2))
    longer.header.frame_id = run_id + "0"
    assert state_bytes.state_of_another_run(run, serialize_message(longer))
    shorter = message_auth.sign(run, _state(2))
    shorter.header.frame_id = run_id[:-1]
    assert state_bytes.state_of_another_run(run, serialize_message(shorter))


def test_the_runs_state_with_its_frame_id_changed_on_the_way_is_refused():
    """The MAC does not cover the frame_id; the run's manager always writes its run id there, so a state
    that names another one is refused even with the run's MAC (it was taken before: stricter, not looser)."""
    run = Signer(RunKey.generate(), new_run_id())
    real = message_auth.sign(run, _state(3))
    moved = message_auth.sign(run, _state(3))
    moved.header.frame_id = os.urandom(16).hex()
    assert message_auth.authentic(run, moved)  # the MAC alone would take it
    check = authentic_reader.message_check(run, msgs.AssemblyState)
    assert check(serialize_message(moved)) is None
    assert check(serialize_message(real)) == real
