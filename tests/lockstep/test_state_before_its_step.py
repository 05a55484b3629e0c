"""A controller that reads stage s+1's assembly state before step k of stage s still answers step k (issue 21
item 2).

The manager publishes the state of the next stage when the plant has attached its substructure, while the
plant still waits for step k's commands (the stage ends at step k: the ack of k follows the append). A
controller slowed down by a flood of forged states, whose reader takes every waiting sample at once, read
that state before step k; it then held step k for a state of stage s that never came again, and the plant
timed it out ("no command from controller 2 for step 101 after 5.018 s", test_forged_channels' flood case).
"""

from lss_core.control.base import Measurement
from lss_core.control.registry import create_law
from lss_core.lockstep.controller_sync import StepSynchroniser
from lss_core.offline import chain_of

STAGE2 = {1: [2], 2: [1]}
STAGE3 = {1: [2], 2: [1, 3], 3: [2]}


def test_a_step_of_the_stage_before_the_newest_state_is_answered_with_that_stages_structure():
    s = StepSynchroniser(2, 5)
    s.on_state(2, STAGE2)
    s.on_measurement(1, 100, 0.1, 0.0, 2)
    [r100] = s.on_measurement(2, 100, 0.2, 0.0, 2)
    assert r100.step == 100
    ready, _ = s.on_state(3, STAGE3)  # stage 3's state, read before step 101 (still stage 2)
    assert ready == []
    s.on_measurement(1, 101, 0.11, 0.0, 2)
    [r101] = s.on_measurement(2, 101, 0.21, 0.0, 2)
    # Stage 2's structure: substructure 2 is the last one, its only neighbour is 1.
    assert (r101.step, r101.position, [m.y for m in r101.neighbours]) == (101, "last", [0.11])
    # Step 102 is of stage 3: neighbours 1 and 3, in the middle.
    s.on_measurement(1, 102, 0.12, 0.0, 3)
    s.on_measurement(3, 102, 0.32, 0.0, 3)
    [r102] = s.on_measurement(2, 102, 0.22, 0.0, 3)
    assert (r102.step, r102.position, [m.y for m in r102.neighbours]) == (102, "middle", [0.12, 0.32])


def test_the_command_is_the_one_the_offline_loop_computes_for_the_steps_stage():
    law = create_law("pd_consensus")
    s = StepSynchroniser(2, 5)
    s.on_state(2, STAGE2)
    s.on_state(3, STAGE3)  # the state came first
    ys = {1: (0.003, -0.01), 2: (0.007, 0.02)}
    s.on_measurement(1, 101, *ys[1], 2)
    [r] = s.on_measurement(2, 101, *ys[2], 2)
    # The offline loop at stage 2 (lss_core.offline.chain_of: neighbours, position of substructure 2 of 2).
    neighbours, position = chain_of(2)[1]
    offline = law.compute(Measurement(*ys[2]), [Measurement(*ys[j + 1]) for j in neighbours], position)
    assert law.compute(r.own, list(r.neighbours), r.position) == offline


def test_an_older_stages_structure_is_dropped_once_a_step_of_a_newer_stage_is_answered():
    s = StepSynchroniser(1, 5)
    s.on_state(1, {1: []})
    s.on_state(2, STAGE2)
    s.on_measurement(2, 50, 0.0, 0.0, 2)
    [r] = s.on_measurement(1, 50, 0.0, 0.0, 2)
    assert r.step == 50
    assert sorted(s._structures) == [2]
    # A step of stage 1 now (a replay, the topic's history) is older than what was answered: nothing.
    assert s.on_measurement(1, 49, 0.0, 0.0, 1) == []


def test_a_step_of_a_stage_whose_state_this_controller_never_had_is_not_answered():
    s = StepSynchroniser(3, 5)
    s.on_state(4, {1: [2], 2: [1, 3], 3: [2, 4], 4: [3]})  # started at stage 4: it never knew stage 3
    s.on_measurement(2, 150, 0.0, 0.0, 3)
    assert s.on_measurement(3, 150, 0.0, 0.0, 3) == []
