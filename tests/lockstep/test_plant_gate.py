"""The plant's lockstep gate, without ROS: what step k is made of."""

import math

import numpy as np
import pytest

from lss_core.lockstep.plant_gate import LockstepGate, Verdict


def gate(n=2, **kw):
    g = LockstepGate(**kw)
    for _ in range(n):
        g.add_substructure()
    g.open_step(0, now=0.0)
    return g


def test_a_step_is_ready_only_with_every_command_and_the_ack():
    g = gate()
    assert g.offer_command(1, 1, 0, 1.5) == (Verdict.ACCEPTED, False)
    assert not g.ready
    assert g.offer_command(2, 2, 0, -0.5)[0] is Verdict.ACCEPTED
    assert not g.ready  # the manager has not acked step 0
    assert g.offer_ack(0, finish=False)
    assert g.ready
    assert np.array_equal(g.commit(), [1.5, -0.5]) and np.array_equal(g.u_last, [1.5, -0.5])
    assert g.counters["steps"] == 1


@pytest.mark.parametrize(
    ("offer", "verdict"),
    [
        ((1, 2, 0, 1.0), Verdict.REJECTED_SUBSTRUCTURE),  # claims another substructure than its topic's
        ((3, 3, 0, 1.0), Verdict.REJECTED_SUBSTRUCTURE),  # a topic of no attached substructure
        ((1, 1, 0, math.nan), Verdict.REJECTED_NONFINITE),
        ((1, 1, 0, math.inf), Verdict.REJECTED_NONFINITE),
        ((1, 1, 4, 1.0), Verdict.REJECTED_FUTURE),
    ],
)
def test_bad_commands_are_rejected_counted_and_change_nothing(offer, verdict):
    g = gate()
    assert g.offer_command(*offer) == (verdict, False)
    assert g.counters[verdict.value] == 1
    assert not g.have.any() and not g.u.any()


def test_a_second_command_for_the_same_step_and_an_old_one_are_stale():
    g = gate()
    g.offer_command(1, 1, 0, 1.0)
    assert g.offer_command(1, 1, 0, 9.0)[0] is Verdict.REJECTED_STALE
    g.offer_command(2, 2, 0, 1.0)
    g.offer_ack(0, False)
    g.commit()
    g.open_step(1, now=1.0)
    assert g.offer_command(1, 1, 0, 9.0)[0] is Verdict.REJECTED_STALE
    assert g.counters["rejected_stale"] == 2
    assert g.u[0] == 1.0  # the first command of step 0 stood


def test_an_ack_of_another_step_does_not_open_the_gate():
    g = gate(n=0)
    assert not g.offer_ack(3, finish=True)
    assert not g.ready and not g.finish_requested
    assert g.offer_ack(0, finish=True) and g.ready and g.finish_requested


def test_hold_last_substitutes_the_previous_command_after_the_timeout_and_the_controller_is_lost():
    g = gate(policy="hold_last", command_timeout=1.0, startup_timeout=5.0)
    g.offer_command(1, 1, 0, 2.0)
    g.offer_command(2, 2, 0, 3.0)
    g.offer_ack(0, False)
    g.commit()
    g.open_step(1, now=10.0)
    g.offer_command(1, 1, 1, 4.0)
    g.offer_ack(1, False)
    assert g.expire(10.9) == []  # not yet
    [event] = g.expire(11.0)
    assert (event.substructure, event.step, event.policy, event.newly_lost) == (2, 1, "hold_last", True)
    assert g.ready and np.array_equal(g.commit(), [4.0, 3.0])
    assert g.lost_substructures() == [2]
    # The next step does not wait for a lost controller: its substitute applies at once.
    g.open_step(2, now=20.0)
    g.offer_command(1, 1, 2, 5.0)
    [again] = g.expire(20.0)
    assert not again.newly_lost and g.counters["timeouts"] == 2
    # It answers again: it is no longer lost.
    g.open_step(3, now=30.0)
    assert g.offer_command(2, 2, 3, 6.0) == (Verdict.ACCEPTED, True)
    assert g.lost_substructures() == []


