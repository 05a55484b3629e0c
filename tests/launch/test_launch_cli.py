"""``lss launch``: --print, --show-args, PKG FILE lookup, argument overrides and error reporting."""

from __future__ import annotations

import shlex

import pytest

from lss_cli.main import main

DEMO = """\
    launch:
    - arg: {name: robot, description: 'robot name'}
    - arg: {name: rate, default: '10', description: "publish rate\\nin Hz"}
    - arg: {name: mode, default: sim, choice: [{value: sim}, {value: real}]}
    - group:
        if: "$(eval \\"'$(var mode)' == 'sim'\\")"
        children:
        - arg: {name: hidden, default: 'h'}
    - node:
        pkg: fakepkg
        exec: fake_node
        name: $(var robot)
        param: [{name: rate, value: $(var rate)}]
        respawn: true
        respawn_delay: 0.5
        on_exit: shutdown
    """


def test_print_shows_resolved_command_lines(world, capsys):
    path = world.write("demo.launch.yaml", DEMO)
    assert main(["launch", str(path), "robot:=r2", "rate:=20", "--print"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (
        f"# [fake_node-1] node fakepkg/fake_node, respawn (delay 0.5 s), on_exit: shutdown  ({path}: launch[4].node)"
    )
    assert shlex.split(lines[1]) == [str(world.bin / "fake_node"), "--ros-args", "-r", "__node:=r2", "-p", "rate:=20"]
    assert len(lines) == 2


def test_show_args(world, capsys):
    path = world.write("demo.launch.yaml", DEMO)
    assert main(["launch", str(path), "--show-args"]) == 0  # no robot:= needed to list the arguments
    assert capsys.readouterr().out == (
        "Arguments (pass arguments as '<name>:=<value>'):\n"
        "\n    'robot':\n        robot name\n"
        "\n    'rate':\n        publish rate\n        in Hz\n        (default: '10')\n"
        "\n    'mode':\n        no description given. Valid choices are: ['sim', 'real']\n        (default: 'sim')\n"
        "\n    'hidden':\n        no description given\n        (default: 'h')\n        (declared under a condition)\n"
    )


def test_package_and_file_lookup(world, capsys):
    (world.prefix / "share" / "fakepkg" / "launch" / "one.launch.yaml").write_text(
        "launch:\n- node: {pkg: fakepkg, exec: other_node}\n"
    )
    assert main(["launch", "fakepkg", "one.launch.yaml", "--print"]) == 0
    assert str(world.bin / "other_node") + " --ros-args" in capsys.readouterr().out
    assert main(["launch", "fakepkg", "two.launch.yaml"]) == 2
    err = capsys.readouterr().err
    assert "no launch file 'two.launch.yaml' in package 'fakepkg'; tried " in err
    assert str(world.prefix / "share" / "fakepkg" / "launch" / "two.launch.yaml") in err
    assert main(["launch", "nopkg_xyz", "x.launch.yaml"]) == 2
    assert "package 'nopkg_xyz' not found" in capsys.readouterr().err


def test_errors_exit_2_with_file_field_value(world, capsys):
    path = world.write("bad.launch.yaml", "launch:\n- node: {pkg: fakepkg, exec: fake_node, nmae: x}\n")
    assert main(["launch", str(path), "--print"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"lss launch: error: {path}: launch[0].node.nmae = 'x': unknown attribute of node (allowed: ")
    path = world.write("demo.launch.yaml", DEMO)
    assert main(["launch", str(path), "--print"]) == 2
    assert (
        f"lss launch: error: {path}: launch[0].arg.name = 'robot': required launch argument not provided "
        "(pass robot:=VALUE)"
    ) in capsys.readouterr().err
    assert main(["launch", str(path), "robot=r1"]) == 2
    assert "command line: arguments = 'robot=r1': expected NAME:=VALUE" in capsys.readouterr().err
    assert main(["launch", str(world.root / "none.launch.yaml")]) == 2
    assert "no such launch file" in capsys.readouterr().err


def test_undeclared_argument_warns(world, capsys):
    path = world.write("demo.launch.yaml", DEMO)
    assert main(["launch", str(path), "robot:=r", "typo_rate:=5", "sigterm_timeout:=1", "--print"]) == 0
    err = capsys.readouterr().err
    assert "argument 'typo_rate' is not declared by any arg of the launch file" in err
    assert "sigterm_timeout" not in err


def test_options_may_follow_the_file_and_arguments(world, capsys):
    path = world.write("demo.launch.yaml", DEMO)
    assert main(["launch", str(path), "--print", "robot:=r2", "rate:=20"]) == 0
    before = capsys.readouterr().out
    assert main(["launch", str(path), "robot:=r2", "rate:=20", "-p"]) == 0
    assert capsys.readouterr().out == before
    assert "__node:=r2" in before
    assert main(["launch", str(path), "-s"]) == 0
    assert "'robot':" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["launch", str(path), "--frobnicate"])
    assert exc.value.code == 2
    assert "unrecognized option: --frobnicate" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["launch", "--print"])
    assert exc.value.code == 2
