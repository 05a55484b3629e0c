"""The force-independent part of a step computed ahead (StructureSimulator.predict, which the plant calls
while it waits for the step's commands) changes nothing: bit for bit the same states, through appends, a
write of the state after a prediction, and steps without one."""

import numpy as np

from lss_core.dynamics.simulation import StructureSimulator


def _run(truss_bay13, predict_at):
    rng = np.random.default_rng(3)
    sim = StructureSimulator(truss_bay13, 0.01, 0.9)
    states, n = [], 1
    for k in range(40):
        if k in (10, 25):
            sim.append(truss_bay13)
            n += 1
        forces = rng.normal(0.0, 1.0, (n, 2))
        if predict_at(k):
            sim.predict()
        if k == 30:  # a write of the state after a prediction: the step must not use what was predicted
            sim.integrator.v = sim.integrator.v * 0.5
        sim.step(forces)
        states.append(np.concatenate([sim.integrator.q, sim.integrator.v, sim.integrator.a]).copy())
    return states


def test_a_step_after_predict_is_bit_for_bit_the_step_without_it(truss_bay13):
    plain = _run(truss_bay13, lambda k: False)
    every = _run(truss_bay13, lambda k: True)
    some = _run(truss_bay13, lambda k: k % 3 == 0 or k in (9, 10, 29, 30))
    for k, (a, b, c) in enumerate(zip(plain, every, some)):
        assert a.tobytes() == b.tobytes() == c.tobytes(), f"step {k}"


def test_a_prediction_is_used_once_and_only_for_its_state(truss_bay13):
    sim = StructureSimulator(truss_bay13, 0.01, 0.9)
    f = np.array([[0.5, 1.0]])
    sim.step(f)
    sim.predict()
    ahead = sim.integrator._ahead
    assert ahead is not None and ahead[0] is sim.integrator._x
    sim.step(f)
    assert sim.integrator._ahead is None  # taken by the step
    sim.predict()
    sim.integrator.q = sim.integrator.q + 1e-6  # the state written: the prediction is dropped
    assert sim.integrator._ahead is None
