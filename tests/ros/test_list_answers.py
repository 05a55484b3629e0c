"""A host's list_controllers answer is the live host's word for the run that asks (lss_ros.message_auth.list_answer).

The answer is signed for the run the request names and bound to the request's nonce, and names the
host's incarnation: the manager of ``--deploy external`` takes an announcement only once such an
answer names its incarnation (a replayed announcement of an earlier run names another, or a host that
no longer answers), and ``lss controller list`` prints only such answers. A run whose signed, fresh
request named the host's incarnation is one that asked (``run_asked``): a host of no run yet takes
a finished state of such a run only.
"""

from __future__ import annotations

import copy

import pytest

from lss_core.auth import RunKey, Signer, new_run_id

message_auth = pytest.importorskip("lss_ros.message_auth")
srv = pytest.importorskip("lss_msgs.srv")

SERVICE = "/lss/controller_host_b/list_controllers"
ROWS = [("/lss/controller_2", 7, 2), ("/lss/controller_3", 8, 3)]


def _ask(signer, incarnation=0):
    return message_auth.sign(signer, srv.ListControllers.Request(incarnation=incarnation), SERVICE)


def _answer(host, request, incarnation=55):
    return message_auth.list_answer(host, request, srv.ListControllers.Response(), SERVICE, incarnation, ROWS)


def test_the_run_takes_the_hosts_answer_to_its_own_request_only():
    key = RunKey.generate()
    run, other = Signer(key, new_run_id()), Signer(key, new_run_id())
    host = Signer(key)  # an external host no run loaded yet
    request = _ask(run, incarnation=55)
    assert request.run_id == run.run_id and request.nonce != 0
    res = _answer(host, request)
    assert res.success and res.error_message == "" and res.incarnation == 55
    assert list(res.substructures) == [2, 3] and list(res.full_node_names) == ["/lss/controller_2", "/lss/controller_3"]
    assert message_auth.answer_refusal(run, res, request, SERVICE) is None
    # Not another run's answer, nor an answer to another request, nor at another service.
    assert message_auth.answer_refusal(other, res, request, SERVICE) is not None
    assert message_auth.answer_refusal(run, res, _ask(run, 55), SERVICE) is not None
    assert message_auth.answer_refusal(run, res, request, "/lss/controller_host_c/list_controllers") is not None
    forged = copy.deepcopy(res)
    forged.substructures = [9]
    assert message_auth.answer_refusal(run, forged, request, SERVICE) is not None


def test_an_announcement_replayed_with_an_earlier_incarnation_is_answered_with_the_live_one_and_refused():
    key = RunKey.generate()
    run, host = Signer(key, new_run_id()), Signer(key)
    res = _answer(host, _ask(run, incarnation=41), incarnation=55)
    assert not res.success and "incarnation 41" in res.error_message and res.incarnation == 55
    assert list(res.substructures) == []
    assert not message_auth.run_asked(host, run.run_id)  # it did not ask this host process


def test_a_replayed_unsigned_or_other_runs_request_is_refused_and_asks_nothing():
    key = RunKey.generate()
    run, host = Signer(key, new_run_id()), Signer(key)
    request = _ask(run, incarnation=55)
    assert _answer(host, request).success and message_auth.run_asked(host, run.run_id)
    again = _answer(host, copy.deepcopy(request))
    assert not again.success and "replayed" in again.error_message
    unsigned = srv.ListControllers.Request(run_id=run.run_id, incarnation=55, nonce=3, issued_ns=1)
    refused = _answer(host, unsigned)
    assert not refused.success and "not signed" in refused.error_message
    assert message_auth.answer_refusal(run, refused, unsigned, SERVICE) is not None  # the host's key, not the run's
    stranger = Signer(RunKey.generate(), new_run_id())
    assert "not signed" in _answer(host, _ask(stranger, 55)).error_message
    assert not message_auth.run_asked(host, stranger.run_id)
    # A host that serves a run refuses another run's request, in words that run can check.
    served = Signer(key, new_run_id())
    later = Signer(key, new_run_id())
    req = _ask(later, 55)
    res = _answer(served, req)
    assert not res.success and f"serves run {served.run_id}" in res.error_message
    assert message_auth.answer_refusal(later, res, req, SERVICE) is None


def test_only_a_request_that_names_the_hosts_incarnation_makes_its_run_one_that_asked():
    key = RunKey.generate()
    run, tool_run, host = Signer(key, new_run_id()), Signer(key, new_run_id()), Signer(key)
    assert _answer(host, _ask(tool_run)).success  # lss controller list: it read no announcement
    assert not message_auth.run_asked(host, tool_run.run_id)
    assert _answer(host, _ask(run, 55)).success
    assert message_auth.run_asked(host, run.run_id)
    assert not message_auth.run_asked(Signer(key), run.run_id)  # another host process: its own record


def test_an_unauthenticated_host_answers_every_request_unsigned():
    host = Signer(None)
    res = _answer(host, srv.ListControllers.Request())
    assert res.success and bytes(res.mac) == bytes(16)
