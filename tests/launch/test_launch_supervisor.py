"""Real runs of ``lss launch`` with fake node scripts (no ROS): output, shutdown, escalation, exit codes.

Every launcher runs in a child process; the ``world`` fixture checks at the end that no
process started by a test survives it.
"""

from __future__ import annotations

import os
import re
import signal

from launch_helpers import proc_alive, wait_gone

THREE_NODES = """\
    launch:
    - arg: {name: rec}
    - node: {pkg: fakepkg, exec: fake_node, name: a, args: "handle $(var rec)"}
    - node: {pkg: fakepkg, exec: fake_node, name: b, args: "handle $(var rec)"}
    - node: {pkg: fakepkg, exec: other_node, name: c, args: "handle $(var rec)"}
    """


def _ready(world, names):
    return lambda: {n for n, what in world.events() if what == "ready"} >= set(names)


def test_output_is_prefixed_and_sigint_shuts_down_in_reverse_order(world):
    path = world.write("three.launch.yaml", THREE_NODES)
    env = world.env()
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    launcher = world.start(path, env=env)
    world.wait_for(_ready(world, "abc"), what="three nodes ready")
    launcher.send_signal(signal.SIGINT)
    out, err = launcher.communicate(timeout=10)
    assert launcher.returncode == 0, out + err

    for i, name in enumerate("abc", start=1):
        label = f"{'fake_node' if name != 'c' else 'other_node'}-{i}"
        assert f"[{label}] hello from {name}\n" in out
        assert f"[{label}] stderr line from {name}\n" in err
        assert f"[{label}] ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST\n" in out  # set although the caller had none
        assert re.search(rf"^\[INFO\] \[{label}\]: process started with pid \[\d+\]$", out, re.M)
        assert f"[{label}] {name} shutting down\n" in out
        assert re.search(rf"^\[INFO\] \[{label}\]: process has finished cleanly \[pid \d+\]$", out, re.M)
    assert "[WARNING] [launch]: user interrupted with ctrl-c (SIGINT)" in out
    sent = re.findall(r"sending signal 'SIGINT' to process\[(\S+)\]", out)
    assert sent == ["other_node-3", "fake_node-2", "fake_node-1"]
    assert sorted(n for n, what in world.events() if what == "SIGINT") == ["a", "b", "c"]
    assert not wait_gone([p for ps in world.pids().values() for p in ps])


def test_caller_discovery_range_is_kept(world):
    path = world.write(
        "one.launch.yaml",
        """\
        launch:
        - arg: {name: rec}
        - node: {pkg: fakepkg, exec: fake_node, name: a, args: "exit $(var rec) 0"}
        """,
    )
    code, out, err = world.run(path, env=world.env(ROS_AUTOMATIC_DISCOVERY_RANGE="OFF"))
    assert code == 0, out + err
    assert "[fake_node-1] ROS_AUTOMATIC_DISCOVERY_RANGE=OFF\n" in out


def test_node_ignoring_sigint_is_escalated_to_sigterm_and_sigkill(world):
    path = world.write(
        "stubborn.launch.yaml",
        """\
        launch:
        - arg: {name: rec}
        - node: {pkg: fakepkg, exec: fake_node, name: good, args: "handle $(var rec)"}
        - node: {pkg: fakepkg, exec: fake_node, name: deaf, args: "ignore $(var rec)"}
        - node: {pkg: fakepkg, exec: fake_node, name: deafer, args: "ignore-all $(var rec)"}
        """,
    )
    launcher = world.start(path, "sigterm_timeout:=0.5", "sigkill_timeout:=0.5")
    world.wait_for(_ready(world, ["good", "deaf", "deafer"]), what="nodes ready")
    pids = world.pids()
    launcher.send_signal(signal.SIGINT)
    out, _err = launcher.communicate(timeout=10)
    assert (
        "[ERROR] [fake_node-2]: process[fake_node-2] failed to terminate '0.5' seconds after receiving "
        "'SIGINT', escalating to 'SIGTERM'" in out
    )
    assert (
        "[ERROR] [fake_node-3]: process[fake_node-3] failed to terminate '0.5' seconds after receiving "
        "'SIGTERM', escalating to 'SIGKILL'" in out
    )
    assert "escalating" not in "".join(line for line in out.splitlines() if "fake_node-1" in line)
    assert re.search(r"\[ERROR\] \[fake_node-2\]: process has died \[pid \d+, exit code -15,", out)
    assert re.search(r"\[ERROR\] \[fake_node-3\]: process has died \[pid \d+, exit code -9,", out)
    # the well-behaved node ended cleanly; the escalated ones make the exit status non-zero
    assert "[INFO] [fake_node-1]: process has finished cleanly" in out
    assert launcher.returncode == 1
    assert not proc_alive(pids["deaf"][0]) and not proc_alive(pids["deafer"][0])


