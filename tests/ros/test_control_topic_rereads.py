"""After a host of 500 controllers dies, the plant reads their control topics again a few at a time.

The plant's real command sources (:class:`PlantCommandSources`) and :class:`LockstepGate`, with a stand-in
node whose ``create_subscription`` costs what a control-topic subscription costs the plant at N = 1000 (a
fake clock moves on by that much): no rclpy, no DDS. Before, the plant dropped each timed-out controller's
claim and ``CommandSources.poll`` subscribed to all 500 topics in one call (5 s at 10 ms each), in which the
plant published neither a step nor a status, and the manager ended the run as "the plant is gone".
"""

from __future__ import annotations

import pytest

from lss_core.lockstep.plant_gate import LockstepGate
from sim_node.control_topic_rereads import CLAIM_GRACE, REREAD_BUDGET, ControlTopicRereads, PlantCommandSources

N = 1000
HOST_1, HOST_2 = "/lss/controller_host_1", "/lss/controller_host_2"
#: Wall s of one control-topic subscription in the plant (Fast DDS endpoint matching at N = 1000: a node of 7
#: endpoints took 40-120 ms to create, ~6-17 ms an endpoint).
COST = 0.010


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


class Node:
    """What CommandSources asks of the plant node: subscriptions, each costing COST wall s of ``clock``."""

    finished = False

    def __init__(self, clock):
        self.clock = clock
        self.created: list[int] = []
        self.destroyed = 0

    def create_subscription(self, _type, topic, _callback, _qos, raw=False):
        if topic.endswith("/control"):  # (not the batch reader)
            self.clock.t += COST
            self.created.append(int(topic.split("_")[1].split("/")[0]))
        return object()

    def destroy_subscription(self, _sub):
        self.destroyed += 1


def _plant():
    clock = Clock()
    node = Node(clock)
    gate = LockstepGate("hold_last", 1.0, 30.0)
    commands = PlantCommandSources(node, gate, None, {"batch_reader": 10, "control_reader": 10}, None,
                                   lambda: None, clock=clock)  # fmt: skip
    for i in range(1, N + 1):
        gate.add_substructure()
        commands.add_substructure(i)
    # Both hosts' batches carry their controllers (each batch sets its host's set anew, as _on_batch does):
    # the 1000 control-topic subscriptions go.
    commands.batched = {HOST_1: set(range(1, 501)), HOST_2: set(range(501, N + 1))}
    commands.poll()
    assert commands.subscriptions == [None] * N and node.destroyed == N
    node.created.clear()
    gate.answered_once[:] = True
    return clock, node, gate, commands, ControlTopicRereads(commands, lambda i: bool(gate.lost[i - 1]), clock=clock)


def _step(clock, gate, rereads, k, answering):
    """Step k opens; the ``answering`` controllers answer, the others time out after 1 s."""
    gate.open_step(k, clock.t)
    for i in answering:
        gate.offer_command(i, i, k, 0.1, True, clock.t)
    clock.t += 1.001
    events = gate.expire(clock.t)
    rereads.timed_out(e.substructure for e in events)
    return events


def _polls(clock, rereads, commands, until):
    """Poll every 0.2 s (run_node's wake period) until ``until()``; (wall s, subscriptions) of each poll."""
    spent = []
    while not until():
        clock.t += 0.2
        t0, made = clock.t, commands.created
        rereads.poll()
        spent.append((clock.t - t0, commands.created - made))
        assert len(spent) < 2000
    return spent


def test_a_dead_host_of_500_is_read_again_a_budget_per_poll():
    clock, node, gate, commands, rereads = _plant()
    events = _step(clock, gate, rereads, 217, range(1, 501))  # host 2 is dead
    assert [e.substructure for e in events] == list(range(501, N + 1))
    rereads.poll()
    assert node.created == []  # within CLAIM_GRACE of the timeout nothing is dropped
    spent = _polls(clock, rereads, commands, lambda: rereads.pending == 0 and commands.unread() == 0)
    # Never 500 in one poll: each poll's new subscriptions take about REREAD_BUDGET.
    assert max(s for s, _ in spent) <= REREAD_BUDGET + COST + 1e-9, spent
    assert max(m for _, m in spent) <= round(REREAD_BUDGET / COST) + 1, spent
    assert sorted(node.created) == list(range(501, N + 1))
    assert all(commands.subscriptions[i - 1] is not None for i in range(501, N + 1))
    assert all(commands.subscriptions[i - 1] is None for i in range(1, 501))  # host 1's batch still carries them
    assert commands.cost == pytest.approx(COST)


def test_a_restarted_host_whose_first_batch_lists_a_few_does_not_make_the_others_read_at_once():
    """The respawned host's batch names the nodes it has made so far (502-520): the 480 others are claimed by no
    batch, and their topics are read a budget per poll, not in one poll."""
    clock, node, gate, commands, rereads = _plant()
    _step(clock, gate, rereads, 217, range(1, 501))
    commands.batched[HOST_2] = set(range(502, 521))  # before CLAIM_GRACE: 501-1000's timeout claims are stale
    clock.t += 0.2
    rereads.poll()
    assert 1 <= len(node.created) <= round(REREAD_BUDGET / COST) + 1 and rereads.pending == 0
    # 502-520 are lost (not answered yet) but claimed by the live host's newer batch: not read again.
    _polls(clock, rereads, commands, lambda: commands.unread() == 0)
    assert sorted(node.created) == [501, *range(521, N + 1)]


