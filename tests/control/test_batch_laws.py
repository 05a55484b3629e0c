"""compute_batch against the per-node path: bit for bit equal, for every built-in law and the generic loop.

The reference is what runs today: each substructure's law called with its own
Measurement, its neighbours' list and its position, built by lss simulate's
chain_of and by a controller node's StepSynchroniser. Equality is of the bits
(-0.0 is not 0.0; NaN equals NaN only when its bits do).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lss_core.control.base import POSITIONS, ControlLaw, Measurement, NeighbourBatch, position_of
from lss_core.control.batch import batch_commands, chain_inputs
from lss_core.control.consensus_pd import ConsensusPD
from lss_core.control.registry import BUILTIN_LAWS, create_law
from lss_core.lockstep.controller_sync import StepSynchroniser
from lss_core.offline import chain_of

LENGTHS = (1, 2, 3, 4, 7, 1000)


def bits(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.uint64)


def assert_bits_equal(batch, reference, what=""):
    batch, reference = np.asarray(batch, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    assert batch.shape == reference.shape, what
    differ = np.flatnonzero(bits(batch) != bits(reference))
    assert differ.size == 0, (
        f"{what}: rows {differ[:5].tolist()} differ: {batch[differ[:5]]} vs {reference[differ[:5]]}"
    )


def per_node(laws, y, ydot) -> np.ndarray:
    """The lss simulate path (offline._commands): Measurement lists over chain_of, one compute per law."""
    meas = list(map(Measurement, y.tolist(), ydot.tolist()))
    chain = chain_of(len(y))
    return np.array(
        [law.compute(meas[i], [meas[j] for j in nbs], pos) for i, (law, (nbs, pos)) in enumerate(zip(laws, chain))]
    )


def random_parameters(rng, cls) -> dict[str, float]:
    """Every parameter drawn independently (gains differ by position), some exact zeros."""
    low_high = {k: cls.bounds(k) for k in cls.PARAMETERS}
    out = {}
    for k, (low, high) in low_high.items():
        v = float(rng.choice([0.0, rng.uniform(0, 1), rng.uniform(0, 200), 10 ** rng.uniform(-3, 6)]))
        out[k] = min(max(v, low), high)
    return out


def random_measurements(rng, n) -> tuple[np.ndarray, np.ndarray]:
    """y (m) and ẏ (m/s) of mixed magnitudes and signs, some exact zeros and negative zeros."""
    scale = 10.0 ** rng.uniform(-12, 3, size=(2, n))
    y, ydot = rng.standard_normal((2, n)) * scale
    for a in (y, ydot):
        a[rng.random(n) < 0.05] = 0.0
        a[rng.random(n) < 0.05] = -0.0
    return y, ydot


def batch_of_chain(law, y, ydot):
    index, codes = chain_inputs(len(y))
    return law.compute_batch(y, ydot, NeighbourBatch.gather(y, ydot, index), codes)


@pytest.mark.parametrize("name", sorted(BUILTIN_LAWS))
def test_builtin_laws_are_vectorized(name):
    assert BUILTIN_LAWS[name].vectorized()
    assert not ControlLaw.vectorized()


@pytest.mark.parametrize("name", sorted(BUILTIN_LAWS))
@pytest.mark.parametrize("n", LENGTHS)
def test_batch_equals_per_node_bit_for_bit(name, n):
    rng = np.random.default_rng([n, len(name)])
    cls = BUILTIN_LAWS[name]
    cases = 200 if n < 10 else 20
    for case in range(cases):
        law = cls(**random_parameters(rng, cls))
        y, ydot = random_measurements(rng, n)
        assert_bits_equal(batch_of_chain(law, y, ydot), per_node([law] * n, y, ydot), f"{name} n={n} case {case}")


@pytest.mark.parametrize("name", sorted(BUILTIN_LAWS))
def test_batch_equals_per_node_at_every_position_with_any_neighbour_count(name):
    """Arbitrary rows (not a chain): 0, 1 or 2 neighbours at any position, padding that is NaN or garbage."""
    rng = np.random.default_rng(7)
    cls = BUILTIN_LAWS[name]
    for case in range(300):
        law = cls(**random_parameters(rng, cls))
        n = int(rng.integers(1, 40))
        y, ydot = random_measurements(rng, n)
        count = rng.integers(0, 3, size=n)
        ny, nyd = (rng.standard_normal((n, 2)) * 10.0 ** rng.uniform(-9, 2, size=(n, 2)) for _ in range(2))
        ny[np.arange(2) >= count[:, None]] = rng.choice([np.nan, np.inf, 1e300])
        nyd[np.arange(2) >= count[:, None]] = rng.choice([np.nan, -np.inf, -1e300])
        positions = [POSITIONS[c] for c in rng.integers(0, 3, size=n)]
        got = law.compute_batch(y, ydot, NeighbourBatch(ny, nyd, count), positions)
        ref = [
            law.compute(
                Measurement(float(y[i]), float(ydot[i])),
                [Measurement(float(ny[i, c]), float(nyd[i, c])) for c in range(count[i])],
                positions[i],
            )
            for i in range(n)
        ]
        assert_bits_equal(got, ref, f"{name} case {case}")


@pytest.mark.parametrize("name", sorted(BUILTIN_LAWS))
def test_non_finite_and_extreme_inputs_propagate_as_in_compute(name):
    """compute has no saturation and no non-finite handling (applied_commands does that): neither has the batch."""
    rng = np.random.default_rng(11)
    specials = np.array([np.inf, -np.inf, np.nan, 1e308, -1e308, 5e-324, -5e-324, 0.0, -0.0, 1.0])
    cls = BUILTIN_LAWS[name]
    for _ in range(50):
        law = cls(**random_parameters(rng, cls))
        n = 64
        y, ydot = rng.choice(specials, size=n), rng.choice(specials, size=n)
        with np.errstate(all="ignore"):
            assert_bits_equal(batch_of_chain(law, y, ydot), per_node([law] * n, y, ydot), name)


def test_a_chain_of_one_two_three_by_hand():
    """Eq. 23 by hand for chains of 1, 2 and 3, gains that differ by position."""
    law = create_law(
        "pd_consensus", {"first.kp": 1.0, "middle.kp": 2.0, "last.kp": 3.0, "kd": 0.0, "kc": 10.0, "kcd": 0.0}
    )
    # n = 1: the only one is last, no neighbours
    assert batch_of_chain(law, np.array([0.5]), np.zeros(1)).tolist() == [1.5]
    # n = 2: first 1*1 + 10*(1-4); last 3*4 + 10*(4-1)
    assert batch_of_chain(law, np.array([1.0, 4.0]), np.zeros(2)).tolist() == [-29.0, 42.0]
    # n = 3: middle has both: 2*2 + 10*(2-1) + 10*(2-8)
    assert batch_of_chain(law, np.array([1.0, 2.0, 8.0]), np.zeros(3)).tolist() == [-9.0, -46.0, 84.0]


@pytest.mark.parametrize("n", (1, 2, 3, 5))
def test_batch_equals_the_controller_nodes_path(n):
    """The inputs a controller node computes from (StepSynchroniser), one synchroniser per substructure."""
    rng = np.random.default_rng(n)
    law = ConsensusPD(**random_parameters(rng, ConsensusPD))
    y, ydot = random_measurements(rng, n)
    state = {i: [j for j in (i - 1, i + 1) if 1 <= j <= n] for i in range(1, n + 1)}
    ref = []
    for i in range(1, n + 1):
        sync = StepSynchroniser(i, last=n)
        sync.on_state(n, state)
        ready = []
        for j in sync.reads:
            ready += sync.on_measurement(j, 0, float(y[j - 1]), float(ydot[j - 1]), n)
        (inputs,) = ready
        assert inputs.position == position_of(i, n)
        ref.append(law.compute(inputs.own, list(inputs.neighbours), inputs.position))
    assert_bits_equal(batch_of_chain(law, y, ydot), ref)


def test_chain_inputs_lists_the_neighbours_and_positions_of_chain_of():
    for n in (1, 2, 3, 10):
        index, codes = chain_inputs(n)
        assert [tuple(int(j) for j in row if j >= 0) for row in index] == [nbs for nbs, _ in chain_of(n)]
        assert [POSITIONS[c] for c in codes] == [pos for _, pos in chain_of(n)]
    index, codes = chain_inputs(10, rows=[9, 0, 4])
    assert index.tolist() == [[8, -1], [1, -1], [3, 5]] and codes.tolist() == [2, 0, 1]
    with pytest.raises(ValueError, match=r"rows\[0\] = 10 is not among 0..9"):
        chain_inputs(10, rows=[10])


class Saturating(ControlLaw):
    """A law of someone else's (no kernel): tanh of the consensus error, N."""

    name = "test_tanh"
    PARAMETERS = {"g": (2.0, "gain, N")}

    def compute(self, own, neighbours, position):
        e = own.y * (3.0 if position == "last" else 1.0)
        for nb in neighbours:
            e += own.y - nb.y
        return self.parameters["g"] * math.tanh(e)


