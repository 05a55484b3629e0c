"""The manager sends an unanswered controller load again with back-off, never in a storm (issue 23 item 2).

At N = 300 in hosts:2 a fixed 0.5 s resend sent each load 58 times (16,549 requests, a log line each):
the hosts create their nodes one after the other and answer late, not never.
"""

from sim_node.controller_placement.hosts import LOAD_RETRY, LOAD_RETRY_MAX, ControllerHosts


def test_each_resend_of_a_load_waits_twice_as_long_up_to_the_cap():
    hosts = ControllerHosts.__new__(ControllerHosts)  # only the load book-keeping, no manager
    hosts.load_attempts = {}
    assert hosts.retry_after(7) == LOAD_RETRY  # not sent yet: the first wait
    waits = []
    for attempts in range(1, 9):
        hosts.load_attempts[7] = attempts
        waits.append(hosts.retry_after(7))
    assert waits[:5] == [LOAD_RETRY * 2**k for k in range(5)]
    assert max(waits) == LOAD_RETRY_MAX and waits[-1] == LOAD_RETRY_MAX
    # Resends of one load within 30 s of a host that does not answer: at most 7 (a fixed 0.5 s: 60).
    t, sends = 0.0, 0
    hosts.load_attempts[7] = 1
    while t + hosts.retry_after(7) <= 30.0:
        t += hosts.retry_after(7)
        hosts.load_attempts[7] += 1
        sends += 1
    assert sends <= 7


class _Client:
    def __init__(self):
        self.sent = []

    def service_is_ready(self):
        return True

    def call_async(self, request):
        from rclpy.task import Future

        self.sent.append(request)
        return Future()


class _Manager:
    def __init__(self):
        from lss_core.auth import Signer

        self.signer = Signer(None)  # unauthenticated: message_auth.call_async is the client's own

    def get_logger(self):
        import logging

        return logging.getLogger("test")

    def forged_answer(self):
        raise AssertionError("an unauthenticated manager drops no answer")


def test_at_most_loads_in_flight_go_to_one_host_and_each_answer_lets_the_next_go():
    from sim_node.controller_placement import hosts as module

    hosts = ControllerHosts.__new__(ControllerHosts)
    hosts.manager, client = _Manager(), _Client()
    hosts.load_clients = {1: client}
    hosts.host_of = dict.fromkeys(range(1, 121), 1)
    hosts.load_queue = list(range(1, 121))
    hosts.loads_in_flight, hosts.load_attempts, hosts.loaded = {}, {}, {}
    hosts.resent, hosts.resent_total, hosts.resent_logged_at = set(), 0, 0.0
    hosts.host_names = {1: "/lss/controller_host_1"}
    hosts._load_request = lambda i: i
    hosts._send_ready_loads()
    assert client.sent == list(range(1, module.LOADS_IN_FLIGHT + 1))
    hosts._send_ready_loads()  # nothing answered: nothing more goes out
    assert len(client.sent) == module.LOADS_IN_FLIGHT
    for i in range(1, 11):  # ten answers
        hosts.loads_in_flight.pop(i)
        hosts.loaded[i] = i
    hosts._send_ready_loads()
    assert client.sent[module.LOADS_IN_FLIGHT :] == list(range(module.LOADS_IN_FLIGHT + 1, module.LOADS_IN_FLIGHT + 11))


def test_the_answer_to_a_repeated_load_ends_it_and_a_loaded_run_sends_nothing_more(monkeypatch):
    """A load sent again after its first answer came (it was queued again, waiting for the host's window): the
    repeat's answer ends it. It was left in flight and sent again after each back-off for the whole run (730
    loads while km1000 stepped)."""
    from lss_msgs.srv import LoadController

    from sim_node.controller_placement import hosts as module

    monkeypatch.setattr(module, "LOADS_IN_FLIGHT", 1)
    hosts = ControllerHosts.__new__(ControllerHosts)
    hosts.manager, client = _Manager(), _Client()
    hosts.load_clients = {1: client}
    hosts.host_of = {1: 1, 2: 1}
    hosts.load_queue = [1, 2]
    hosts.loads_in_flight, hosts.load_attempts, hosts.loaded = {}, {}, {}
    hosts.resent, hosts.resent_total, hosts.resent_logged_at = set(), 0, 0.0
    hosts.host_names = {1: "/lss/controller_host_1"}
    hosts.loaded_unsaid, hosts.loaded_said_at = {}, -float("inf")
    hosts._load_request = lambda i: i
    futures = []
    client.call_async = lambda request: futures.append((request, _answered_later())) or futures[-1][1]

    def answer(n):
        request, future = futures[n]
        future.set_result(LoadController.Response(success=True, unique_id=request))
        hosts._loaded(request, future)

    hosts._send_ready_loads()
    assert [r for r, _ in futures] == [1]
    hosts.loads_in_flight[1] -= 100.0  # no answer to load 1 for 100 s: queued again, load 2 goes first
    hosts._send_ready_loads()
    assert [r for r, _ in futures] == [1, 2] and hosts.load_queue == [1] and hosts.resent_total == 1
    answer(0)  # the first answer to load 1 comes late, while it waits in the queue
    answer(1)
    hosts._send_ready_loads()  # the queued repeat goes out; the host answers it with the node it has
    assert [r for r, _ in futures] == [1, 2, 1]
    answer(2)
    assert hosts.loaded == {1: 1, 2: 2}
    assert hosts.loads_in_flight == {} and hosts.load_attempts == {} and hosts.load_queue == []
    client.service_is_ready = None  # once every load is answered a tick looks at no service at all
    for _ in range(3):
        hosts._send_ready_loads()
    assert len(futures) == 3
    said = []
    hosts.manager.get_logger = lambda: type("L", (), {"info": lambda self, text: said.append(text)})()
    hosts._say_loaded()  # the loads answered, one line per host (not one per controller)
    assert said == ["controllers 1-2 loaded into /lss/controller_host_1 (2 loaded in all)"]
    assert hosts.loaded_unsaid == {}


def _answered_later():
    from rclpy.task import Future

    return Future()
