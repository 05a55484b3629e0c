"""The plant sends a waiting step again only while a peer writes on its topic (lss_core.lockstep.step_repeats)."""

from lss_core.lockstep.step_repeats import REPEAT_AFTER, StepRepeats


def test_a_step_goes_out_again_every_period_while_it_waits_in_a_flood():
    r = StepRepeats()
    r.sent(10.0)
    assert not r.due(10.0 + REPEAT_AFTER / 2, waiting=True, flooded=True)
    assert r.due(10.0 + REPEAT_AFTER, waiting=True, flooded=True)
    assert not r.due(10.0 + 1.5 * REPEAT_AFTER, waiting=True, flooded=True)  # counted from the repeat
    assert r.due(10.0 + 2 * REPEAT_AFTER, waiting=True, flooded=True)
    assert r.count == 2


def test_no_repeat_without_a_flood_or_once_the_step_is_complete():
    r = StepRepeats()
    assert not r.due(5.0, waiting=True, flooded=True)  # nothing sent yet
    r.sent(0.0)
    assert not r.due(100.0, waiting=True, flooded=False)  # a slow controller alone: no repeats
    assert not r.due(100.0, waiting=False, flooded=True)  # the step has its commands and ack
    r.sent(100.0)  # the next step
    assert not r.due(100.0 + REPEAT_AFTER / 2, waiting=True, flooded=True)
    assert r.count == 0
