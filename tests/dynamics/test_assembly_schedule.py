"""When stages attach: AssemblySchedule turns start times into steps by the plan's one rule."""

import numpy as np
import pytest

from lss_core.assembly_schedule import AssemblySchedule
from lss_core.plan import ControllerSpec, Plan, StageSpec, SwapSpec


def _plan(starts, h):
    return Plan(
        name="t",
        stages=tuple(StageSpec("truss_bay13", s) for s in starts),
        loads=(),
        controller=ControllerSpec(enabled=True),
        t_end=1.0,
        h=h,
        swaps=(SwapSpec(0.33, 1, "off"),),
    )


def _attach_steps(plan):
    schedule = AssemblySchedule(plan)
    steps = [0] * len(schedule.attach_initial())
    k = 0
    while not schedule.complete:
        steps += [k + 1] * len(schedule.after_step(k, np.zeros(schedule.n_attached)).append)
        k += 1
    return steps


def test_a_stage_attaches_at_the_step_a_swap_at_the_same_time_fires():
    """h = 0.03: 11 h = 0.32999999999999996 < 0.33, yet both the stage and the swap belong to step 11."""
    plan = _plan((0.0, 0.33), 0.03)
    assert _attach_steps(plan) == [0, 11] == [0, plan.swaps[0].step(plan.h)]


def test_stages_at_step_times_attach_at_those_steps():
    assert _attach_steps(_plan((0.0, 0.0, 0.1, 0.25), 0.01)) == [0, 0, 10, 25]


def test_the_initial_stages_are_attached_once():
    schedule = AssemblySchedule(_plan((0.0, 0.5), 0.01))
    assert schedule.attach_initial() == ["truss_bay13"]
    with pytest.raises(RuntimeError, match="already attached"):
        schedule.attach_initial()
