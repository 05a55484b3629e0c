"""Time n controllers' U: the per-node loop of ``compute`` against one ``compute_batch`` call.

:func:`law_batch_timings` is the measurement behind ``lss bench``'s law-batch
row and ``python -m lss_core.control.batch_bench``. Both paths compute the same
U (checked, bit for bit, before timing) for a chain of n substructures with
random measurements:

- ``per_node_s``: one ``law.compute(own, neighbours, position)`` per substructure
  from ready Measurement objects (the law's own cost in n controller nodes);
- ``per_node_from_arrays_s``: the same from arrays y, ẏ (n,), building the
  Measurements first (what lss simulate's loop does per step);
- ``batch_s``: one ``compute_batch`` on ready arrays and a ready NeighbourBatch;
- ``batch_from_arrays_s``: the same with the NeighbourBatch gathered from y, ẏ
  and a precomputed chain index first (what a host would do per step).

Each time is the best of ``repeat`` rounds, seconds per evaluation of all n.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from lss_core.control.base import POSITIONS, Measurement, NeighbourBatch
from lss_core.control.batch import chain_inputs
from lss_core.control.registry import create_law


def _best(fn: Callable[[], object], repeat: int, min_time: float) -> float:
    """Best seconds per call of ``fn`` over ``repeat`` rounds of enough calls to last ``min_time`` s."""
    number, t = 1, 0.0
    while True:
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        t = time.perf_counter() - t0
        if t >= min_time:
            break
        number *= 2
    best = t / number
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def law_batch_timings(
    n: int, law: str = "pd_consensus", repeat: int = 5, min_time: float = 0.05, seed: int = 0
) -> dict[str, float]:
    """Seconds per evaluation of ``n`` controllers of ``law`` (defaults), per node and batched.

    Returns ``per_node_s``, ``per_node_from_arrays_s``, ``batch_s``,
    ``batch_from_arrays_s`` (see the module docstring) and ``speedup``
    (per_node_s / batch_s) and ``speedup_from_arrays`` (per_node_from_arrays_s /
    batch_from_arrays_s). Raises AssertionError if the two paths differ in a bit.
    """
    if n < 1:
        raise ValueError(f"law_batch_timings: n = {n} must be >= 1")
    rng = np.random.default_rng(seed)
    y, ydot = rng.standard_normal((2, n)) * 1e-3
    obj = create_law(law)
    index, codes = chain_inputs(n)
    nb = NeighbourBatch.gather(y, ydot, index)
    positions = [POSITIONS[c] for c in codes.tolist()]
    meas = list(map(Measurement, y.tolist(), ydot.tolist()))
    rows = [[j for j in row if j >= 0] for row in index.tolist()]
    inputs = [(meas[i], [meas[j] for j in rows[i]], positions[i]) for i in range(n)]
    compute = obj.compute

    def per_node():
        return [compute(own, nbs, pos) for own, nbs, pos in inputs]

    def per_node_from_arrays():
        m = list(map(Measurement, y.tolist(), ydot.tolist()))
        return [compute(m[i], [m[j] for j in rows[i]], positions[i]) for i in range(n)]

    def batch():
        return obj.compute_batch(y, ydot, nb, codes)

    def batch_from_arrays():
        return obj.compute_batch(y, ydot, NeighbourBatch.gather(y, ydot, index), codes)

    ref = np.array(per_node(), dtype=np.float64)
    for fn in (per_node_from_arrays, batch, batch_from_arrays):
        got = np.asarray(fn(), dtype=np.float64)
        if not np.array_equal(got.view(np.uint64), ref.view(np.uint64)):
            raise AssertionError(f"law_batch_timings: {fn.__name__} differs from the per-node U of {law} at n = {n}")
    out = {
        fn.__name__ + "_s": _best(fn, repeat, min_time)
        for fn in (per_node, per_node_from_arrays, batch, batch_from_arrays)
    }
    out["speedup"] = out["per_node_s"] / out["batch_s"]
    out["speedup_from_arrays"] = out["per_node_from_arrays_s"] / out["batch_from_arrays_s"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[500, 1000], help="controllers per evaluation")
    parser.add_argument("--law", default="pd_consensus", help="a registered law (default pd_consensus)")
    parser.add_argument("--repeat", type=int, default=5, help="rounds; the best is reported")
    args = parser.parse_args(argv)
    print(f"{'law':<14} {'n':>5} {'per node':>10} {'from arrays':>12} {'batch':>9} {'+gather':>9} {'speed-up':>9}")
    for n in args.n:
        t = law_batch_timings(n, args.law, args.repeat)
        print(
            f"{args.law:<14} {n:>5} {t['per_node_s'] * 1e6:>8.1f}us {t['per_node_from_arrays_s'] * 1e6:>10.1f}us "
            f"{t['batch_s'] * 1e6:>7.1f}us {t['batch_from_arrays_s'] * 1e6:>7.1f}us "
            f"{t['speedup']:>6.0f}x / {t['speedup_from_arrays']:.0f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
