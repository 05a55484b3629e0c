"""Contiguous host ranges cover 1..N once, and the range syntax reads what it writes."""

import pytest

from lss_core.lockstep.host_ranges import contiguous_ranges, format_ranges, parse_substructures


@pytest.mark.parametrize("n, k", [(1, 1), (18, 2), (18, 4), (100, 2), (7, 7), (10, 3)])
def test_ranges_cover_every_substructure_once_and_differ_by_at_most_one(n, k):
    ranges = contiguous_ranges(n, k)
    covered = [i for lo, hi in ranges for i in range(lo, hi + 1)]
    assert covered == list(range(1, n + 1)) and len(ranges) == k
    sizes = [hi - lo + 1 for lo, hi in ranges]
    assert max(sizes) - min(sizes) <= 1


def test_hosts_cannot_outnumber_substructures():
    with pytest.raises(ValueError, match="3 substructures over 4 hosts"):
        contiguous_ranges(3, 4)
    with pytest.raises(ValueError):
        contiguous_ranges(3, 0)


def test_the_range_syntax():
    assert parse_substructures("1-5") == set(range(1, 6))
    assert parse_substructures(" 1,3, 5-7 ") == {1, 3, 5, 6, 7}
    assert parse_substructures("") == set()
    assert format_ranges({1, 2, 3, 5, 7, 8}) == "1-3,5,7-8"
    assert parse_substructures(format_ranges({4, 9, 10, 11})) == {4, 9, 10, 11}


@pytest.mark.parametrize("text", ["0-3", "5-2", "a", "1-", "1,,2", "-3"])
def test_a_bad_range_names_the_text(text):
    with pytest.raises(ValueError, match="substructures = "):
        parse_substructures(text)
