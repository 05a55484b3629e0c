"""What every control law provides (ROS-free).

A law computes U_i (N) of Eq. 23 for one substructure i from the sampled
measurements of step k: its own (y_i, ẏ_i) and those of its neighbours.
The plant applies the force -U_i on the actuator frame (docs/model.md section 4).

:meth:`ControlLaw.compute_batch` computes U for n substructures that share one
law instance (its parameters) in one call: own measurements as arrays (n,),
neighbours' as a :class:`NeighbourBatch` (padded (n, m) arrays and a count per
row). A law whose batch method is marked :func:`vectorizes` of its ``compute``
evaluates them with NumPy, bit for bit equal to ``compute`` row by row; any
other law gets the generic loop over ``compute``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: Positions of a substructure in the chain; gains may differ by position.
POSITIONS = ("first", "middle", "last")

#: Largest gain a law accepts unless it declares other BOUNDS, N/m or N s/m: 10^4 times the
#: largest gain of Eq. 24 (Kp = 100 N/m), far beyond what a step of 0.01 s resolves.
MAX_GAIN = 1.0e6

#: Bounds of every gain unless a law declares others: finite, non-negative, at most MAX_GAIN.
GAIN_BOUNDS = (0.0, MAX_GAIN)


@dataclass(frozen=True)
class Measurement:
    """Sampled outputs of one substructure at t_k: y (m) and ẏ (m/s)."""

    y: float
    ydot: float


@dataclass(frozen=True)
class NeighbourBatch:
    """The neighbours' measurements of n substructures, padded to the largest count m.

    Row i holds the ``count[i]`` neighbours of substructure i in columns
    ``0 .. count[i]-1``, in the order :meth:`ControlLaw.compute` would get them
    (the order their sums run in); columns from ``count[i]`` on are padding and
    never read (any value, NaN too).

    Attributes:
        y: (n, m) float64, the neighbours' y, m.
        ydot: (n, m) float64, the neighbours' ẏ, m/s.
        count: (n,) int64, neighbours per row, each in 0..m.
    """

    y: np.ndarray
    ydot: np.ndarray
    count: np.ndarray

    def __post_init__(self) -> None:
        y = np.asarray(self.y, dtype=np.float64)
        ydot = np.asarray(self.ydot, dtype=np.float64)
        count = np.asarray(self.count)
        if count.ndim != 1:
            raise ValueError(f"NeighbourBatch.count must have shape (n,), got {count.shape}")
        n = count.shape[0]
        if y.ndim != 2 or y.shape[0] != n:
            raise ValueError(f"NeighbourBatch.y must have shape (n, m) with n = {n}, got {y.shape}")
        if ydot.shape != y.shape:
            raise ValueError(f"NeighbourBatch.ydot must have the shape of y {y.shape}, got {ydot.shape}")
        if n and count.dtype.kind not in "iu":
            raise ValueError(f"NeighbourBatch.count must hold integers, got dtype {count.dtype}")
        count = count.astype(np.int64)
        bad = np.flatnonzero((count < 0) | (count > y.shape[1]))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"NeighbourBatch.count[{i}] = {int(count[i])} is not in 0..{y.shape[1]} (the columns)")
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "ydot", ydot)
        object.__setattr__(self, "count", count)

    @property
    def n(self) -> int:
        return int(self.count.shape[0])

    @classmethod
    def of(cls, neighbours: Sequence[Sequence[Measurement]]) -> NeighbourBatch:
        """From one sequence of :class:`Measurement` per substructure (padding: NaN)."""
        count = np.array([len(nbs) for nbs in neighbours], dtype=np.int64)
        m = int(count.max()) if count.size else 0
        y = np.full((len(neighbours), m), np.nan)
        ydot = np.full((len(neighbours), m), np.nan)
        for i, nbs in enumerate(neighbours):
            for c, nb in enumerate(nbs):
                y[i, c], ydot[i, c] = nb.y, nb.ydot
        return cls(y, ydot, count)

    @classmethod
    def gather(cls, y_all, ydot_all, index) -> NeighbourBatch:
        """From measurements of every substructure (``y_all``, ``ydot_all``: (N,), m and m/s) and
        ``index`` (n, m) of 0-based rows into them, -1 where a row has no more neighbours
        (every -1 after the row's neighbours)."""
        y_all = np.asarray(y_all, dtype=np.float64)
        ydot_all = np.asarray(ydot_all, dtype=np.float64)
        index = np.asarray(index, dtype=np.int64)
        if index.ndim != 2:
            raise ValueError(f"NeighbourBatch.gather: index must have shape (n, m), got {index.shape}")
        present = index >= 0
        count = present.sum(axis=1)
        gap = ~present[:, :-1] & present[:, 1:]  # a -1 before a neighbour
        if gap.any():
            i = int(np.flatnonzero(gap.any(axis=1))[0])
            raise ValueError(f"NeighbourBatch.gather: index row {i} = {index[i].tolist()} has a -1 before a neighbour")
        if index.size and int(index.max()) >= y_all.shape[0]:
            raise ValueError(
                f"NeighbourBatch.gather: index {int(index.max())} is beyond the {y_all.shape[0]} measurements"
            )
        safe = np.where(present, index, 0)
        return cls(y_all[safe], ydot_all[safe], count)

    def take(self, rows) -> NeighbourBatch:
        """The rows ``rows`` (0-based indices or a boolean mask of length n)."""
        return NeighbourBatch(self.y[rows], self.ydot[rows], self.count[rows])


def vectorizes(compute: Callable) -> Callable[[Callable], Callable]:
    """Mark a ``compute_batch`` as the vectorized form of ``compute`` (equal bit for bit, row by row).

    A subclass that overrides ``compute`` but not ``compute_batch`` is then
    served by the generic loop, never by a kernel written for another ``compute``.
    """

    def mark(batch: Callable) -> Callable:
        batch.vectorizes = compute
        return batch

    return mark


def position_codes(positions, n: int) -> np.ndarray:
    """``positions`` as (n,) int64 indices into :data:`POSITIONS`.

    ``positions``: a sequence of n names ("first", "middle", "last"), an
    integer array of n codes, or one name for every row.
    """
    if isinstance(positions, str):
        positions = [positions] * n
    arr = np.asarray(positions)
    if arr.shape != (n,):
        raise ValueError(f"positions must have shape ({n},), got {arr.shape}")
    if arr.dtype.kind in "iu":
        if n and (arr.min() < 0 or arr.max() >= len(POSITIONS)):
            bad = np.flatnonzero((arr < 0) | (arr >= len(POSITIONS)))
            raise ValueError(f"positions[{int(bad[0])}] = {int(arr[bad[0]])} is no code of {POSITIONS}")
        return arr.astype(np.int64, copy=False)
    lookup = {p: c for c, p in enumerate(POSITIONS)}
    codes = np.empty(n, dtype=np.int64)
    for i, p in enumerate(arr.tolist()):
        if p not in lookup:
            raise ValueError(f"positions[{i}] = {p!r} is not one of {', '.join(POSITIONS)}")
        codes[i] = lookup[p]
    return codes


def batch_arrays(y, ydot, neighbours: NeighbourBatch) -> tuple[np.ndarray, np.ndarray]:
    """``y``, ``ydot`` as float64 (n,) arrays, checked against ``neighbours``' n."""
    y = np.asarray(y, dtype=np.float64)
    ydot = np.asarray(ydot, dtype=np.float64)
    if y.ndim != 1 or ydot.shape != y.shape:
        raise ValueError(f"y and ydot must have one shape (n,), got {y.shape} and {ydot.shape}")
    if neighbours.n != y.shape[0]:
        raise ValueError(f"neighbours has {neighbours.n} rows, y has {y.shape[0]}")
    return y, ydot


def position_of(index: int, n_substructures: int) -> str:
    """Position of 1-based substructure ``index`` among ``n_substructures``.

    The last (most recently assembled) substructure is "last" even when it
    is also the first (a one-substructure structure).
    """
    if not 1 <= index <= n_substructures:
        raise ValueError(f"substructure {index} is not among 1..{n_substructures}")
    if index == n_substructures:
        return "last"
    return "first" if index == 1 else "middle"


class ControlLaw:
    """Base class of control laws.

    A subclass sets ``name``, ``description`` and ``PARAMETERS`` (flat
    parameter name -> (default, description with unit)) and implements
    :meth:`compute`. ``ALIASES`` may map a short name to several parameters
    (``kp`` -> ``first.kp``, ``middle.kp``, ``last.kp``). Parameters are
    floats; unknown names and values that are not finite or outside
    ``BOUNDS`` (inclusive (low, high) per parameter name; default
    :data:`GAIN_BOUNDS`: 0 .. 1e6 in the parameter's unit) raise ValueError.
    ``LINEAR`` declares U_i a static linear function of the own and the
    neighbours' (y, ẏ) with no offset and no memory; only such laws can be
    closed in a linear model (:mod:`lss_core.linear.feedback`).
    """

    name = "base"
    LINEAR = False
    description = ""
    PARAMETERS: Mapping[str, tuple[float, str]] = {}
    ALIASES: Mapping[str, tuple[str, ...]] = {}
    BOUNDS: Mapping[str, tuple[float, float]] = {}

    @classmethod
    def bounds(cls, key: str) -> tuple[float, float]:
        """Inclusive (low, high) of parameter ``key`` (an alias: of the parameters it sets)."""
        targets = cls.ALIASES.get(key, (key,))
        lows, highs = zip(*(cls.BOUNDS.get(t, GAIN_BOUNDS) for t in targets))
        return max(lows), min(highs)

    @classmethod
    def parameter_error(cls, key: str, value) -> str | None:
        """Why ``value`` is no valid value of parameter ``key`` (a known name), or None."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"law {cls.name}: parameter {key} = {value!r} must be a finite number"
        low, high = cls.bounds(key)
        if not low <= value <= high:
            return f"law {cls.name}: parameter {key} = {value!r} must be in [{low:g}, {high:g}]"
        return None

    def __init__(self, **parameters: float) -> None:
        values: dict[str, float] = {k: float(d) for k, (d, _) in self.PARAMETERS.items()}
        for key, value in parameters.items():
            targets = self.ALIASES.get(key, (key,))
            if any(t not in self.PARAMETERS for t in targets):
                allowed = sorted(set(self.PARAMETERS) | set(self.ALIASES))
                raise ValueError(
                    f"law {self.name}: unknown parameter {key!r} (allowed: {', '.join(allowed) or 'none'})"
                )
            reason = self.parameter_error(key, value)
            if reason:
                raise ValueError(reason)
            for t in targets:
                values[t] = float(value)
        self.parameters: Mapping[str, float] = values

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        """U_i in newtons for this step."""
        raise NotImplementedError

    @classmethod
    def vectorized(cls) -> bool:
        """Whether ``compute_batch`` is a NumPy kernel of this class's ``compute`` (see :func:`vectorizes`)."""
        return getattr(cls.compute_batch, "vectorizes", None) is cls.compute

    def compute_batch(self, y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
        """U (N, shape (n,)) of n substructures that share this law and its parameters.

        ``y``, ``ydot``: (n,) own measurements, m and m/s; ``neighbours``: their
        neighbours' measurements (:class:`NeighbourBatch`, rows in the order of
        ``y``); ``positions``: (n,) names or codes (:func:`position_codes`).
        Row i equals ``compute(Measurement(y[i], ydot[i]), <row i's neighbours>,
        positions[i])`` bit for bit. This generic form calls ``compute`` of this
        one instance once per row, in row order: a law with memory must be
        computed per substructure instead (:func:`lss_core.control.batch.batch_commands`
        does that for laws without a kernel).
        """
        y, ydot = batch_arrays(y, ydot, neighbours)
        codes = position_codes(positions, y.shape[0])
        ny, nyd, count = neighbours.y.tolist(), neighbours.ydot.tolist(), neighbours.count.tolist()
        out = np.empty(y.shape[0], dtype=np.float64)
        for i, (yi, ydi, c, code) in enumerate(zip(y.tolist(), ydot.tolist(), count, codes.tolist())):
            nbs = [Measurement(ny[i][k], nyd[i][k]) for k in range(c)]
            out[i] = float(self.compute(Measurement(yi, ydi), nbs, POSITIONS[code]))
        return out

    def _generic_batch(self, y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
        return ControlLaw.compute_batch(self, y, ydot, neighbours, positions)

    def same_as(self, other: ControlLaw) -> bool:
        """Same law with the same parameters (a switch to it changes nothing)."""
        return type(self) is type(other) and dict(self.parameters) == dict(other.parameters)


def positional(
    gains: Mapping[str, Mapping[str, float]], units: Mapping[str, str], what: str
) -> dict[str, tuple[float, str]]:
    """PARAMETERS of a position-dependent law: ``<position>.<gain>`` for every position."""
    return {
        f"{pos}.{g}": (float(v), f"{what} {g} on the {pos} substructure, {units[g]}")
        for pos in POSITIONS
        for g, v in gains[pos].items()
    }
