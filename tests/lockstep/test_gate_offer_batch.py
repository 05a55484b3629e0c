"""LockstepGate.offer_batch takes a host's batch as offer_command takes each of its commands, in order."""

import copy

import numpy as np
import pytest

from lss_core.lockstep.plant_gate import LockstepGate, Verdict


def _gate(n=8, k=3, control_every=1, u_max=5.0):
    g = LockstepGate("hold_last", 1.0, 30.0, control_every, True, True, False, u_max)
    for _ in range(n):
        g.add_substructure()
    g.open_step(k, 10.0)
    return g


def _state(g):
    return (
        g.u.tolist(),
        list(g.law),
        g.have.tolist(),
        g.answered_once.tolist(),
        g.lost.tolist(),
        g.gone.tolist(),
        g.rejoining.tolist(),
        dict(g.counters),
        copy.deepcopy(g.per_substructure),
        g.last_rejected,
        g.ready,
    )


BATCHES = [
    # every substructure once, for step 3: the plain case
    [(i, 3, 0.5 * i - 2.0, "pd_consensus") for i in range(1, 9)],
    # clipped, non-finite, stale, future, beyond the attached ones, a repeat of one (the second is stale)
    [
        (1, 3, 7.0, "a"),
        (2, 3, float("nan"), "a"),
        (3, 2, 1.0, "a"),
        (4, 4, 1.0, "a"),
        (9, 3, 1.0, "a"),
        (5, 3, -9.5, "b"),
        (5, 3, 1.0, "b"),
        (6, 3, float("inf"), "a"),
        (0, 3, 1.0, "a"),
    ],
    [],
]


@pytest.mark.parametrize("batch", BATCHES)
@pytest.mark.parametrize("lost", [(), (2, 5)])
def test_a_batch_changes_the_gate_as_its_commands_offered_one_by_one(batch, lost):
    one, many = _gate(), _gate()
    for g in (one, many):
        for i in lost:
            g.lost[i - 1] = True
    one_verdicts, one_again = [], []
    for i, step, u, law in batch:
        v, again = one.offer_command(i, i, step, u, True, 11.0, law)
        one_verdicts.append(v)
        if again:
            one_again.append(i)
    cols = list(zip(*batch)) if batch else [(), (), (), ()]
    verdicts, again = many.offer_batch(cols[0], cols[1], cols[2], cols[3], 11.0)
    assert verdicts == one_verdicts
    assert sorted(again) == sorted(one_again)
    assert _state(many) == _state(one)
    assert [a.hex() for a in many.u.tolist()] == [a.hex() for a in one.u.tolist()]


def test_the_plain_batch_completes_the_step_with_the_clipped_values():
    g = _gate()
    cols = list(zip(*BATCHES[0]))
    verdicts, again = g.offer_batch(*cols, now=11.0)
    assert verdicts == [Verdict.ACCEPTED] * 8 and again == []
    g.offer_ack(3, False, True, 11.0)
    assert g.ready
    # U = 0.5 i - 2 for i = 1..8, clipped to +-5 N: -1.5 .. 2.0 are all inside
    assert np.array_equal(g.commit(), np.array([0.5 * i - 2.0 for i in range(1, 9)]))
    assert g.per_substructure == {}


def test_between_control_steps_a_batch_is_ignored_as_each_command_would_be():
    one, many = _gate(k=3, control_every=2), _gate(k=3, control_every=2)
    cmds = [(i, 3, 1.0, "a") for i in range(1, 9)]
    verdicts, _ = many.offer_batch(*zip(*cmds), now=11.0)
    assert verdicts == [one.offer_command(i, i, s, u, True, 11.0, law)[0] for i, s, u, law in cmds]
    assert verdicts == [Verdict.IGNORED] * 8 and _state(many) == _state(one)
