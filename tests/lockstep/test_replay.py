"""A signed request is taken once: a replayed or held-back request is refused (lss_core.auth.ReplayGuard).

The guard is ROS-free; the second half drives the helper every server calls
(lss_ros.message_auth.request_refusal) with real lss_msgs requests.
"""

import pytest

from lss_core.auth import ReplayGuard, RunKey, Signer

S = 1_000_000_000  # ns per s
NOW = 1_800_000_000 * S


def test_a_fresh_request_is_taken_and_the_same_nonce_never_again():
    guard = ReplayGuard(window_s=60)
    assert guard.check(7, NOW, NOW) is None
    assert "replayed" in guard.check(7, NOW, NOW + 1)
    assert "replayed" in guard.check(7, NOW + 5 * S, NOW + 10 * S)  # another issue time does not help
    assert guard.check(8, NOW, NOW) is None


@pytest.mark.parametrize("issued", [NOW - 61 * S, NOW + 61 * S])
def test_a_request_issued_outside_the_window_is_refused(issued):
    why = ReplayGuard(window_s=60).check(9, issued, NOW)
    assert why is not None and "+-60 s" in why and ("-61.0 s" in why or "+61.0 s" in why)


def test_a_request_just_inside_the_window_is_taken():
    assert ReplayGuard(window_s=60).check(9, NOW - 59 * S, NOW) is None


def test_a_nonce_of_zero_is_refused():
    assert "no nonce" in ReplayGuard().check(0, NOW, NOW)


def test_nonces_are_forgotten_only_once_the_window_refuses_their_requests():
    guard = ReplayGuard(window_s=60)
    assert guard.check(5, NOW, NOW) is None
    assert guard.check(6, NOW + 61 * S, NOW + 61 * S) is None  # forgets 5: its request is now out of the window
    assert 5 not in guard._seen and 6 in guard._seen
    assert "issued" in guard.check(5, NOW, NOW + 61 * S)


def test_a_full_guard_refuses_rather_than_forget_a_nonce_inside_the_window():
    guard = ReplayGuard(window_s=60, max_nonces=3)
    for nonce in (1, 2, 3):
        assert guard.check(nonce, NOW, NOW) is None
    assert "more than 3 requests" in guard.check(4, NOW, NOW)
    assert "replayed" in guard.check(1, NOW, NOW)  # still remembered
    assert guard.check(4, NOW + 61 * S, NOW + 61 * S) is None  # once the first three left the window


# -- the servers' helper, with real requests ----------------------------------------------------------
def _requests():
    from lss_msgs.srv import AppendSubstructure, LoadController, ManagerControl, SwitchControlLaw, UnloadController

    return [
        AppendSubstructure.Request(type_name="truss_bay13"),
        LoadController.Request(node_name="controller_3", node_namespace="/lss"),
        UnloadController.Request(unique_id=4),
        ManagerControl.Request(command="pause"),
        SwitchControlLaw.Request(substructure=3, law="pd_local"),
    ]


@pytest.mark.parametrize("index", range(5))
def test_every_request_kind_is_taken_once_and_a_replay_is_refused(index):
    from lss_ros import message_auth

    signer, guard = Signer(RunKey.generate()), ReplayGuard()
    req = message_auth.sign(signer, _requests()[index])
    assert req.nonce != 0 and req.issued_ns > 0
    assert message_auth.request_refusal(signer, req, guard) is None
    assert "replayed" in message_auth.request_refusal(signer, req, guard)
    again = message_auth.sign(signer, req)  # asking again means signing again: a new nonce
    assert again.nonce != 0 and message_auth.request_refusal(signer, again, guard) is None


@pytest.mark.parametrize("field, value", [("nonce", 12345), ("issued_ns", 1)])
def test_the_nonce_and_the_issue_time_are_under_the_mac(field, value):
    from lss_msgs.srv import ManagerControl

    from lss_ros import message_auth

    signer, guard = Signer(RunKey.generate()), ReplayGuard()
    req = message_auth.sign(signer, ManagerControl.Request(command="stop"))
    setattr(req, field, value)  # a replayer making the request look new
    assert "not signed" in message_auth.request_refusal(signer, req, guard)


def test_a_request_signed_with_another_key_is_refused_and_an_unauthenticated_run_refuses_nothing():
    from lss_msgs.srv import ManagerControl

    from lss_ros import message_auth

    req = message_auth.sign(Signer(RunKey.generate()), ManagerControl.Request(command="stop"))
    assert "not signed" in message_auth.request_refusal(Signer(RunKey.generate()), req, ReplayGuard())
    assert message_auth.request_refusal(Signer(None), req, ReplayGuard()) is None
