"""Which controller host serves which substructures (ROS-free).

``lss run --deploy hosts:K`` spreads substructures 1..N over K hosts in
contiguous ranges, so that most neighbour traffic (i reads i-1 and i+1)
stays inside one host; a host's ``substructures`` parameter (and
``lss host --substructures``) is a set of ranges such as ``1-5`` or
``1,3,5-7``.
"""

from __future__ import annotations


def contiguous_ranges(n: int, k: int) -> list[tuple[int, int]]:
    """Split 1..n into k contiguous, non-empty ranges (lo, hi) whose sizes differ by at most one.

    Raises ValueError unless 1 <= k <= n.
    """
    if n < 1 or not 1 <= k <= n:
        raise ValueError(f"cannot spread {n} substructures over {k} hosts (1 <= hosts <= substructures)")
    base, extra = divmod(n, k)
    out, lo = [], 1
    for h in range(k):
        size = base + (1 if h < extra else 0)
        out.append((lo, lo + size - 1))
        lo += size
    return out


def format_ranges(indices) -> str:
    """``{1, 2, 3, 5}`` -> ``'1-3,5'`` (the form :func:`parse_substructures` reads)."""
    out, run = [], []
    for i in sorted(set(indices)):
        if run and i == run[-1] + 1:
            run.append(i)
            continue
        if run:
            out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else str(run[0]))
        run = [i]
    if run:
        out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else str(run[0]))
    return ",".join(out)


def parse_substructures(text: str) -> frozenset[int]:
    """``'1-5'``, ``'10-18'`` or ``'1,3,5-7'`` -> the set of 1-based indices; '' -> empty (any).

    Raises ValueError naming the text on anything else (a bad number, a reversed range, an index < 1).
    """
    text = str(text).strip()
    if not text:
        return frozenset()
    out: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
            else:
                lo = hi = int(part)
        except ValueError:
            raise ValueError(f"substructures = {text!r}: {part!r} is not N or A-B") from None
        if lo < 1 or hi < lo:
            raise ValueError(f"substructures = {text!r}: {part!r} must be indices >= 1, low to high")
        out.update(range(lo, hi + 1))
    return frozenset(out)
