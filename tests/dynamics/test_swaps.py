"""Scripted law swaps in the offline loop (the reference for the distributed swaps)."""

import numpy as np
import pytest

from lss_core.errors import InputError
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan, parse_swap


def test_swap_switches_one_substructure_at_the_first_step_with_t_ge_T(truss_bay13, sequences):
    from dataclasses import replace

    plan = load_plan("c5", sequences=sequences).with_overrides(t_end=2.0)
    plan = replace(plan, swaps=(parse_swap("1.005:3:pd_local", 5),))
    r = simulate_plan(plan, lambda n: truss_bay13)
    k0 = 101  # first k with k * 0.01 >= 1.005
    y, yd, u = r.y, r.ydot, r.u
    local = 100.0 * y[:, 2] + 5.0 * yd[:, 2]
    consensus = local + sum(10.0 * (y[:, 2] - y[:, j]) + 1.0 * (yd[:, 2] - yd[:, j]) for j in (1, 3))
    assert np.allclose(u[k0:, 2], local[k0:], rtol=1e-12, atol=1e-15)
    assert np.allclose(u[:k0, 2], consensus[:k0], rtol=1e-12, atol=1e-15)
    assert not np.allclose(u[k0:, 2], consensus[k0:], rtol=1e-6)
    base = simulate_plan(load_plan("c5", sequences=sequences).with_overrides(t_end=2.0), lambda n: truss_bay13)
    assert np.array_equal(u[:k0], base.u[:k0])


@pytest.mark.parametrize(
    "text, field",
    [
        ("1:9:pd_local", "swap"),
        ("x:1:pd_local", "swap"),
        ("1:1:nope", "swap.law"),
        ("1:1:dvf:kp=3", "swap.law"),
        ("1:1:dvf:gain", "swap"),
    ],
)
def test_bad_swaps_are_refused_before_anything_runs(text, field):
    with pytest.raises(InputError) as err:
        parse_swap(text, 5)
    assert err.value.field == field and repr(err.value.value) in str(err.value)