def test_failing_node_makes_exit_code_nonzero(world):
    path = world.write(
        "fail.launch.yaml",
        """\
        launch:
        - arg: {name: rec}
        - node: {pkg: fakepkg, exec: fake_node, name: ok, args: "exit $(var rec) 0"}
        - node: {pkg: fakepkg, exec: fake_node, name: bad, args: "exit $(var rec) 3"}
        """,
    )
    code, out, err = world.run(path)
    assert code == 1, out + err
    assert re.search(
        r"\[ERROR\] \[fake_node-2\]: process has died \[pid \d+, exit code 3, cmd '\S+fake_node exit ", out
    )
    assert "[INFO] [fake_node-1]: process has finished cleanly" in out
    assert "[ERROR] [launch]: 1 process(es) failed: fake_node-2 (exit code 3)" in out


def test_on_exit_shutdown_stops_the_others(world):
    text = """\
        launch:
        - arg: {name: rec}
        - arg: {name: code}
        - node: {pkg: fakepkg, exec: fake_node, name: server, args: "handle $(var rec)"}
        - node: {pkg: fakepkg, exec: fake_node, name: main, args: "exit $(var rec) $(var code)", on_exit: shutdown}
        """
    path = world.write("required.launch.yaml", text)
    code, out, err = world.run(path, "code:=0")
    assert code == 0, out + err
    assert "shutting down: process[fake_node-2] exited and has on_exit: shutdown" in out
    assert ("server", "SIGINT") in world.events()

    (world.rec / "events.log").unlink()
    code, out, err = world.run(path, "code:=4")
    assert code == 1, out + err
    assert ("server", "SIGINT") in world.events()


def test_respawn(world):
    path = world.write(
        "respawn.launch.yaml",
        """\
        launch:
        - arg: {name: rec}
        - node: {pkg: fakepkg, exec: fake_node, name: flaky, args: "exit $(var rec) 0", respawn: true,
                 respawn_delay: 0.1}
        """,
    )
    launcher = world.start(path)
    world.wait_for(lambda: len(world.pids().get("flaky", [])) >= 3, what="two respawns")
    launcher.send_signal(signal.SIGINT)
    out, err = launcher.communicate(timeout=10)
    assert launcher.returncode == 0, out + err
    assert out.count("[INFO] [fake_node-1]: respawning in 0.1 s") >= 2
    assert out.count("[INFO] [fake_node-1]: process started with pid") >= 3


def test_children_die_when_the_launcher_is_killed(world):
    path = world.write("three.launch.yaml", THREE_NODES)
    launcher = world.start(path)
    world.wait_for(_ready(world, "abc"), what="three nodes ready")
    pids = [p for ps in world.pids().values() for p in ps]
    assert all(proc_alive(p) for p in pids)
    os.kill(launcher.pid, signal.SIGKILL)  # no chance to clean up: PR_SET_PDEATHSIG must do it
    launcher.communicate(timeout=10)
    assert wait_gone(pids) == []


def test_sigterm_to_the_launcher_shuts_down_too(world):
    path = world.write("three.launch.yaml", THREE_NODES)
    launcher = world.start(path)
    world.wait_for(_ready(world, "abc"), what="three nodes ready")
    launcher.send_signal(signal.SIGTERM)
    out, err = launcher.communicate(timeout=10)
    assert launcher.returncode == 0, out + err
    assert "[WARNING] [launch]: received SIGTERM" in out
    assert sorted(n for n, what in world.events() if what == "SIGINT") == ["a", "b", "c"]


def test_in_process_supervisor_with_a_missing_command(world):
    """A command that cannot be started counts as a failure; the others still run."""
    import io

    from lss_launch.supervisor import ProcessDescription, Supervisor

    out, err = io.StringIO(), io.StringIO()
    procs = [
        ProcessDescription(label="nope", cmd=[str(world.root / "missing")]),
        ProcessDescription(label="ok", cmd=[str(world.bin / "fake_node"), "exit", str(world.rec), "0"]),
    ]
    assert Supervisor(procs, stdout=out, stderr=err).run() == 1
    text = out.getvalue()
    assert "[ERROR] [nope-1]: failed to start" in text
    assert "[INFO] [ok-2]: process has finished cleanly" in text
    assert "[ok-2] hello from anon\n" in text
