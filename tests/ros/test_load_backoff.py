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
