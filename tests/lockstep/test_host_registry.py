"""Announced controller hosts and the substructures they serve (lss_core.lockstep.host_registry)."""

import pytest

from lss_core.lockstep.host_registry import HostRegistry


def test_every_substructure_goes_to_the_first_host_that_announces_it():
    reg = HostRegistry(10)
    a = reg.announce("/lss/controller_host_a", range(1, 6), incarnation=7)
    assert a.assigned == [1, 2, 3, 4, 5] and not a.taken and not a.restarted
    assert reg.unserved() == [6, 7, 8, 9, 10]
    b = reg.announce("/lss/controller_host_b", range(5, 13), incarnation=8)
    assert b.assigned == [6, 7, 8, 9, 10]  # 11 and 12 are beyond the plan
    assert b.taken == [(5, "/lss/controller_host_a")]
    assert reg.unserved() == []
    assert reg.host_of(5) == "/lss/controller_host_a" and reg.host_of(6) == "/lss/controller_host_b"
    assert reg.hosts() == {"/lss/controller_host_a": [1, 2, 3, 4, 5], "/lss/controller_host_b": [6, 7, 8, 9, 10]}


def test_an_empty_set_serves_whatever_nobody_else_does():
    reg = HostRegistry(4)
    reg.announce("a", {2}, 1)
    any_host = reg.announce("b", (), 2)
    assert any_host.assigned == [1, 3, 4] and any_host.taken == []
    assert reg.unserved() == []


def test_the_same_announcement_again_changes_nothing_and_a_new_incarnation_reloads():
    reg = HostRegistry(3)
    reg.announce("a", {1, 2}, 5)
    again = reg.announce("a", {1, 2}, 5)
    assert again.repeated and again.assigned == []
    restarted = reg.announce("a", {1, 2}, 6)
    assert restarted.restarted and restarted.assigned == [1, 2]
    assert reg.unserved() == [3]


def test_a_run_needs_a_substructure():
    with pytest.raises(ValueError, match="at least one"):
        HostRegistry(0)
