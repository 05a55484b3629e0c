"""Per-run authentication: a peer without the run's key cannot make a message the run accepts."""

import math
import stat

import pytest

from lss_core.auth import MAC_BYTES, NO_MAC, RunKey, Signer, canonical
from lss_core.lockstep.controller_sync import StepSynchroniser
from lss_core.lockstep.plant_gate import LockstepGate, Verdict


def test_a_mac_checks_with_its_key_and_fails_with_another_or_any_changed_field():
    key, other = RunKey.generate(), RunKey.generate()
    mac = key.mac("command", 3, 120, 5.0, "pd_consensus")
    assert len(mac) == MAC_BYTES and key.verify(mac, "command", 3, 120, 5.0, "pd_consensus")
    assert not other.verify(mac, "command", 3, 120, 5.0, "pd_consensus")
    for changed in [
        (4, 120, 5.0, "pd_consensus"),
        (3, 121, 5.0, "pd_consensus"),
        (3, 120, 5.000001, "pd_consensus"),
        (3, 120, 5.0, "off"),
    ]:
        assert not key.verify(mac, "command", *changed), changed
    assert not key.verify(mac, "measurement", 3, 120, 5.0, "pd_consensus")
    assert not key.verify(NO_MAC, "command", 3, 120, 5.0, "pd_consensus")
    assert not key.verify(mac[:-1], "command", 3, 120, 5.0, "pd_consensus")


def test_the_canonical_encoding_tells_types_and_boundaries_apart():
    assert canonical("k", [1]) != canonical("k", [1.0]) != canonical("k", [True])
    assert canonical("k", ["ab", "c"]) != canonical("k", ["a", "bc"])
    assert canonical("k", [[1, 2], [3]]) != canonical("k", [[1], [2, 3]])
    assert canonical("k", [math.nan]) == canonical("k", [float("nan")])


def test_the_key_file_is_private_and_round_trips(tmp_path):
    key = RunKey.generate()
    path = key.write(tmp_path / "run.key")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    again = RunKey.from_file(path)
    assert again.verify(key.mac("x", 1), "x", 1)
    (tmp_path / "bad.key").write_text("not hex\n")
    with pytest.raises(ValueError, match=r"bad\.key"):
        RunKey.from_file(tmp_path / "bad.key")
    assert RunKey.from_environment({}) is None


def test_an_unauthenticated_signer_signs_zeros_and_accepts_everything():
    s = Signer(None)
    assert s.mac("command", 1) == NO_MAC and s.verify(b"anything", "command", 1)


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


def test_the_mac_is_hmac_sha256_of_the_canonical_encoding():
    """The precomputed HMAC states give what the standard library's HMAC gives (RFC 2104)."""
    import hashlib
    import hmac

    key = RunKey.generate()
    raw = bytes.fromhex(key._key.hex())
    for fields in [(3, 120, 5.0, "pd_consensus"), (0, 0, -0.0, ""), (2**40, 7, 1e300, "x" * 200)]:
        expected = hmac.new(raw, canonical("command", fields), hashlib.sha256).digest()[:MAC_BYTES]
        assert key.mac("command", *fields) == expected
