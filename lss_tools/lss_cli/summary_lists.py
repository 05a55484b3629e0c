"""Per-substructure lists in the printed summaries of ``lss run`` and ``lss simulate``, readable at any N.

Up to :data:`LIST_MAX` values a list is printed in full, as it always was. Above it a line
of 1000 numbers says nothing to a reader, so the line condenses it: the count, the range,
the spacing of evenly spaced start times, the median and the slowest stages to settle,
and which substructures never settled as ranges of numbers (``S4-S9, S1000``). The
files (``summary.json``, the ``.npz``) keep every value; the condensed line says where.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from itertools import pairwise

#: Longest list printed value by value; longer ones are condensed.
LIST_MAX = 20
#: How many of the slowest-to-settle stages a condensed settling line names.
SLOWEST_SHOWN = 3


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def index_ranges(indices: Iterable[int], prefix: str = "") -> str:
    """``[1, 2, 3, 7, 9, 10]`` -> ``"1-3, 7, 9-10"`` (sorted, duplicates dropped); ``prefix`` before each."""
    values = sorted({int(i) for i in indices})
    parts = []
    i = 0
    while i < len(values):
        j = i
        while j + 1 < len(values) and values[j + 1] == values[j] + 1:
            j += 1
        first, last = values[i], values[j]
        parts.append(f"{prefix}{first}" if first == last else f"{prefix}{first}-{prefix}{last}")
        i = j + 1
    return ", ".join(parts)


def _spacing(starts: Sequence[float]) -> float | None:
    """The common interval of evenly spaced times (s), None if they are not evenly spaced."""
    if len(starts) < 2:
        return None
    gaps = [b - a for a, b in pairwise(starts)]
    mean = (starts[-1] - starts[0]) / (len(starts) - 1)
    tol = 1e-9 * max(abs(starts[-1]), 1.0)
    return mean if all(abs(g - mean) <= tol for g in gaps) else None


def start_times_text(starts: Sequence, where: str = "summary.json") -> str:
    """The stage start times (s): every value up to :data:`LIST_MAX`, else count, range and spacing."""
    values = [None if _missing(s) else float(s) for s in starts]
    if len(values) <= LIST_MAX:
        return ", ".join("-" if v is None else f"{v:g}" for v in values)
    known = [v for v in values if v is not None]
    n = len(values)
    if not known:
        return f"{n} stages, none recorded"
    lo, hi = min(known), max(known)
    if hi == lo:
        text = f"all {n} at t = {lo:g}"
    else:
        step = _spacing(known) if len(known) == n else None
        text = f"{n} stages from {lo:g} to {hi:g}"
        if step is not None:
            text += f", one every {step:.6g} s"
        else:
            gaps = [b - a for a, b in pairwise(known)]
            text += f", {min(gaps):.6g} .. {max(gaps):.6g} s apart"
        at_zero = sum(1 for v in known if v == 0.0)
        if at_zero > 1:
            text += f" ({at_zero} at t = 0)"
    missing = [i + 1 for i, v in enumerate(values) if v is None]
    if missing:
        text += f"; not recorded: {index_ranges(missing, 'S')}"
    return f"{text}; every value in {where}"


def settling_times_text(settling: Sequence, where: str = "summary.json", rule: bool = True) -> str:
    """The settling times (s from each stage's start): every value up to :data:`LIST_MAX`, else
    count, range, median, the :data:`SLOWEST_SHOWN` slowest stages and the stages that never settled.

    ``rule``: whether the run had a stage-end rule (without one no stage is ever said to settle).
    """
    values = [None if _missing(s) else float(s) for s in settling]
    if len(values) <= LIST_MAX:
        return ", ".join("-" if v is None else f"{v:.2f}" for v in values)
    n = len(values)
    if not rule:
        return f"not measured (no stage_end rule), {n} stages"
    settled = sorted(((v, i + 1) for i, v in enumerate(values) if v is not None), key=lambda p: (-p[0], p[1]))
    unsettled = [i + 1 for i, v in enumerate(values) if v is None]
    if not settled:
        return f"none of the {n} stages settled"
    times = sorted(v for v, _ in settled)
    m = len(times)
    median = times[m // 2] if m % 2 else 0.5 * (times[m // 2 - 1] + times[m // 2])
    slowest = ", ".join(f"S{i} {v:.2f}" for v, i in settled[:SLOWEST_SHOWN])
    text = f"{m} of {n} stages settled, {times[0]:.2f} .. {times[-1]:.2f} (median {median:.2f}); slowest: {slowest}"
    if unsettled:
        text += f"; not settled: {index_ranges(unsettled, 'S')}"
    return f"{text}; every value in {where}"


def lost_events_text(lost_events: dict) -> str:
    """``{3: 1, 4: 1, 9: 2}`` -> ``"3: lost 1x, 4: lost 1x, 9: lost 2x"``, or above :data:`LIST_MAX`
    controllers grouped by count: ``"3-4: lost 1x each, 9: lost 2x"``."""
    items = sorted((int(k), int(v)) for k, v in lost_events.items())
    if len(items) <= LIST_MAX:
        return ", ".join(f"{i}: lost {n}x" for i, n in items)
    by_count: dict[int, list] = {}
    for i, n in items:
        by_count.setdefault(n, []).append(i)
    return "; ".join(
        f"{index_ranges(ids)}: lost {n}x" + (" each" if len(ids) > 1 else "") for n, ids in sorted(by_count.items())
    )


def numbers_text(indices: Iterable[int]) -> str:
    """Substructure numbers in full up to :data:`LIST_MAX`, as ranges above (``1-500, 702``)."""
    values = sorted({int(i) for i in indices})
    if len(values) <= LIST_MAX:
        return ", ".join(map(str, values))
    return f"{index_ranges(values)} ({len(values)} in all)"
