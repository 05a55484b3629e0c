"""The assembly manager's run state machine, without ROS: events in, actions out."""

import numpy as np

from lss_core.lockstep.run_state import (
    Ack,
    AppendType,
    EndRun,
    Log,
    PublishState,
    RunState,
    RunStateMachine,
    SendSwaps,
    StartControllers,
    StartPlant,
)
from lss_core.plan import ControllerSpec, Plan, StageSpec, SwapSpec


def plan(starts=(0.0, 0.0, 0.03), t_end=0.05, swaps=()):
    return Plan(
        name="t",
        stages=tuple(StageSpec("truss_bay13", s) for s in starts),
        loads=(),
        controller=ControllerSpec(enabled=True),
        t_end=t_end,
        h=0.01,
        swaps=tuple(swaps),
    )


def quiet(actions):
    """The actions without the log lines."""
    return [a for a in actions if not isinstance(a, Log)]


def started(machine):
    machine.services_ready()
    machine.append_done(True)
    machine.append_done(True)
    machine.plant_reads_acks()
    machine.plant_started(True, "started at step 0")
    return machine


def test_start_up_starts_the_initial_controllers_appends_the_stages_one_by_one_publishes_one_state_then_the_plant():
    m = RunStateMachine(plan())
    assert m.state is RunState.CONNECTING
    # The controllers of the t = 0 stages are created while the stages are appended, not after.
    assert m.services_ready() == [StartControllers((1, 2)), AppendType("truss_bay13")]
    assert m.state is RunState.APPENDING
    assert m.append_done(True) == [AppendType("truss_bay13")]
    assert m.append_done(True) == [PublishState()]
    assert m.state is RunState.WAITING_CONTROLLERS and m.types == ["truss_bay13"] * 2
    assert m.plant_reads_acks() == [StartPlant()]
    assert m.state is RunState.STARTING
    m.plant_started(True, "ok")
    assert m.state is RunState.RUNNING


def test_events_out_of_order_change_nothing():
    m = RunStateMachine(plan())
    assert m.plant_reads_acks() == [] and m.plant_started(True) == [] and m.step(0, [0.0], [0.0]) == []
    assert m.append_done(True) == []
    assert m.state is RunState.CONNECTING


def test_steps_are_acked_in_order_and_a_stage_attaches_at_its_boundary():
    m = started(RunStateMachine(plan()))
    assert m.step(0, [0.0, 0.0], [0.0, 0.0], stamp="s0") == [Ack(0, False, "s0")]
    assert m.step(1, [0.0, 0.0], [0.0, 0.0]) == [Ack(1, False)]
    # The stage at 0.03 s is present from step 3 on: after step 2 the manager appends it first.
    assert quiet(m.step(2, [0.0, 0.0], [0.0, 0.0])) == [AppendType("truss_bay13")]
    assert m.step(3, [0.0] * 3, [0.0] * 3) == []  # kept while the append is in flight
    actions = m.append_done(True)
    assert actions == [PublishState(), StartControllers((3,)), Ack(2, False), Ack(3, False)]
    assert m.attached_at == [0.0, 0.0, 0.03]


def test_the_last_step_finishes_the_run_with_a_final_state():
    m = started(RunStateMachine(plan(starts=(0.0,), t_end=0.01)))
    m.step(0, [0.1], [0.0])
    actions = m.step(1, [0.2], [-3.0])
    assert actions == [Ack(1, True), PublishState(finished=True), EndRun(0, 1, "end of plan")]
    assert m.state is RunState.FINISHED
    s = m.summary()
    assert (s["steps"], s["peak_control_force_n"], s["peak_y_m"]) == (1, 3.0, 0.2)


def test_a_refused_append_ends_the_run_with_an_error():
    m = RunStateMachine(plan())
    m.services_ready()
    [end] = m.append_done(False, "unknown type")
    assert isinstance(end, EndRun) and end.code == 1 and "unknown type" in end.reason
    assert m.state is RunState.FINISHED and m.stop_requested() == []


def test_swaps_are_sent_before_their_step_is_acked_for():
    swap = SwapSpec(t=0.02, substructure=1, law="off")
    m = started(RunStateMachine(plan(starts=(0.0, 0.0), swaps=[swap])))
    m.step(0, [0.0, 0.0], [0.0, 0.0])
    assert m.step(1, [0.0, 0.0], [0.0, 0.0]) == [SendSwaps(2, (swap,))]
    assert m.swaps_done() == [Ack(1, False)]


def test_a_plant_that_is_gone_ends_a_running_run_with_an_error():
    m = started(RunStateMachine(plan()))
    m.step(0, [0.0, 0.0], [0.0, 0.0])
    assert m.plant_gone() == [EndRun(1, 0, "the plant is gone")]


def test_the_schedule_decides_the_same_as_offline():
    """The machine and the offline loop share AssemblySchedule: the same stage starts."""
    from lss_core.assembly_schedule import AssemblySchedule

    p = plan(starts=(0.0, 0.02, 0.04), t_end=0.06)
    m = RunStateMachine(p)
    m.services_ready()
    m.append_done(True)
    m.plant_reads_acks()
    m.plant_started(True)
    k = 0
    while m.state is RunState.RUNNING:
        for a in m.step(k, np.zeros(len(m.types)), np.zeros(len(m.types))):
            if isinstance(a, AppendType):
                m.append_done(True)
        k += 1
    offline = AssemblySchedule(p)
    offline.attach_initial()
    for j in range(k):
        offline.after_step(j, np.zeros(offline.n_attached))
    assert m.attached_at == offline.stage_started_at
