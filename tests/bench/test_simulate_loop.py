"""The offline loop's own output sampler equals StructureSimulator.outputs bit for bit.

``lss_core.offline`` samples y, ẏ and tip_z with fewer NumPy calls than
:meth:`StructureSimulator.outputs` (the cost the ``simulate_loop`` row of
``lss bench`` measures); the plant node and the lockstep tests use the
simulator's outputs, so the two must give the same bits: with frames of one
size (trusses), of mixed sizes (a truss spine and panels), after MDMA appends
and after TDMA rebuilds.
"""

import numpy as np
import pytest

from lss_core.dynamics.simulation import StructureSimulator
from lss_core.offline import _OutputSampler


@pytest.fixture(scope="module")
def models():
    from lss_core.database import open_database

    db = open_database(None)
    cache = {}

    def load(name):
        if name not in cache:
            cache[name] = db.load_model(name)
        return cache[name]

    yield load
    db.close()


@pytest.mark.parametrize(
    ("method", "types"),
    [
        ("mdma", ["truss_bay13"] * 4),
        ("tdma", ["truss_bay13"] * 3),
        ("mdma", ["truss_bay13", "truss_bay13", "panel_2x1", "panel_2x1"]),
        ("tdma", ["truss_bay13", "panel_2x1", "panel_2x1"]),
        ("mdma", ["panel_2x1"] * 3),
    ],
)
def test_sampler_equals_the_simulator_outputs_bit_for_bit(models, method, types):
    sim = StructureSimulator(models(types[0]), 0.01, 0.9, "consistent", method)
    sample = _OutputSampler(sim)
    checked = 0
    for stage, name in enumerate(types):
        if stage:
            sim.append(models(name))
        n = sim.n_present
        forces = np.zeros((n, 2))
        forces[-1, 1] = 2.0  # the newest tip pushed, so every output moves
        forces[:, 0] = -0.3 * np.arange(1, n + 1)
        for _ in range(15):
            sim.step(forces)
            y, ydot, tip_z = sample()
            ref = sim.outputs()
            assert np.abs(ref.tip_z).max() > 0
            for got, want in ((y, ref.y), (ydot, ref.ydot), (tip_z, ref.tip_z)):
                assert got.shape == want.shape == (n,)
                assert got.tobytes() == want.tobytes()
            checked += 1
    assert checked == 15 * len(types)
