"""The offline closed loop of case C5 (docs/model.md sections 6-7)."""

import numpy as np

from lss_core.offline import simulate_plan
from lss_core.plan import load_plan


def _c5(truss_bay13, sequences, enabled=True):
    plan = load_plan("c5", sequences=sequences)
    if not enabled:
        from dataclasses import replace

        plan = replace(plan, controller=replace(plan.controller, enabled=False))
    return simulate_plan(plan, lambda n: truss_bay13, "mdma")


def test_controller_suppresses_c5_far_faster_than_open_loop(truss_bay13, sequences):
    on = _c5(truss_bay13, sequences, True)
    off = _c5(truss_bay13, sequences, False)
    late = on.t >= 15.0
    assert np.abs(on.y[late]).max() < 0.05 * np.abs(off.y[late]).max()
    # Paper Fig. 10: the control force stays within 3 N.
    assert np.abs(on.u).max() < 3.0
    assert not off.u.any()


def test_recorded_commands_are_eq23_of_the_recorded_measurements(truss_bay13, sequences, eq23_commands):
    r = _c5(truss_bay13, sequences)
    assert np.allclose(r.u, eq23_commands(r.y, r.ydot), rtol=1e-12, atol=1e-15)


def test_disturbance_acts_on_the_newest_tip_until_two_seconds(truss_bay13, sequences):
    r = _c5(truss_bay13, sequences)
    # Nothing moves at t = 0 except through the 2 N impact on substructure 5's tip.
    assert r.tip_z[0].tolist() == [0.0] * 5
    assert r.tip_z[1, 4] > 0 and abs(r.tip_z[1, 4]) > abs(r.tip_z[1, 0])
