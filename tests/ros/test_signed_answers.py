"""Issue 21 item 8: a client takes only the run's answer to its own request (lss_ros.message_auth.call_async).

A rogue server on the service's name, without the run's key, answers first (the real server takes
0.3 s); rclpy completes a call with the first answer it gets, so a plain call takes the rogue's
``ok = false``. Through ``message_auth.call_async`` the rogue's answer is dropped and the real one
completes the call; ``lss control``'s call (lss_cli.service_call.signed_call) with only a rogue
answering prints nothing of the rogue's answer.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")
srv = pytest.importorskip("lss_msgs.srv")

from lss_core.auth import RunKey, Signer, new_run_id  # noqa: E402
from lss_ros import message_auth, ros_graph  # noqa: E402

SERVICE = ros_graph.PLANT_CONTROL_SERVICE


@pytest.fixture()
def graph():
    """A private context with a spinning thread per server node; yields (context, make_server, client_node)."""
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get("ROS_DOMAIN_ID", 150 + os.getpid() % 50)))
    stop = threading.Event()
    threads, nodes = [], []

    def make_server(name, handler):
        node = rclpy.create_node(name, context=ctx)
        node.create_service(srv.ManagerControl, SERVICE, handler)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)

        def spin():
            while not stop.is_set():
                ex.spin_once(timeout_sec=0.05)

        t = threading.Thread(target=spin, daemon=True)
        t.start()
        threads.append(t)
        nodes.append(node)
        return node

    client_node = rclpy.create_node("lss_test_client", context=ctx)
    nodes.append(client_node)
    try:
        yield ctx, make_server, client_node
    finally:
        stop.set()
        for t in threads:
            t.join(2)
        for n in nodes:
            n.destroy_node()
        ctx.try_shutdown()


def _rogue(request, response):
    response.ok, response.message = False, "refused: a rogue says no"
    return response


def _real(run):
    def handler(request, response):
        time.sleep(0.3)  # the rogue answers first
        refused = message_auth.request_refusal(run, request, service=SERVICE)
        response.ok, response.message = refused is None, refused or "paused at step 7"
        return response

    return message_auth.answering(run, handler, SERVICE)


def _call(ctx, node, call, timeout=10.0):
    from rclpy.executors import SingleThreadedExecutor

    client = node.create_client(srv.ManagerControl, SERVICE)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    # Both servers on the graph and the client matched: the rogue's answer must be there to be dropped.
    while time.monotonic() < deadline and (node.count_services(SERVICE) < 2 or not client.service_is_ready()):
        ex.spin_once(timeout_sec=0.05)
    time.sleep(0.5)  # the client's reader matched both servers' writers, not just the first one found
    ex.spin_once(timeout_sec=0.05)
    future = call(client)
    ex.spin_until_future_complete(future, timeout_sec=max(0.1, deadline - time.monotonic()))
    ex.remove_node(node)
    return future


def test_a_plain_call_takes_the_rogues_answer(graph):
    """What the test guards against: rclpy's call is completed by whichever server answers first."""
    ctx, make_server, node = graph
    run = Signer(RunKey.generate(), new_run_id())
    make_server("rogue_server", _rogue)
    make_server("real_server", _real(run))
    req = message_auth.sign(run, srv.ManagerControl.Request(command="pause"), SERVICE)
    future = _call(ctx, node, lambda client: client.call_async(req))
    assert future.done() and future.result().ok is False and "rogue" in future.result().message


def test_the_real_answer_completes_the_call_and_the_rogues_is_dropped(graph):
    ctx, make_server, node = graph
    run = Signer(RunKey.generate(), new_run_id())
    make_server("rogue_server", _rogue)
    make_server("real_server", _real(run))
    req = message_auth.sign(run, srv.ManagerControl.Request(command="pause"), SERVICE)
    dropped = []
    future = _call(
        ctx,
        node,
        lambda client: message_auth.call_async(run, client, req, SERVICE, on_forged=lambda: dropped.append(1)),
    )
    assert future.done(), "no answer"
    res = future.result()
    assert res.ok is True and res.message == "paused at step 7"
    assert future.forged == 1 and dropped == [1]  # the caller's counter (the manager's refused_by_manager)


def test_lss_controls_call_prints_nothing_of_a_rogues_answer(graph, capsys, tmp_path):
    from lss_cli.common import RunKeySource
    from lss_cli.service_call import signed_call

    ctx, make_server, node = graph
    key, run_id = RunKey.generate(), new_run_id()
    make_server("rogue_server", _rogue)
    found = RunKeySource(key, tmp_path / "run.key", "--key", run_id, "test")
    ready, res = signed_call(
        ctx, node, srv.ManagerControl, SERVICE, srv.ManagerControl.Request(command="pause"), found, 3.0
    )
    assert ready and res is None
    err = capsys.readouterr().err
    assert "dropped 1 answer" in err and "not signed with the run's key" in err and "a rogue says no" not in err


def test_a_request_sent_before_the_real_server_matched_is_asked_again_until_it_answers(graph):
    """The manager's append went to a rogue server only (the plant's not matched yet, yet service_is_ready()
    was true with the rogue's): the rogue's answer is dropped and the request asked again, once the real
    server is there, until its answer comes (sim_node.resent_request)."""
    from rclpy.executors import SingleThreadedExecutor

    from sim_node.resent_request import ResentRequest

    ctx, make_server, node = graph
    run = Signer(RunKey.generate(), new_run_id())
    node.signer = run
    make_server("rogue_server", _rogue)
    client = node.create_client(srv.ManagerControl, SERVICE)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not client.service_is_ready():
        ex.spin_once(timeout_sec=0.05)
    assert client.service_is_ready()  # the rogue's server alone
    answers = []

    def pause():
        return message_auth.sign(run, srv.ManagerControl.Request(command="pause"), SERVICE)

    ask = ResentRequest(node, client, pause, answers.append, "the pause", first_wait=0.2, longest_wait=0.4)
    real = None
    while time.monotonic() < deadline and not answers:
        ex.spin_once(timeout_sec=0.05)
        if real is None and time.monotonic() > deadline - 9.0:
            real = make_server("real_server", _real(run))  # after the first ask: that one never reaches it
        ask.tick()
    assert [a.message for a in answers] == ["paused at step 7"]
    assert ask.asked >= 2 and ask.answered
    for _ in range(10):  # answers to the other asks come later and are not taken again
        ex.spin_once(timeout_sec=0.05)
    assert len(answers) == 1
    assert client._pending_requests == {}  # the other asks are forgotten, not kept waiting
    ex.remove_node(node)