class WithMemory(ControlLaw):
    """A law with memory: U counts the calls of this object (N), so sharing one object would show."""

    name = "test_memory"

    def __init__(self, **p):
        super().__init__(**p)
        self.calls = 0

    def compute(self, own, neighbours, position):
        self.calls += 1
        return float(self.calls) + own.y


class Overridden(ConsensusPD):
    """A subclass that changes compute: ConsensusPD's kernel must not serve it."""

    def compute(self, own, neighbours, position):
        return -super().compute(own, neighbours, position)


def test_laws_without_a_kernel_get_the_generic_loop():
    rng = np.random.default_rng(3)
    for cls in (Saturating, Overridden):
        assert not cls.vectorized()
        for n in (1, 2, 3, 50):
            law = cls()
            y, ydot = random_measurements(rng, n)
            assert_bits_equal(batch_of_chain(law, y, ydot), per_node([law] * n, y, ydot), cls.__name__)
    y = np.array([0.1, 0.2])
    assert_bits_equal(batch_of_chain(Overridden(), y, y), -batch_of_chain(ConsensusPD(), y, y))


def test_batch_commands_groups_equal_laws_and_keeps_each_objects_memory():
    rng = np.random.default_rng(5)
    n = 1000
    y, ydot = random_measurements(rng, n)
    a = create_law("pd_consensus", {"last.kd": 20.0})
    kinds = rng.integers(0, 6, size=n)
    laws = [
        [
            lambda: create_law("pd_consensus", {"last.kd": 20.0}),  # equal to a: one group with it
            lambda: a,
            lambda: create_law("pd_consensus", {"kc": 3.0}),
            lambda: create_law("dvf", {"gain": 7.0}),
            lambda: Saturating(g=0.5),
            lambda: WithMemory(),
        ][k]()
        for k in kinds
    ]
    reference_laws = [WithMemory() if isinstance(law, WithMemory) else law for law in laws]
    index, codes = chain_inputs(n)
    got = batch_commands(laws, y, ydot, NeighbourBatch.gather(y, ydot, index), codes)
    assert_bits_equal(got, per_node(reference_laws, y, ydot))
    assert all(law.calls == 1 for law in laws if isinstance(law, WithMemory))


