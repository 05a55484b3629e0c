"""One rule turns a plan's times into steps (issue 12 item 9): lss_core.plan.step_of_time."""

from __future__ import annotations

import pytest

from lss_core.plan import StageSpec, SwapSpec, step_of_time


def test_a_stage_and_a_swap_at_the_same_time_happen_at_the_same_step():
    h = 0.03
    assert 11 * h < 0.33  # the float product falls just short of the time
    assert StageSpec("truss_bay13", 0.33).step(h) == SwapSpec(0.33, 1, "off").step(h) == step_of_time(0.33, h) == 11


@pytest.mark.parametrize("h", [0.01, 0.03, 0.05, 0.1, 1 / 3, 0.007])
def test_the_time_of_step_k_is_step_k_and_a_time_between_steps_is_the_next_step(h):
    for k in range(0, 5000, 7):
        assert step_of_time(k * h, h) == k
        assert step_of_time(round(k * h, 12), h) == k
        assert step_of_time(k * h + 0.5 * h, h) == k + 1


def test_negative_times_are_step_zero():
    assert step_of_time(-1.0, 0.01) == 0
