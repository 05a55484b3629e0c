"""Parsing and resolution of YAML launch files.

Expected command lines are written by hand from launch_ros's conventions for a Node:
``EXE [args] [--ros-args ros_args] --ros-args [-r __node:=NAME] [-r __ns:=NS]
[--params-file F | -p NAME:=YAML]... [-r FROM:=TO]...`` (``--ros-args`` is always there;
the namespace is made absolute and relative ones go below a pushed namespace).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from lss_launch import executables, launch_file
from lss_launch.launch_file import LaunchFileError
from lss_launch.substitutions import Subst, SubstitutionError, Text, parse, safe_eval, split_command_line

REPO = Path(__file__).resolve().parents[2]


def cmds(world, text, name="t.launch.yaml", args=None, environ=None):
    path = world.write(name, text)
    env = dict(os.environ if environ is None else environ)
    res = launch_file.resolve(path, args or {}, environ=env)
    return [p.cmd for p in res.processes], res


def exe(world, name="fake_node"):
    return str(world.bin / name)


# ----------------------------------------------------------------------------- node command lines


def test_minimal_node_always_gets_ros_args(world):
    out, res = cmds(
        world,
        """\
        launch:
        - node: {pkg: fakepkg, exec: fake_node}
        """,
    )
    assert out == [[exe(world), "--ros-args"]]
    p = res.processes[0]
    assert (p.label, p.kind, p.package, p.executable, p.node_name, p.namespace) == (
        "fake_node",
        "node",
        "fakepkg",
        "fake_node",
        None,
        None,
    )


def test_node_name_namespace_args_params_remaps(world):
    pfile = world.write("params.yaml", "/**:\n  ros__parameters: {a: 1}\n")
    out, _ = cmds(
        world,
        f"""\
        launch:
        - node:
            pkg: fakepkg
            exec: fake_node
            name: plant
            namespace: sim
            args: "--plan c5 -v 'two words'"
            ros_args: "--log-level debug"
            param:
            - {{name: steps, value: 5}}
            - {{name: h, value: 0.01}}
            - {{from: {pfile}}}
            - {{name: enabled, value: true}}
            - {{name: plan, value: c5}}
            - {{name: text_true, value: "true"}}
            - {{name: ids, value: [1, 2, 3]}}
            - {{name: mixed_numbers, value: [1, 2.5]}}
            - {{name: names, value: [a, "b c"]}}
            - {{name: empty, value: ""}}
            remap:
            - {{from: chatter, to: /chat}}
            - {{from: ~/out, to: out2}}
        """,
    )
    assert out == [
        [
            exe(world),
            "--plan",
            "c5",
            "-v",
            "two words",
            "--ros-args",
            "--log-level",
            "debug",
            "--ros-args",
            "-r",
            "__node:=plant",
            "-r",
            "__ns:=/sim",
            "-p",
            "steps:=5",
            "-p",
            "h:=0.01",
            "--params-file",
            str(pfile),
            "-p",
            "enabled:=true",
            "-p",
            "plan:=c5",
            "-p",
            "text_true:='true'",
            "-p",
            "ids:=[1, 2, 3]",
            "-p",
            "mixed_numbers:=[1.0, 2.5]",
            "-p",
            "names:=[a, b c]",
            "-p",
            "empty:=''",
            "-r",
            "chatter:=/chat",
            "-r",
            "~/out:=out2",
        ]
    ]


def test_substituted_param_values_are_read_as_yaml(world):
    out, _ = cmds(
        world,
        """\
        launch:
        - arg: {name: n, default: '7'}
        - arg: {name: word, default: 'abc'}
        - arg: {name: flag, default: 'True'}
        - arg: {name: lst, default: '[1, 2]'}
        - node:
            pkg: fakepkg
            exec: fake_node
            param:
            - {name: n, value: $(var n)}
            - {name: word, value: $(var word)}
            - {name: flag, value: $(var flag)}
            - {name: lst, value: $(var lst)}
            - {name: joined, value: "x$(var n)"}
            - name: gains
              param:
              - {name: kp, value: 1.5}
              - {name: kd, value: $(var n)}
        """,
    )
    assert out[0][1:] == [
        "--ros-args",
        "-p",
        "n:=7",
        "-p",
        "word:=abc",
        "-p",
        "flag:=true",
        "-p",
        "lst:=[1, 2]",
        "-p",
        "joined:=x7",
        "-p",
        "gains.kp:=1.5",
        "-p",
        "gains.kd:=7",
    ]


def test_a_substitution_that_gives_nothing_is_the_empty_string(world):
    # launch_ros (ros2/launch_ros#300) passes '' for an empty result instead of failing on YAML's None.
    out, _ = cmds(
        world,
        """\
        launch:
        - arg: {name: empty, default: ''}
        - node:
            pkg: fakepkg
            exec: fake_node
            param:
            - {name: watchers, value: $(var empty)}
        """,
    )
    assert out[0][1:] == ["--ros-args", "-p", "watchers:=''"]


def test_pushed_namespaces_and_groups(world):
    out, res = cmds(
        world,
        """\
        launch:
        - node: {pkg: fakepkg, exec: fake_node, name: a}
        - group:
            children:
            - push-ros-namespace: {namespace: g}
            - node: {pkg: fakepkg, exec: fake_node, name: b}
            - node: {pkg: fakepkg, exec: fake_node, name: c, namespace: inner}
            - node: {pkg: fakepkg, exec: fake_node, name: d, namespace: /abs}
            - group:
                children:
                - push-ros-namespace: {namespace: h/}
                - node: {pkg: fakepkg, exec: fake_node, name: e}
        - node: {pkg: fakepkg, exec: fake_node, name: f}
        - push-ros-namespace: {namespace: /top}
        - node: {pkg: fakepkg, exec: fake_node, name: g, namespace: x}
        - node: {pkg: fakepkg, exec: fake_node, name: h, namespace: /}
        """,
    )
    ros = [c[c.index("--ros-args") :] for c in out]
    assert ros == [
        ["--ros-args", "-r", "__node:=a"],
        ["--ros-args", "-r", "__node:=b", "-r", "__ns:=/g"],
        ["--ros-args", "-r", "__node:=c", "-r", "__ns:=/g/inner"],
        ["--ros-args", "-r", "__node:=d", "-r", "__ns:=/abs"],
        ["--ros-args", "-r", "__node:=e", "-r", "__ns:=/g/h"],
        ["--ros-args", "-r", "__node:=f"],  # the group popped /g
        ["--ros-args", "-r", "__node:=g", "-r", "__ns:=/top/x"],  # a top-level push persists
        ["--ros-args", "-r", "__node:=h", "-r", "__ns:=/"],
    ]
    assert [p.namespace for p in res.processes][:3] == [None, "/g", "/g/inner"]


def test_group_scoping_of_let_and_keep(world):
    out, _ = cmds(
        world,
        """\
        launch:
        - let: {name: v, value: outer}
        - let: {name: w, value: W}
        - group:
            children:
            - let: {name: v, value: inner}
            - node: {pkg: fakepkg, exec: fake_node, args: "$(var v)"}
        - node: {pkg: fakepkg, exec: fake_node, args: "$(var v)"}
        - group:
            scoped: false
            children:
            - let: {name: v, value: leaked}
        - node: {pkg: fakepkg, exec: fake_node, args: "$(var v)"}
        - group:
            forwarding: false
            keep: [{name: k, value: "$(var w)"}]
            children:
            - node: {pkg: fakepkg, exec: fake_node, args: "$(var k) $(var v novalue)"}
        """,
    )
    assert [c[1:-1] for c in out] == [["inner"], ["outer"], ["leaked"], ["W", "novalue"]]


def test_substitutions_env_dirname_filename_eval_find_pkg_share(world):
    environ = dict(os.environ, LSS_TEST_VALUE="from env")
    environ.pop("LSS_TEST_UNSET", None)
    out, _ = cmds(
        world,
        """\
        launch:
        - arg: {name: mode, default: sim}
        - node:
            pkg: fakepkg
            exec: fake_node
            args: >-
              $(env LSS_TEST_VALUE) $(env LSS_TEST_UNSET fallback) $(dirname) $(filename)
              $(eval 2*3+1) $(eval "'$(var mode)' == 'sim'") $(eval "sqrt(16)") $(find-pkg-share fakepkg)/cfg
              $(find-pkg-share sim_node) \\$(var mode) a$(var mode)b
        """,
        environ=environ,
    )
    d = str(world.root)
    assert out[0][1:-1] == [
        "from env",
        "fallback",
        d,
        os.path.join(d, "t.launch.yaml"),
        "7",
        "True",
        "4.0",
        str(world.prefix / "share" / "fakepkg") + "/cfg",
        str(REPO / "sim_node"),
        "$(var",
        "mode)",
        "asimb",
    ]


def test_conditions_if_unless(world):
    out, _ = cmds(
        world,
        """\
        launch:
        - arg: {name: use_b, default: 'false'}
        - node: {pkg: fakepkg, exec: fake_node, name: a, if: 'true'}
        - node: {pkg: fakepkg, exec: fake_node, name: b, if: $(var use_b)}
        - node: {pkg: fakepkg, exec: fake_node, name: c, unless: $(var use_b)}
        - node: {pkg: fakepkg, exec: fake_node, name: d, if: "$(eval \\"'$(var use_b)' == 'true' or 1 > 2\\")"}
        - group:
            if: '0'
            children:
            - node: {pkg: fakepkg, exec: fake_node, name: e}
        """,
        args={"use_b": "False"},
    )
    assert [c[-1] for c in out] == ["__node:=a", "__node:=c"]
    out, _ = cmds(world, (world.root / "t.launch.yaml").read_text(), name="t2.launch.yaml", args={"use_b": "1"})
    assert [c[-1] for c in out] == ["__node:=a", "__node:=b"]


def test_arg_defaults_overrides_and_choices(world):
    text = """\
        launch:
        - arg: {name: plan, default: c5, description: 'the plan', choice: [{value: c5}, {value: v6}]}
        - arg: {name: robot}
        - let: {name: both, value: "$(var robot)-$(var plan)"}
        - node: {pkg: fakepkg, exec: fake_node, args: "$(var both)"}
        """
    out, res = cmds(world, text, args={"robot": "r1"})
    assert out[0][1] == "r1-c5"
    out, _ = cmds(world, text, args={"robot": "r2", "plan": "v6"})
    assert out[0][1] == "r2-v6"
    assert res.declared == {"plan", "robot"}
    with pytest.raises(LaunchFileError, match=r"launch\[0\]\.arg\.name = 'x6': launch argument 'plan' must be one of"):
        cmds(world, text, args={"robot": "r", "plan": "x6"})
    info = launch_file.load(world.root / "t.launch.yaml").arguments()
    assert [(a.name, a.default, a.description, a.choices) for a in info] == [
        ("plan", "c5", "the plan", ["c5", "v6"]),
        ("robot", None, None, None),
    ]


def test_missing_required_arg_names_file_field_value(world):
    with pytest.raises(LaunchFileError) as exc:
        cmds(
            world,
            """\
            launch:
            - arg: {name: robot, description: which robot}
            """,
        )
    e = exc.value
    assert (e.source, e.field, e.value) == (str(world.root / "t.launch.yaml"), "launch[0].arg.name", "robot")
    assert "required launch argument not provided (pass robot:=VALUE)" in str(e)


def test_include_with_args_and_dirname(world):
    sub = world.root / "sub"
    sub.mkdir()
    (sub / "inner.launch.yaml").write_text(
        "launch:\n"
        "- arg: {name: robot}\n"
        "- arg: {name: extra, default: 'x'}\n"
        "- node: {pkg: fakepkg, exec: fake_node, name: $(var robot), args: '$(dirname) $(var extra)'}\n"
    )
    out, res = cmds(
        world,
        """\
        launch:
        - arg: {name: who, default: r7}
        - include:
            file: $(dirname)/sub/inner.launch.yaml
            arg:
            - {name: robot, value: "$(var who)"}
            - {name: extra, value: "y-$(dirname)"}
        # like ros2 launch, include arguments are not scoped: they stay set after the include
        - node: {pkg: fakepkg, exec: other_node, args: "$(var robot) $(dirname)"}
        """,
    )
    # ros2 launch evaluates the include's arg values with the included file current: $(dirname) is sub/
    assert out == [
        [exe(world), str(sub), f"y-{sub}", "--ros-args", "-r", "__node:=r7"],
        [exe(world, "other_node"), "r7", str(world.root), "--ros-args"],
    ]
    assert res.declared == {"who", "robot", "extra"}


def test_include_missing_required_arg(world):
    (world.root / "inner.launch.yaml").write_text("launch:\n- arg: {name: robot}\n")
    with pytest.raises(LaunchFileError) as exc:
        cmds(
            world,
            """\
            launch:
            - include: {file: $(dirname)/inner.launch.yaml}
            """,
        )
    e = exc.value
    assert (e.source, e.field) == (str(world.root / "t.launch.yaml"), "launch[0].include.arg")
    assert "requires argument 'robot'" in str(e)


def test_executable_action_and_process_options(world):
    out, res = cmds(
        world,
        """\
        launch:
        - arg: {name: delay, default: '0.5'}
        - executable:
            cmd: "sleep $(var delay)"
            name: napper
            env: [{name: FOO, value: bar}]
            respawn: 'true'
            respawn_delay: 1.5
            on_exit: shutdown
        - group:
            children:
            - let: {name: sigterm_timeout, value: '0.25'}
            - node: {pkg: fakepkg, exec: fake_node, exec_name: custom, output: screen, cwd: $(dirname)}
        - node: {pkg: fakepkg, exec: fake_node}
        """,
        args={"sigkill_timeout": "2"},
    )
    assert out[0] == ["sleep", "0.5"]
    a, b, c = res.processes
    assert (a.label, a.env, a.respawn, a.respawn_delay, a.on_exit_shutdown, a.kind) == (
        "napper",
        {"FOO": "bar"},
        True,
        1.5,
        True,
        "executable",
    )
    assert (b.label, b.cwd, b.sigterm_timeout, b.sigkill_timeout) == ("custom", str(world.root), 0.25, 2.0)
    assert (c.label, c.sigterm_timeout, c.sigkill_timeout, c.respawn, c.on_exit_shutdown) == (
        "fake_node",
        5.0,
        2.0,
        False,
        False,
    )
    assert a.command_line() == "env FOO=bar sleep 0.5"


def test_python_entry_point_fallback(world):
    out, _ = cmds(
        world,
        """\
        launch:
        - node: {pkg: lss_tools, exec: lss, name: x}
        """,
    )
    assert out == [
        [
            sys.executable,
            "-c",
            "import sys; from lss_cli.main import main; sys.exit(main())",
            "--ros-args",
            "-r",
            "__node:=x",
        ]
    ]


def test_executables_lookup_order_and_errors(world, monkeypatch):
    first = world.root / "first"
    (first / "lib" / "fakepkg").mkdir(parents=True)
    shadow = first / "lib" / "fakepkg" / "fake_node"
    shadow.write_text("#!/bin/sh\n")
    shadow.chmod(0o755)
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{first}:{world.prefix}")
    assert executables.find_executable("fakepkg", "fake_node") == [str(shadow)]
    assert executables.find_executable("fakepkg", "other_node") == [str(world.bin / "other_node")]
    assert executables.prefixes()[-1] == sys.prefix
    with pytest.raises(executables.LookupFailed) as exc:
        executables.find_executable("fakepkg", "nope")
    msg = str(exc.value)
    assert str(first / "lib" / "fakepkg" / "nope") in msg and str(world.bin / "nope") in msg
    assert "console script 'nope' of the Python distribution 'fakepkg'" in msg
    assert executables.find_package_share("controller_nodes") == str(REPO / "controller_nodes")
    assert executables.source_package_dir("lss_msgs") == str(REPO / "msgs_config")
    with pytest.raises(executables.LookupFailed, match="package 'no_such_pkg' not found"):
        executables.find_package_share("no_such_pkg")


# ----------------------------------------------------------------------------- substitution grammar


def test_substitution_parser():
    assert parse("a $(var x) b") == (Text("a "), Subst("var", ((Text("x"),),)), Text(" b"))
    assert parse("$(eval \"'$(var m)' == 'y'\")") == (
        Subst("eval", ((Text("'"), Subst("var", ((Text("m"),),)), Text("' == 'y'")),)),
    )
    assert parse("$(env A $(var b))") == (Subst("env", ((Text("A"),), (Subst("var", ((Text("b"),),)),))),)
    assert parse(r"x\$(var y)") == (Text("x$(var y)"),)
    assert parse("quotes 'and' \"text\" (ok)") == (Text("quotes 'and' \"text\" (ok)"),)
    for bad, msg in [
        ("$(var", "unterminated"),
        ("$(var  x)", "empty argument"),
        ("$(nope x)", "unknown substitution"),
        ("$(anon x)", "does not support"),
        ("$(dirname x)", "takes 0 argument"),
        ("$(var a'b)", "quote inside"),
        ("$(1x)", "expected a substitution name"),
    ]:
        with pytest.raises(SubstitutionError, match=msg):
            parse(bad)


def test_split_command_line_keeps_substitution_values_whole():
    v = Subst("var", ((Text("x"),),))
    assert split_command_line(parse("a $(var x) 'b c'")) == [(Text("a"),), (v,), (Text("b c"),)]
    assert split_command_line(parse("$(var x)/bin -v")) == [(v, Text("/bin")), (Text("-v"),)]


def test_safe_eval():
    assert safe_eval("1 + 2 * 3") == 7
    assert safe_eval("'a' == 'a' and not False") is True
    assert safe_eval("math.floor(2.5) if 3 in (1, 3) else -1") == 2
    assert safe_eval("max(1, 4) / 2") == 2.0
    for bad in ("__import__('os')", "open('x')", "(1).real", "[x for x in (1,)]", "lambda: 1", "2 ** 100000"):
        with pytest.raises(SubstitutionError):
            safe_eval(bad)


# ----------------------------------------------------------------------------- errors: file, field, value


@pytest.mark.parametrize(
    "body, field, value, reason",
    [
        ("- nodes: {pkg: fakepkg}", "launch[0]", "nodes", "unknown action"),
        ("- timer: {period: 1.0}", "launch[0]", "timer", "ros2 launch action that lss launch does not support"),
        (
            "- node: {pkg: fakepkg, exec: fake_node, parameters: []}",
            "launch[0].node.parameters",
            [],
            "unknown attribute of node",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, launch-prefix: gdb}",
            "launch[0].node.launch-prefix",
            "gdb",
            "ros2 launch attribute that lss launch does not support",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, remap: [{from: a, too: b}]}",
            "launch[0].node.remap[0].to",
            None,
            "required attribute of remap",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, param: [{name: a, value: 1, typo: 2}]}",
            "launch[0].node.param[0].typo",
            2,
            "unknown attribute of param",
        ),
        ("- node: {pkg: fakepkg}", "launch[0].node.exec", None, "required attribute of node"),
        (
            "- arg: {name: n, default: 5}",
            "launch[0].arg.default",
            5,
            "must be a string, got an integer (quote it: '5')",
        ),
        ("- node: {pkg: fakepkg, exec: fake_node, if: true}", "launch[0].node.if", True, "must be a string"),
        (
            "- node: {pkg: fakepkg, exec: fake_node, respawn_delay: 2}",
            "launch[0].node.respawn_delay",
            2,
            "must be a float (write 2.0)",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, on_exit: restart}",
            "launch[0].node.on_exit",
            "restart",
            "the only supported value is 'shutdown'",
        ),
        ("- node: {pkg: fakepkg, exec: fake_node, output: loud}", "launch[0].node.output", "loud", "must be one of"),
        (
            "- node: {pkg: fakepkg, exec: fake_node, args: '$(foo bar)'}",
            "launch[0].node.args",
            "$(foo bar)",
            "unknown substitution $(foo ...)",
        ),
        ("- node: {pkg: fakepkg, exec: fake_node, if: 'maybe'}", "launch[0].node.if", "maybe", "must be true or false"),
        (
            "- node: {pkg: fakepkg, exec: fake_node, if: 'true', unless: 'true'}",
            "launch[0].node.unless",
            "true",
            "if and unless cannot be used together",
        ),
        (
            "- node: {pkg: fakepkg, exec: missing_node}",
            "launch[0].node.exec",
            "missing_node",
            "executable 'missing_node' of package 'fakepkg' not found; searched:",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, name: my-node}",
            "launch[0].node.name",
            "my-node",
            "a node name is letters, digits and '_'",
        ),
        ("- node: {pkg: fakepkg, exec: fake_node, namespace: 'a//b'}", "launch[0].node.namespace", "a//b", "'//'"),
        (
            "- node: {pkg: fakepkg, exec: fake_node, param: [{from: /no/such/params.yaml}]}",
            "launch[0].node.param[0].from",
            "/no/such/params.yaml",
            "parameter file not found",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, param: [{name: a, value: [1, x]}]}",
            "launch[0].node.param[0].value",
            [1, "x"],
            "items of one type",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, args: '$(var nope)'}",
            "launch[0].node.args",
            "$(var nope)",
            "launch configuration 'nope' does not exist",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, args: '$(env LSS_SURELY_UNSET_VAR)'}",
            "launch[0].node.args",
            "$(env LSS_SURELY_UNSET_VAR)",
            "environment variable 'LSS_SURELY_UNSET_VAR' does not exist",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, args: '$(eval \"open(1)\")'}",
            "launch[0].node.args",
            '$(eval "open(1)")',
            "unknown name 'open'",
        ),
        ("- group: {scoped: maybe, children: []}", "launch[0].group.scoped", "maybe", "must be true or false"),
        (
            "- include: {file: nowhere.launch.yaml}",
            "launch[0].include.file",
            "nowhere.launch.yaml",
            "included launch file not found",
        ),
        ("- include: {file: x.launch.py}", "launch[0].include.file", "x.launch.py", "included launch file not found"),
        (
            "- executable: {cmd: 'no-such-command-lss x'}",
            "launch[0].executable.cmd",
            "no-such-command-lss",
            "executable not found on PATH",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node}\n  extra: 1",
            "launch[0]",
            None,
            "an action is a mapping with one key",
        ),
    ],
)
def test_errors_name_file_field_and_value(world, body, field, value, reason):
    path = world.write("bad.launch.yaml", "launch:\n" + body + "\n")
    with pytest.raises(LaunchFileError) as exc:
        launch_file.resolve(path, {})
    e = exc.value
    assert e.source == str(path)
    assert e.field == field
    if value is not None:
        assert e.value == value
    assert reason in e.reason, e.reason


@pytest.mark.parametrize(
    "text, field, reason",
    [
        ("nodes:\n- node: {}\n", "(root)", "the root key must be 'launch'"),
        ("launch: {node: {}}\n", "launch", "must be a list of actions"),
        ("launch:\n- node: {pkg: a, pkg: b, exec: c}\n", "yaml", "duplicate key 'pkg'"),
        ("launch: [\n", "yaml", "not valid YAML"),
    ],
)
def test_file_level_errors(world, text, field, reason):
    path = world.write("bad.launch.yaml", text)
    with pytest.raises(LaunchFileError) as exc:
        launch_file.load(path)
    assert (exc.value.source, exc.value.field) == (str(path), field)
    assert reason in str(exc.value)


def test_python_and_xml_launch_files_are_rejected(world):
    path = world.write("x.launch.py", "print()\n")
    with pytest.raises(LaunchFileError, match="only YAML launch files"):
        launch_file.load(path)


def test_unknown_attribute_in_false_branch_is_still_an_error(world):
    path = world.write(
        "bad.launch.yaml",
        """\
        launch:
        - group:
            if: 'false'
            children:
            - node: {pkg: fakepkg, exec: fake_node, condition: 'x'}
        """,
    )
    with pytest.raises(LaunchFileError) as exc:
        launch_file.load(path)
    assert exc.value.field == "launch[0].group.children[0].node.condition"


def test_cli_argument_parsing():
    assert launch_file.parse_cli_arguments(["a:=1", "b:=x:=y", "c:="]) == {"a": "1", "b": "x:=y", "c": ""}
    with pytest.raises(LaunchFileError, match="expected NAME:=VALUE"):
        launch_file.parse_cli_arguments(["a=1"])


def test_namespace_helpers():
    p = launch_file.prefix_namespace
    assert p(None, None) is None
    assert p(None, "a") == "/a"
    assert p("/x", None) == "/x"
    assert p("/x", "a/") == "/x/a"
    assert p("/x", "/a") == "/a"
    assert p("/", "a") == "/a"
    assert launch_file.namespace_problem("/a/b_2") is None
    assert launch_file.namespace_problem("/a/2b") is not None
    enc = launch_file.encode_parameter_value
    assert [enc(v) for v in (1, 2.0, 1e-5, True, "x", "yes", "1", "a: b", [True, False], ["a", "1"])] == [
        "1",
        "2.0",
        "1.0e-05",
        "true",
        "x",
        "'yes'",
        "'1'",
        "'a: b'",
        "[true, false]",
        "[a, '1']",
    ]