def test_the_law_of_each_applied_command_goes_with_it_and_a_substitute_says_the_policy():
    g = gate(n=3, policy="hold_last", command_timeout=1.0, startup_timeout=5.0)
    assert g.law_last == ["", "", ""]  # nothing applied yet
    g.offer_command(1, 1, 0, 2.0, law="pd_consensus")
    g.offer_command(2, 2, 0, 3.0, law="dvf")
    g.offer_command(3, 3, 0, 1.0, law="λ")
    assert g.offer_command(2, 2, 0, 9.0, law="off")[0] is Verdict.REJECTED_STALE  # a rejected one names nothing
    g.offer_ack(0, False)
    g.commit()
    assert g.law_last == ["pd_consensus", "dvf", "λ"]
    g.open_step(1, now=10.0)
    g.offer_command(1, 1, 1, 4.0, law="off")  # swapped
    g.offer_command(3, 3, 1, 4.0, law="λ")
    g.offer_ack(1, False)
    g.expire(11.0)
    g.commit()
    assert g.law_last == ["off", "timeout:hold_last", "λ"]
    g.add_substructure()
    assert g.law_last[-1] == "" and len(g.law) == 4


def test_between_control_steps_the_held_command_keeps_its_law():
    g = gate(n=1, control_every=2)
    g.offer_command(1, 1, 0, 1.0, law="dvf")
    g.offer_ack(0, False)
    g.commit()
    g.open_step(1, now=1.0)
    g.offer_ack(1, False)
    g.commit()
    assert g.law_last == ["dvf"]


def test_zero_policy_and_the_startup_timeout_of_a_controller_that_never_answered():
    g = gate(policy="zero", command_timeout=1.0, startup_timeout=5.0)
    assert g.expire(4.9) == []  # a new controller gets the start-up timeout
    events = g.expire(5.0)
    assert [e.substructure for e in events] == [1, 2]
    assert np.array_equal(g.u, [0.0, 0.0]) and g.have.all()


def test_abort_reports_the_first_timeout_and_substitutes_nothing():
    g = gate(policy="abort", startup_timeout=1.0)
    events = g.expire(2.0)
    assert len(events) == 1 and events[0].policy == "abort"
    assert not g.have.any()


def test_between_control_steps_the_last_command_is_held_and_nobody_is_waited_for():
    g = gate(control_every=2)
    g.offer_command(1, 1, 0, 1.0)
    g.offer_command(2, 2, 0, 2.0)
    g.offer_ack(0, False)
    g.commit()
    g.open_step(1, now=1.0)
    assert g.offer_command(1, 1, 1, 7.0) == (Verdict.IGNORED, False)
    g.offer_ack(1, False)
    assert g.ready and np.array_equal(g.commit(), [1.0, 2.0])


def test_open_loop_waits_for_no_controller():
    g = gate(expect_controllers=False)
    g.offer_ack(0, False)
    assert g.ready and not g.commit().any()


def test_free_running_applies_the_newest_command_and_refuses_old_ones():
    g = gate(free_running=True, control_every=1)
    g.open_step(10, now=0.0)
    assert g.offer_command(1, 1, 9, 3.0)[0] is Verdict.ACCEPTED
    assert g.u_last[0] == 3.0
    assert g.offer_command(1, 1, 5, 1.0)[0] is Verdict.REJECTED_STALE
    assert not g.ready and g.expire(1e9) == []


def test_free_running_counts_the_steps_that_applied_an_older_command():
    g = gate(free_running=True, control_every=1)
    g.open_step(5, now=0.0)
    g.offer_command(1, 1, 3, 1.0)  # substructure 1: computed for step 3, applied at step 5
    g.offer_command(2, 2, 5, 1.0)
    g.commit()
    assert g.counters["stale_command_steps"] == 1
    assert g.per_substructure[1]["stale_command_steps"] == 1 and 2 not in g.per_substructure
    g.open_step(6, now=0.0)
    g.offer_command(1, 1, 6, 1.0)
    g.offer_command(2, 2, 6, 1.0)
    g.commit()
    assert g.counters["stale_command_steps"] == 1  # both current at step 6
    g.open_step(7, now=0.0)
    g.commit()  # nothing new came: both commands are for step 6
    assert g.counters["stale_command_steps"] == 2


