"""Per-run authentication: a peer without the run's key cannot make a message the run accepts."""

import stat

import pytest

from lss_core.auth import MAC_BYTES, NO_MAC, RunKey, Signer
from lss_core.lockstep.controller_sync import StepSynchroniser
from lss_core.lockstep.plant_gate import LockstepGate, Verdict


def test_a_mac_checks_with_its_key_and_fails_with_another_or_any_changed_byte():
    key, other = RunKey.generate(), RunKey.generate()
    data = b"lss_msgs/msg/ControlCommand\0" + bytes(range(40))
    mac = key.mac_of(data)
    assert len(mac) == MAC_BYTES and key.verify_of(mac, data) and key.verify_of(list(mac), data)
    assert not other.verify_of(mac, data)
    for i in range(len(data)):
        changed = bytearray(data)
        changed[i] ^= 1
        assert not key.verify_of(mac, bytes(changed)), i
    assert not key.verify_of(mac, data[:-1]) and not key.verify_of(mac, data + b"\0")
    assert not key.verify_of(NO_MAC, data)
    assert not key.verify_of(mac[:-1], data)
    assert not key.verify_of(None, data)


def test_the_key_file_is_private_and_round_trips(tmp_path):
    key = RunKey.generate()
    path = key.write(tmp_path / "run.key")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    again = RunKey.from_file(path)
    assert again.verify_of(key.mac_of(b"x"), b"x")
    (tmp_path / "bad.key").write_text("not hex\n")
    with pytest.raises(ValueError, match=r"bad\.key"):
        RunKey.from_file(tmp_path / "bad.key")
    assert RunKey.from_environment({}) is None


def test_an_unauthenticated_signer_signs_zeros_and_accepts_everything():
    s = Signer(None)
    assert not s.enabled and s.mac_of(b"command") == NO_MAC and s.verify_of(b"anything", b"command")
    key = RunKey.generate()
    assert Signer(key).enabled and Signer(key).mac_of(b"command") == key.mac_of(b"command")


def test_the_gate_never_integrates_an_unauthenticated_command_and_counts_it():
    g = LockstepGate()
    g.add_substructure()
    g.open_step(0, now=0.0)
    assert g.offer_command(1, 1, 0, 1e300, authentic=False) == (Verdict.REJECTED_UNAUTHENTICATED, False)
    assert not g.offer_ack(0, finish=True, authentic=False)
    assert g.counters["rejected_unauthenticated"] == 2 and not g.have.any() and not g.finish_requested
    assert g.offer_command(1, 1, 0, 2.0)[0] is Verdict.ACCEPTED  # the real controller's command still counts


@pytest.mark.parametrize(
    ("stage", "subs", "why"),
    [
        (3, {1: [2], 2: [1, 3]}, "must list substructures 1..3"),
        (3, {1: [2], 2: [1, 3], 3: [1]}, "does not list it back"),
        (2, {1: [2], 2: [1]}, "older"),
    ],
)
def test_an_inconsistent_assembly_state_is_refused(stage, subs, why):
    s = StepSynchroniser(2)
    s.on_state(3, {1: [2], 2: [1, 3], 3: [2]})
    assert why in s.state_problem(stage, subs)
    assert s.on_state(stage, subs) == ([], [])
    assert s.stage == 3 and s.neighbours == [1, 3]


def test_the_mac_is_hmac_sha256_of_the_bytes():
    """The precomputed HMAC states give what the standard library's HMAC gives (RFC 2104)."""
    import hashlib
    import hmac

    key = RunKey.generate()
    raw = bytes.fromhex(key._key.hex())
    for data in [b"", b"lss_msgs/msg/StepAck\0" + bytes(29), bytes(range(256)) * 130]:
        expected = hmac.new(raw, data, hashlib.sha256).digest()[:MAC_BYTES]
        assert key.mac_of(data) == expected
