"""U of many substructures in few calls: the chain's neighbour structure and grouping by law.

A host that holds n controllers has their own and their neighbours' step-k
measurements; :func:`chain_inputs` gives the neighbour structure of Eq. 23's
chain (neighbours i-1, i+1 in that order, as :func:`lss_core.offline.chain_of`
and the controllers' :class:`~lss_core.lockstep.controller_sync.StepSynchroniser`
list them) and :func:`batch_commands` evaluates one law object per substructure,
calling :meth:`ControlLaw.compute_batch` once per group of laws that are the
same law with the same parameters and have a NumPy kernel, and ``compute`` of
each substructure's own object for the others (a law with memory keeps it per
substructure). The result equals the per-node path bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lss_core.control.base import ControlLaw, NeighbourBatch, batch_arrays, position_codes


def chain_inputs(n_present: int, rows=None) -> tuple[np.ndarray, np.ndarray]:
    """Neighbour index (k, 2) and position codes (k,) of 0-based ``rows`` of a chain of ``n_present``.

    ``rows``: the substructures asked for (default: all, 0..n_present-1).
    Neighbours are i-1 then i+1 where present, padded with -1 (the form
    :meth:`NeighbourBatch.gather` takes); codes index
    :data:`~lss_core.control.base.POSITIONS` as
    :func:`~lss_core.control.base.position_of` gives them (the newest is "last",
    also when it is the only one).
    """
    rows = np.arange(n_present, dtype=np.int64) if rows is None else np.asarray(rows, dtype=np.int64)
    if rows.ndim != 1:
        raise ValueError(f"chain_inputs: rows must have shape (k,), got {rows.shape}")
    bad = np.flatnonzero((rows < 0) | (rows >= n_present))
    if bad.size:
        raise ValueError(f"chain_inputs: rows[{int(bad[0])}] = {int(rows[bad[0]])} is not among 0..{n_present - 1}")
    left = np.where(rows > 0, rows - 1, -1)
    right = np.where(rows + 1 < n_present, rows + 1, -1)
    # a row without a left neighbour has its right one (if any) in column 0
    index = np.stack([np.where(left >= 0, left, right), np.where(left >= 0, right, -1)], axis=1)
    codes = np.where(rows == n_present - 1, 2, np.where(rows == 0, 0, 1)).astype(np.int64)
    return index, codes


def _group_key(law: ControlLaw):
    return type(law), tuple(sorted(law.parameters.items()))


def batch_commands(laws: Sequence[ControlLaw], y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
    """U (N, shape (n,)) of n substructures, ``laws[i]`` the law object of row i.

    ``y``, ``ydot``: (n,) own measurements (m, m/s); ``neighbours``: a
    :class:`NeighbourBatch` of n rows; ``positions``: (n,) names or codes.
    Rows whose laws are the same vectorized law with equal parameters go
    through one ``compute_batch`` call; every other row through its own law's
    ``compute``. Equal bit for bit to ``laws[i].compute(...)`` row by row.
    """
    y, ydot = batch_arrays(y, ydot, neighbours)
    n = y.shape[0]
    if len(laws) != n:
        raise ValueError(f"batch_commands: {len(laws)} laws for {n} rows")
    codes = position_codes(positions, n)
    out = np.empty(n, dtype=np.float64)
    groups: dict[object, list[int]] = {}
    for i, law in enumerate(laws):
        key = _group_key(law) if type(law).vectorized() else ("own", i)
        groups.setdefault(key, []).append(i)
    for members in groups.values():
        rows = np.asarray(members, dtype=np.int64)
        law = laws[members[0]]
        out[rows] = law.compute_batch(y[rows], ydot[rows], neighbours.take(rows), codes[rows])
    return out