def test_free_running_with_a_control_period_counts_against_the_newest_control_step():
    g = gate(n=1, free_running=True, control_every=2)
    g.open_step(4, now=0.0)
    g.offer_command(1, 1, 4, 1.0)
    g.commit()
    g.open_step(5, now=0.0)  # step 5 is between control steps: the command of step 4 is the newest due
    g.commit()
    assert g.counters["stale_command_steps"] == 0
    g.open_step(6, now=0.0)
    g.commit()
    assert g.counters["stale_command_steps"] == 1


def test_lockstep_counts_no_stale_command_steps():
    g = gate()
    g.offer_command(1, 1, 0, 1.0)
    g.offer_command(2, 2, 0, 1.0)
    g.offer_ack(0, False)
    g.commit()
    assert g.counters["stale_command_steps"] == 0


def test_commands_that_arrive_while_the_plant_is_paused_still_count_for_the_step():
    """Pause/resume: step k is published once; what arrives meanwhile is kept, not asked for again."""
    g = gate()
    g.offer_command(1, 1, 0, 1.0)  # the plant pauses now; the gate keeps taking step 0's commands
    g.offer_command(2, 2, 0, 2.0)
    g.offer_ack(0, False)
    assert g.ready and np.array_equal(g.commit(), [1.0, 2.0])


def test_a_bad_policy_is_refused():
    with pytest.raises(ValueError, match="timeout policy 'later'"):
        LockstepGate(policy="later")


def test_a_flood_of_rejected_messages_holds_the_timeout_off_but_not_forever():
    """A real command queued behind a flood is waited for; the wait is bounded by FLOOD_WAIT_FACTOR."""
    from lss_core.lockstep.plant_gate import FLOOD_WAIT_FACTOR

    g = gate(n=1, command_timeout=1.0, startup_timeout=1.0)
    for t in np.arange(0.0, 3.0, 0.01):  # 3 s of forged traffic, one message every 10 ms
        g.offer_command(1, 1, 0, 5.0, authentic=False, now=float(t))
    assert g.expire(3.0) == []  # 3 s waited, but the plant was never quiet for 1 s
    assert g.offer_command(1, 1, 0, 0.25, now=3.0)[0] is Verdict.ACCEPTED  # the real command, at last
    g2 = gate(n=1, command_timeout=1.0, startup_timeout=1.0)
    g2.offer_command(1, 1, 0, 5.0, authentic=False, now=0.5)
    assert g2.expire(1.4) == [] and len(g2.expire(1.5)) == 1  # 1 s of quiet after the last rejection
    g3 = gate(n=1, command_timeout=1.0, startup_timeout=1.0)
    for t in np.arange(0.0, FLOOD_WAIT_FACTOR + 1, 0.1):
        g3.offer_command(1, 1, 0, 5.0, authentic=False, now=float(t))
        events = g3.expire(float(t))
        if events:
            break
    assert events and events[0].waited >= FLOOD_WAIT_FACTOR  # a dead controller under a flood is substituted


def test_a_controller_that_left_before_its_first_answer_gets_the_command_timeout_not_the_start_up_one():
    g = gate(n=1, command_timeout=1.0, startup_timeout=30.0)
    assert g.expire(1.0) == []  # still starting: 30 s allowed
    g.controller_gone(1)
    [event] = g.expire(1.0)
    assert event.substructure == 1 and event.newly_lost


def test_a_lost_controller_that_answers_late_is_waited_for_again_and_rejoins():
    """A respawned controller behind the loop: its late answer makes the next step wait for it."""
    g = gate(n=1, command_timeout=1.0, startup_timeout=1.0)
    g.offer_command(1, 1, 0, 1.0)
    g.offer_ack(0, False)
    g.commit()
    g.open_step(1, now=10.0)
    assert len(g.expire(11.0)) == 1 and g.lost_substructures() == [1]
    g.offer_ack(1, False)
    g.commit()
    g.open_step(2, now=20.0)
    assert [e.newly_lost for e in g.expire(20.0)] == [False]  # lost: substituted at once
    g.offer_ack(2, False)
    g.commit()
    g.open_step(3, now=30.0)
    assert g.offer_command(1, 1, 2, 2.0, now=30.0)[0] is Verdict.REJECTED_STALE  # alive, one step late
    assert g.expire(30.5) == []  # so step 3 waits for it
    assert g.offer_command(1, 1, 3, 3.0, now=30.6) == (Verdict.ACCEPTED, True)
    assert g.lost_substructures() == []
