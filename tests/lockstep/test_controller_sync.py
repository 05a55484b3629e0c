"""A controller's step synchroniser and law schedule, without ROS."""

from lss_core.control.registry import create_law
from lss_core.lockstep.controller_sync import LawSchedule, StepSynchroniser

CHAIN3 = {1: [2], 2: [1, 3], 3: [2]}


def test_a_step_is_computed_when_own_and_neighbour_measurements_of_the_known_stage_are_in():
    s = StepSynchroniser(2)
    assert s.on_state(3, CHAIN3) == ([], [])
    assert s.on_measurement(2, 0, 0.1, 0.01, 3, stamp="t0") == []
    assert s.on_measurement(1, 0, 0.2, 0.02, 3, stamp="other") == []
    [ready] = s.on_measurement(3, 0, 0.3, 0.03, 3, stamp="other")
    assert (ready.step, ready.own.y, ready.position, ready.stamp) == (0, 0.1, "middle", "t0")  # own stamp
    assert [m.y for m in ready.neighbours] == [0.2, 0.3]
    assert s.answered == 0
    assert s.on_measurement(3, 0, 0.3, 0.03, 3) == []  # a duplicate after the answer


def test_a_measurement_of_a_newer_stage_waits_for_its_assembly_state():
    s = StepSynchroniser(2)
    s.on_state(2, {1: [2], 2: [1]})
    s.on_measurement(1, 5, 0.0, 0.0, 3)
    assert s.on_measurement(2, 5, 0.0, 0.0, 3) == []  # stage 3 is not known yet
    ready, refused = s.on_state(3, CHAIN3)
    assert refused == [] and ready == []  # now neighbour 3 is missing
    [r] = s.on_measurement(3, 5, 0.0, 0.0, 3)
    assert r.step == 5 and r.position == "middle"


def test_an_older_or_foreign_assembly_state_is_ignored_and_non_adjacent_neighbours_refused():
    s = StepSynchroniser(2)
    s.on_state(3, CHAIN3)
    assert s.on_state(2, {1: [2], 2: [1]}) == ([], [])
    assert s.stage == 3 and s.neighbours == [1, 3]
    assert s.on_state(4, {1: [2], 3: [2]}) == ([], [])  # does not list substructure 2
    _, refused = s.on_state(4, {1: [2], 2: [1, 3, 4], 3: [2], 4: [2]})  # 4 is attached but not adjacent
    assert refused == [4] and s.neighbours == [1, 3]


def test_a_late_starter_answers_the_newest_step_only():
    s = StepSynchroniser(1)
    s.on_state(1, {1: []})
    [r] = s.on_measurement(1, 9, 0.0, 0.0, 1)  # the newest arrives first (transient-local history follows)
    assert r.step == 9
    assert s.on_measurement(1, 3, 0.0, 0.0, 1) == []


def test_a_scheduled_switch_takes_effect_exactly_at_its_step():
    laws = LawSchedule(create_law("pd_consensus"))
    ok, at, _ = laws.request(create_law("off"), at_step=5, next_step=2, strict=True)
    assert ok and at == 5
    assert laws.law_for(4)[0].name == "pd_consensus"
    law, switched = laws.law_for(5)
    assert law.name == "off" and switched and laws.pending is None


def test_a_switch_to_a_step_already_computed_is_refused_and_best_effort_accepts_what_is_in_place():
    laws = LawSchedule(create_law("pd_consensus"))
    assert laws.request(create_law("off"), at_step=1, next_step=2, strict=True)[0] is False
    ok, at, message = laws.request(create_law("pd_consensus"), at_step=0, next_step=2, strict=False)
    assert ok and at == 2 and "already in place" in message and laws.pending is None


def test_the_last_substructure_of_the_plan_has_no_neighbour_topic_past_it():
    assert StepSynchroniser(5, last=5).reads == [4, 5]
    assert StepSynchroniser(5).reads == [4, 5, 6]  # the plan's length unknown
    assert StepSynchroniser(1, last=1).reads == [1]
