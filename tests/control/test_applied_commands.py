"""What a law's U becomes before it is applied: the same in the plant's gate and in the offline loop."""

import math

import numpy as np
import pytest

from lss_core.control.applied import LawFailure, applied_commands, saturate
from lss_core.lockstep.plant_gate import LockstepGate, Verdict


def test_a_finite_command_is_clipped_to_u_max_and_the_clip_is_counted():
    assert (
        saturate(5.0, 2.0) == (2.0, True) and saturate(-5.0, 2.0) == (-2.0, True) and saturate(1.0, 2.0) == (1.0, False)
    )
    u, clips, subs = applied_commands(np.array([1.0, -1e300, 3.0]), np.zeros(3), u_max=2.0)
    assert list(u) == [1.0, -2.0, 2.0] and clips == 2 and subs == []


@pytest.mark.parametrize(("policy", "expected"), [("hold_last", 0.7), ("zero", 0.0)])
def test_a_non_finite_command_is_replaced_by_the_timeout_policy(policy, expected):
    u, _, subs = applied_commands(np.array([math.nan, 1.0]), np.array([0.7, 0.2]), policy=policy)
    assert u[0] == expected and u[1] == 1.0 and subs == [1]


def test_abort_ends_the_run_naming_the_substructure_and_the_step():
    with pytest.raises(LawFailure, match="substructure 2 gave U = inf at step 7"):
        applied_commands(np.array([0.0, math.inf]), np.zeros(2), policy="abort", step=7)


@pytest.mark.parametrize("policy", ["hold_last", "zero"])
def test_the_plant_and_the_offline_loop_apply_the_same_u_to_the_same_commands(policy):
    """A law's commands over five steps, one non-finite and one huge: both paths apply the same U."""
    stream = [[0.5, 1.0], [math.nan, 2.0], [0.25, 1e9], [math.inf, -3.0], [0.125, 0.0]]
    gate = LockstepGate(policy=policy, command_timeout=1.0, startup_timeout=1.0, gate_on_manager=False, u_max=100.0)
    gate.add_substructure()
    gate.add_substructure()
    offline_last = np.zeros(2)
    for k, commands in enumerate(stream):
        now = 10.0 * k
        gate.open_step(k, now)
        for i, u in enumerate(commands, start=1):
            verdict, _ = gate.offer_command(i, i, k, u, now=now)
            assert verdict is (Verdict.ACCEPTED if math.isfinite(u) else Verdict.REJECTED_NONFINITE)
        gate.expire(now + 1.0)  # the plant waits out its timeout, then substitutes
        plant = gate.commit()
        offline, _, _ = applied_commands(np.array(commands), offline_last, 100.0, policy, k)
        offline_last = offline
        assert np.array_equal(plant, offline), (k, plant, offline)
    assert gate.counters["saturated"] == 1 and gate.per_substructure[2]["saturated"] == 1
    assert gate.per_substructure[1]["rejected_nonfinite"] == 2 and gate.per_substructure[1]["timeouts"] == 2
