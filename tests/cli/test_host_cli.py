"""``lss host`` and the discovery options of ``lss run``/``lss host``: checked before anything starts."""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest
import yaml

from lss_cli import discovery
from lss_cli.host import check_name, default_name
from lss_cli.main import build_parser, main
from lss_cli.run_options import parse_deploy
from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.errors import InputError

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture()
def key(tmp_path):
    return RunKey.generate().write(tmp_path / "run.key")


def _refused(capsys, *argv) -> str:
    code = main(["host", *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.startswith("lss host: error: ") and len(err.splitlines()) == 1, err
    return err


def test_bad_substructures_a_missing_key_and_a_bad_peer_are_refused(capsys, key, tmp_path, monkeypatch):
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    assert "'5-3'" in _refused(capsys, "--substructures", "5-3", "--key", str(key))
    assert "--substructures" in _refused(capsys, "--substructures", "a-b", "--key", str(key))
    assert "--key" in _refused(capsys, "--substructures", "1-5")
    bad = tmp_path / "bad.key"
    bad.write_text("not hex\n")
    assert str(bad) in _refused(capsys, "--substructures", "1-5", "--key", str(bad))
    assert "'10.0.0.1;evil'" in _refused(capsys, "--substructures", "1-5", "--key", str(key), "--peer", "10.0.0.1;evil")
    assert "'9host'" in _refused(capsys, "--substructures", "1", "--key", str(key), "--name", "9host")
    err = _refused(capsys, "--substructures", "1", "--key", str(key), "--node-parameter-services", "set_parameters")
    assert "--node-parameter-services" in err and "'set_parameters'" in err


def test_print_shows_the_launch_file_the_key_and_the_discovery(capsys, key):
    argv = ["--substructures", "3-5", "--key", str(key), "--name", "controller_host_b", "--domain", "42"]
    assert main(["host", *argv, "--peer", "10.1.2.3", "--peer", "lab-pc.local", "--print"]) == 0
    out = capsys.readouterr().out
    assert "controller_host.launch.yaml" in out and "substructures:=3-5" in out and "name:=controller_host_b" in out
    assert "ROS_STATIC_PEERS='10.1.2.3;lab-pc.local'" in out
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'" in out and "ROS_DOMAIN_ID='42'" in out
    assert f"{KEY_FILE_ENV}='{key.resolve()}'" in out
    assert "node_parameter_services:=get_parameters" in out.split()


def test_hosted_nodes_serve_list_parameters_when_asked(capsys, key):
    argv = ["--substructures", "1", "--key", str(key), "--print"]
    assert main(["host", *argv, "--node-parameter-services", "list_parameters,get_parameters"]) == 0
    assert "node_parameter_services:=get_parameters,list_parameters" in capsys.readouterr().out.split()


def test_the_key_is_found_as_every_command_that_talks_to_a_run_finds_it(capsys, key, monkeypatch):
    """``--key DIR`` reads DIR/run.key (lss run's output directory), as lss control and lss controller switch do."""
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    assert main(["host", "--substructures", "1", "--key", str(key.parent), "--print"]) == 0
    assert f"{KEY_FILE_ENV}='{key.resolve()}'" in capsys.readouterr().out
    monkeypatch.setenv(KEY_FILE_ENV, str(key))
    assert main(["host", "--substructures", "1", "--print"]) == 0
    assert f"{KEY_FILE_ENV}='{key.resolve()}'" in capsys.readouterr().out


def test_the_host_launch_file_starts_the_controller_host_node(capsys):
    launch = REPO / "msgs_config" / "launch" / "controller_host.launch.yaml"
    assert main(["launch", str(launch), "substructures:=1,3,5-7", "name:=controller_host_x", "--print"]) == 0
    out = capsys.readouterr().out
    assert "controller_nodes" in out and "controller_host" in out
    assert "__node:=controller_host_x" in out and "__ns:=/lss" in out
    assert "substructures:=" in out and "1,3,5-7" in out and "exit_when_run_ends:=true" in out
    assert "node_parameter_services:=get_parameters" in out


def test_default_names_are_node_names():
    assert default_name("lab-pc-2.example.org") == "controller_host_lab_pc_2"
    assert check_name(default_name("x")) == "controller_host_x"
    with pytest.raises(InputError):
        check_name("a-b")


def test_discovery_options_set_jazzys_variables():
    parser = build_parser()
    args = parser.parse_args(["run", "--discovery", "subnet", "--peer", "10.0.0.2"])
    assert discovery.discovery_environment(args) == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "ROS_STATIC_PEERS": "10.0.0.2",
    }
    args = parser.parse_args(["run"])
    assert discovery.discovery_environment(args) == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "ROS_STATIC_PEERS": "",
    }
    assert parse_deploy("external").text() == "external"


def test_the_compose_file_runs_the_commands_the_tests_run():
    """docker/compose.yaml cannot be run here (no engine): its commands must at least parse as lss's own,
    and each side's static peer must be the other container's address."""
    compose = yaml.safe_load((REPO / "docker" / "compose.yaml").read_text())
    services = compose["services"]
    addr = {name: s["networks"]["lssnet"]["ipv4_address"] for name, s in services.items()}
    parser = build_parser()
    parsed = {}
    for name, s in services.items():
        words = shlex.split(s["command"])
        if words[0] == "bash":  # bash -c 'wait for the key; exec ros2 run ...'
            words = shlex.split(words[2].split("exec", 1)[1])
        assert words[:3] == ["ros2", "run", "lss_tools"] and words[3] == "lss", words
        parsed[name] = parser.parse_args(words[4:])
    run, host = parsed["plant"], parsed["controllers"]
    assert run.command == "run" and run.deploy.text() == "external" and host.command == "host"
    assert run.key == host.key  # the key in the shared volume
    assert run.peer == [addr["controllers"]] and host.peer == [addr["plant"]]
    assert services["plant"]["environment"] == services["controllers"]["environment"]  # one domain