def test_neighbour_batch_of_and_gather_agree():
    rng = np.random.default_rng(9)
    y, ydot = random_measurements(rng, 6)
    index, _ = chain_inputs(6)
    g = NeighbourBatch.gather(y, ydot, index)
    o = NeighbourBatch.of([[Measurement(y[j], ydot[j]) for j in row if j >= 0] for row in index])
    assert g.count.tolist() == o.count.tolist() == [1, 2, 2, 2, 2, 1]
    has = np.arange(2) < g.count[:, None]
    assert_bits_equal(g.y[has], o.y[has])
    assert_bits_equal(g.ydot[has], o.ydot[has])


def test_malformed_batches_are_refused_with_the_field_and_value():
    y = np.zeros(3)
    nb = NeighbourBatch(np.zeros((3, 2)), np.zeros((3, 2)), [0, 1, 2])
    law = ConsensusPD()
    with pytest.raises(ValueError, match=r"count\[1\] = 3 is not in 0..2"):
        NeighbourBatch(np.zeros((3, 2)), np.zeros((3, 2)), [0, 3, 1])
    with pytest.raises(ValueError, match=r"ydot must have the shape of y"):
        NeighbourBatch(np.zeros((3, 2)), np.zeros((3, 1)), [0, 1, 1])
    with pytest.raises(ValueError, match=r"index row 0 = \[-1, 2\] has a -1 before a neighbour"):
        NeighbourBatch.gather(y, y, [[-1, 2], [0, 2], [1, -1]])
    with pytest.raises(ValueError, match=r"index 5 is beyond the 3 measurements"):
        NeighbourBatch.gather(y, y, [[1, -1], [0, 5], [1, -1]])
    with pytest.raises(ValueError, match=r"positions\[2\] = 'tip' is not one of first, middle, last"):
        law.compute_batch(y, y, nb, ["first", "middle", "tip"])
    with pytest.raises(ValueError, match=r"positions\[0\] = 3 is no code"):
        law.compute_batch(y, y, nb, [3, 0, 0])
    with pytest.raises(ValueError, match=r"neighbours has 3 rows, y has 2"):
        law.compute_batch(np.zeros(2), np.zeros(2), nb, "last")
    with pytest.raises(ValueError, match=r"2 laws for 3 rows"):
        batch_commands([law, law], y, y, nb, "last")


def test_builtin_law_names_need_no_entry_point_scan(monkeypatch):
    """law_class answers a built-in name without entry_points (every controller node and plan check asks)."""
    from lss_core.control import registry

    def no_scan(group):
        raise AssertionError(f"entry points of {group} scanned for a built-in law")

    monkeypatch.setattr(registry, "entry_points", no_scan)
    for name, cls in BUILTIN_LAWS.items():
        assert registry.law_class(name) is cls
        assert type(create_law(name)) is cls
    with pytest.raises(AssertionError, match="scanned"):
        registry.law_class("someone_elses_law")
