"""lss_core.deployments: the registered deployments and their decisions, without ROS."""

from __future__ import annotations

import pytest

from lss_core import defaults
from lss_core.deployments.base import HOST_KINDS, PLACEMENTS, ControllerHost, Deployment
from lss_core.deployments.registry import (
    builtin_deployments,
    deployment,
    deployment_class,
    offered_deployments,
    parse_deployment,
)


def test_every_module_of_the_package_is_a_registered_deployment():
    assert set(builtin_deployments()) == {"process", "composed", "hosts", "external", "none"}
    for name, cls in builtin_deployments().items():
        assert cls.name == name and cls.placement in PLACEMENTS and cls.description and cls.syntax


def test_lss_run_offers_the_default_first_and_not_the_test_deployment():
    assert [cls.syntax for cls in offered_deployments()] == ["process", "composed", "hosts:K", "external"]
    assert offered_deployments()[0].name == defaults.DEPLOYMENT


@pytest.mark.parametrize(
    "text, name, hosts, again",
    [
        ("process", "process", 0, "process"),
        ("composed", "composed", 0, "composed"),
        ("hosts", "hosts", defaults.HOSTS, f"hosts:{defaults.HOSTS}"),
        ("hosts:5", "hosts", 5, "hosts:5"),
        ("external", "external", 0, "external"),
    ],
)
def test_a_deployment_parses_and_writes_itself_back(text, name, hosts, again):
    d = parse_deployment(text)
    assert (d.name, d.hosts, d.text()) == (name, hosts, again)
    assert parse_deployment(d.text()) == d
    assert deployment(d.name, d.hosts) == d  # the manager's deploy and hosts parameters


@pytest.mark.parametrize("text", ["hosts:0", "hosts:-1", "hosts:x", "process:2", "composed:1", "nothing", ""])
def test_a_bad_deployment_is_a_value_error_naming_what_is_wrong(text):
    with pytest.raises(ValueError) as exc:
        parse_deployment(text)
    assert "hosts:K" in str(exc.value) or "takes no" in str(exc.value) or "not registered" in str(exc.value)


def test_the_controller_processes_each_deployment_runs_on_this_machine():
    n = 18
    assert parse_deployment("process").controller_processes(n) == n
    assert parse_deployment("hosts:3").controller_processes(n) == 3
    assert parse_deployment("hosts:30").controller_processes(n) == n  # never more hosts than substructures
    assert parse_deployment("composed").controller_processes(n) == 0
    assert parse_deployment("external").controller_processes(n) == 0  # started by the user, maybe elsewhere


def test_the_hosts_a_deployment_knows_before_the_run():
    assert parse_deployment("process").controller_hosts(5) == []
    assert parse_deployment("composed").controller_hosts(5) == [ControllerHost(0, "container", (1, 2, 3, 4, 5))]
    assert parse_deployment("hosts:2").controller_hosts(5) == [
        ControllerHost(1, "started", (1, 2, 3)),
        ControllerHost(2, "started", (4, 5)),
    ]
    assert parse_deployment("hosts:4").controller_hosts(2) == [
        ControllerHost(1, "started", (1,)),
        ControllerHost(2, "started", (2,)),
    ]
    assert parse_deployment("external").controller_hosts(5) == []  # they announce themselves
    for text in ("composed", "hosts:3"):
        for host in parse_deployment(text).controller_hosts(7):
            assert host.kind in HOST_KINDS


def test_what_the_node_layer_reads_of_each_deployment():
    process, composed, hosts, external = (parse_deployment(t) for t in ("process", "composed", "hosts", "external"))
    assert process.plant_reads_control_topics and not any(
        d.plant_reads_control_topics for d in (composed, hosts, external)
    )
    assert hosts.batches_commands and external.batches_commands
    assert not process.batches_commands and not composed.batches_commands
    assert external.discovers_hosts and not hosts.discovers_hosts
    assert composed.launch_file == "lss_run_composed.launch.yaml"
    assert {process.launch_file, hosts.launch_file, external.launch_file} == {"lss_run.launch.yaml"}
    assert deployment_class("none").placement == "none" and not deployment_class("none").offered


def test_only_external_tells_the_user_what_to_start():
    assert parse_deployment("process").startup_notice(5, "k", 0, "localhost", 30.0) is None
    text = parse_deployment("external").startup_notice(5, "/tmp/run.key", 7, "subnet", 12.0)
    assert "12 s" in text and "1-5" in text and "--key /tmp/run.key" in text and "domain 7" in text


def test_a_deployment_subclass_defines_what_a_new_one_must():
    class Quad(Deployment):
        name = "quad"
        syntax = "quad"
        description = "four hosts"
        placement = "host"

        def controller_hosts(self, n):
            return parse_deployment("hosts:4").controller_hosts(n)

    assert Quad().text() == "quad" and len(Quad().controller_hosts(8)) == 4
    with pytest.raises(ValueError):
        Quad.from_text("2")


def test_a_deployment_of_another_package_registers_through_its_entry_point(monkeypatch):
    from lss_core.deployments import registry

    class Pairs(Deployment):
        name = "pairs"
        syntax = "pairs"
        description = "two substructures per started host"
        placement = "host"
        batches_commands = True

        def controller_hosts(self, n):
            return parse_deployment(f"hosts:{(n + 1) // 2}").controller_hosts(n)

    class EntryPoint:
        name = "pairs"

        def load(self):
            return Pairs

    monkeypatch.setattr(registry, "entry_points", lambda group: [EntryPoint()] if group == "lss.deployments" else [])
    assert "pairs" in registry.registered_deployments()
    assert "pairs" in [cls.name for cls in offered_deployments()]
    d = parse_deployment("pairs")
    assert d.text() == "pairs" and [h.substructures for h in d.controller_hosts(5)] == [(1, 2), (3, 4), (5,)]
    assert deployment("pairs", 7) == d  # it takes no K: the manager's hosts parameter is ignored
