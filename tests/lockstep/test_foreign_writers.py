"""A writer that is not the run's on a run channel holds the plant's timeouts off, as rejected commands do
(issue 21 items 1, 2: a flood of forged plant steps or states is refused by the controllers, not the plant)."""

from types import SimpleNamespace

from lss_core.lockstep.plant_gate import FLOOD_WAIT_FACTOR, LockstepGate
from lss_ros import ros_graph


def _gate():
    g = LockstepGate(command_timeout=1.0, startup_timeout=1.0)
    g.add_substructure()
    g.open_step(0, now=0.0)
    return g


def test_while_a_foreign_writer_is_on_the_graph_a_timeout_waits_for_quiet_time():
    g = _gate()
    for t in (0.5, 1.0, 1.5, 2.0):  # the plant sees the foreign writer on each look
        g.note_foreign_writer(t)
        assert g.expire(t + 0.05) == []
    assert g.expire(2.9) == [] and len(g.expire(3.05)) == 1  # the writer gone: 1 s of quiet, then the policy


def test_a_foreign_writer_that_never_leaves_delays_a_timeout_by_the_flood_factor_at_most():
    g = _gate()
    t, events = 0.0, []
    while not events and t < FLOOD_WAIT_FACTOR + 2:
        t += 0.1
        g.note_foreign_writer(t)
        events = g.expire(t)
    assert events and FLOOD_WAIT_FACTOR <= events[0].waited < FLOOD_WAIT_FACTOR + 0.2


def test_foreign_writers_are_the_single_writer_channels_with_a_second_writer():
    counts = {ros_graph.PLANT_STEP_TOPIC: 3, ros_graph.ASSEMBLY_STATE_TOPIC: 1, ros_graph.STEP_ACK_TOPIC: 1}
    node = SimpleNamespace(count_publishers=lambda topic: counts.get(topic, 0))
    assert ros_graph.foreign_writers(node) == [ros_graph.PLANT_STEP_TOPIC]
    counts[ros_graph.PLANT_STEP_TOPIC] = 1
    assert ros_graph.foreign_writers(node) == []
