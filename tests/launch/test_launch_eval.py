"""``$(eval)``: the whole expression is checked before anything runs, and results are bounded."""

from __future__ import annotations

import time

import pytest

from lss_launch.substitutions import SubstitutionError, safe_eval


@pytest.mark.parametrize(
    "expression",
    [
        "1 if True else __import__('os').system('true')",  # a branch never taken
        "False and __import__('os')",  # short-circuited
        "True or open('x')",
        "(1, 2) if 1 else (lambda: 1)",
        "2 if 1 < 2 else [x for x in (1,)]",
        "0 and (1).real",
        "1 if 1 else 3 @ 4",
    ],
)
def test_unreached_parts_are_checked_too(expression):
    with pytest.raises(SubstitutionError, match=r"not allowed|unknown name"):
        safe_eval(expression)


@pytest.mark.parametrize(
    "expression, reason",
    [
        ("((9**999)**999)**999", "power too large"),
        ("'a'*10**9", "repetition too long"),
        ("10**9*[0]", "repetition too long"),
        ("(1,)*10**7", "repetition too long"),
        # Nested repetition shares references, so it is cheap to build, but str() prints every item:
        ("[[[1]*1000]*1000]*1000", "repetition too long"),
        ("[['a'*1000]*1000]*2", "repetition too long"),
        ("[[0]*999999] + [[0]*999999]", "too long"),
    ],
)
def test_huge_results_are_refused_at_once(expression, reason):
    start = time.monotonic()
    with pytest.raises(SubstitutionError, match=reason):
        safe_eval(expression)
    assert time.monotonic() - start < 1.0


def test_the_subset_still_evaluates():
    assert safe_eval("1 if True else 2") == 1
    assert safe_eval("False and 1/0") is False  # still short-circuits at run time
    assert safe_eval("9**999 > 0") is True
    assert safe_eval("'ab'*3") == "ababab"
    assert safe_eval("[[0]*3]*2") == [[0, 0, 0], [0, 0, 0]]
    assert safe_eval("[[0]*900]*900") == [[0] * 900] * 900  # 810,000 items: under the bound
    assert safe_eval("sqrt(16) + math.floor(2.5)") == 6.0