def test_a_slow_live_host_whose_next_batch_claims_its_controllers_keeps_them():
    """Host 1 was late (starved of CPU): 1-500 timed out, but its next batch carries them again."""
    clock, node, gate, commands, rereads = _plant()
    _step(clock, gate, rereads, 300, ())
    assert rereads.pending == N
    clock.t += 0.3
    commands.batched[HOST_1] = set(range(1, 501))  # host 1's next batch; host 2 silent
    clock.t += CLAIM_GRACE
    _polls(clock, rereads, commands, lambda: rereads.pending == 0 and commands.unread() == 0)
    assert sorted(node.created) == list(range(501, N + 1))


def test_a_controller_that_answers_again_within_the_grace_keeps_its_claim():
    clock, node, gate, commands, rereads = _plant()
    _step(clock, gate, rereads, 300, range(1, 1000))  # 1000 alone is late
    gate.open_step(301, clock.t)
    gate.offer_command(1000, 1000, 301, 0.1, True, clock.t)  # it answers the next step (same batch set: a test)
    clock.t += CLAIM_GRACE
    rereads.poll()
    assert rereads.pending == 0 and node.created == [] and commands.unread() == 0


def test_timeouts_of_controllers_on_their_own_topics_make_no_new_subscription():
    _clock, node, _gate, commands, rereads = _plant()
    commands.batched = {}  # the process deployment: every control topic is read
    while commands.unread():
        commands.poll()
    node.created.clear()
    rereads.timed_out([3, 4, 5])
    assert rereads.pending == 0 and rereads.poll() == [] and node.created == []


def test_a_controller_that_times_out_at_every_step_is_queued_once():
    clock, _node, gate, _commands, rereads = _plant()
    _step(clock, gate, rereads, 217, range(1, 501))
    for k in range(218, 223):  # lost: substituted (and counted as a timeout) at every later step
        _step(clock, gate, rereads, k, range(1, 501))
    assert rereads.pending == 500


def _batched_plant():
    """A plant of a hosts:K run (controllers_batched): no control topic is read at append."""
    clock = Clock()
    node = Node(clock)
    gate = LockstepGate("hold_last", 1.0, 30.0)
    commands = PlantCommandSources(node, gate, None, {"batch_reader": 10, "control_reader": 10}, None,
                                   lambda: None, clock=clock, batched=True)  # fmt: skip
    for i in range(1, N + 1):
        gate.add_substructure()
        commands.add_substructure(i)
    return clock, node, gate, commands, ControlTopicRereads(commands, lambda i: bool(gate.lost[i - 1]), clock=clock)


def test_a_batched_plant_reads_no_control_topic_until_a_controller_times_out():
    clock, node, gate, commands, rereads = _batched_plant()
    commands.poll()
    assert node.created == [] and commands.unread() == 0 and all(commands.is_batched(i) for i in range(1, N + 1))
    # The hosts' first batches list 1-500 and 501-990 (990 is the last node host 2 made so far).
    commands.batched.update({HOST_1: set(range(1, 501)), HOST_2: set(range(501, 991))})
    commands.hosts_listed()
    assert commands.hosts_to_come == set(range(991, N + 1))
    gate.answered_once[:990] = True
    # Step 0: every controller answers but 991-1000, whose start-up timeout (30 s) runs out.
    gate.open_step(0, clock.t)
    for i in range(1, 991):
        gate.offer_command(i, i, 0, 0.1, True, clock.t)
    clock.t += 30.001
    rereads.timed_out(e.substructure for e in gate.expire(clock.t))
    _polls(clock, rereads, commands, lambda: rereads.pending == 0 and commands.unread() == 0)
    assert sorted(node.created) == list(range(991, N + 1))  # only they are read, on their topics


def test_a_batched_plant_reads_the_topics_of_a_dead_host_as_before():
    clock, node, gate, commands, rereads = _batched_plant()
    commands.batched.update({HOST_1: set(range(1, 501)), HOST_2: set(range(501, N + 1))})
    commands.hosts_listed()
    assert commands.hosts_to_come == set()
    gate.answered_once[:] = True
    _step(clock, gate, rereads, 217, range(1, 501))
    _polls(clock, rereads, commands, lambda: rereads.pending == 0 and commands.unread() == 0)
    assert sorted(node.created) == list(range(501, N + 1))


def test_a_controller_a_host_unloads_is_read_on_its_topic_at_once():
    """A node swap: the host's batch no longer lists 7, and another node will answer on its topic."""
    _clock, node, _gate, commands, _rereads = _batched_plant()
    commands.batched.update({HOST_1: set(range(1, 501)), HOST_2: set(range(501, N + 1))})
    commands.hosts_listed()
    commands.batched[HOST_1] = set(range(1, 501)) - {7}
    commands.hosts_listed()
    commands.poll()
    assert node.created == [7]
