"""lss_core.processes: one child's supervision (restart, escalating stop) and dying with the parent (no ROS)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from launch_helpers import proc_alive, wait_gone

from lss_core.processes.parent import (
    EXIT_WITH_PARENT_ENV,
    exit_with_parent_environment,
    parent_gone,
    watched_parent,
)
from lss_core.processes.supervision import ChildProcess, RestartPolicy, StopPolicy, stop_children

#: A child that says it is ready on stdout, then ignores SIGINT (and, with "all", SIGTERM too) and sleeps.
DEAF = (
    "import signal, sys, time\n"
    "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "if sys.argv[1] == 'all': signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
    "print('ready', flush=True)\n"
    "time.sleep(60)\n"
)


def _deaf(how: str, stop: StopPolicy) -> ChildProcess:
    child = ChildProcess([sys.executable, "-c", DEAF, how], stop=stop)
    child.start(stdout=subprocess.PIPE)
    assert child.popen.stdout.readline() == b"ready\n"
    return child


def test_a_restart_policy_counts_its_retries():
    child = ChildProcess(["true"], restart=RestartPolicy(respawn=True, delay=0.5, max_retries=2))
    assert child.schedule_restart(10.0) and child.respawn_at == 10.5 and not child.done
    assert child.due(10.4) is None and child.due(10.5) == "respawn"
    assert child.schedule_restart(11.0) and child.retries == 2
    assert not child.schedule_restart(12.0) and child.done
    assert not ChildProcess(["true"]).schedule_restart(0.0)  # no respawn: done at the first exit


def test_a_stop_escalates_from_sigint_to_sigterm_then_sigkill_at_the_policys_times():
    child = _deaf("all", StopPolicy(sigterm_timeout=1.0, sigkill_timeout=2.0))
    assert child.stop(100.0) and child.sigint_sent and child.term_at == 101.0
    assert child.due(100.9) is None and child.due(101.0) == "sigterm"
    child.terminate(101.0)
    assert child.escalated and child.due(102.9) is None and child.due(103.0) == "sigkill"
    child.kill()
    assert child.popen.wait(10) == -signal.SIGKILL
    assert child.poll() == -signal.SIGKILL and not child.running
    assert child.poll() is None  # an exit is reported once


def test_stop_children_waits_and_kills_what_ignores_sigint():
    polite = ChildProcess([sys.executable, "-c", "import time; print('ready', flush=True); time.sleep(60)"])
    polite.start(stdout=subprocess.PIPE)
    assert polite.popen.stdout.readline() == b"ready\n"
    deaf = _deaf("int", StopPolicy(sigterm_timeout=None, sigkill_timeout=0.5))
    stop_children([polite, deaf])
    assert not polite.running and not deaf.running
    assert polite.popen.returncode in (-signal.SIGINT, 1)  # KeyboardInterrupt: exit status 1
    assert polite.exit_was_our_stop(-signal.SIGINT) and not deaf.exit_was_our_stop(deaf.popen.returncode)
    assert deaf.popen.returncode == -signal.SIGKILL and deaf.escalated


def test_a_stop_of_a_child_that_waits_to_restart_cancels_the_restart():
    child = ChildProcess(["true"], restart=RestartPolicy(respawn=True, delay=5.0))
    child.start()
    child.popen.wait(10)
    assert child.poll() == 0 and not child.running
    assert child.schedule_restart(0.0)
    assert not child.stop(1.0) and child.done and child.respawn_at is None


def test_a_child_made_with_die_with_parent_gets_the_signal_when_its_parent_is_killed(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    # The parent: starts a sleeping grandchild tied to it, writes its pid, waits.
    parent_code = (
        "import subprocess, sys, time, signal\n"
        "from lss_core.processes.parent import die_with_parent\n"
        "p = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],"
        " preexec_fn=die_with_parent(signal.SIGTERM, new_group=True))\n"
        f"open({str(pid_file)!r}, 'w').write(str(p.pid))\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", parent_code])
    try:
        deadline = time.monotonic() + 20
        while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        grandchild = int(pid_file.read_text())
        assert proc_alive(grandchild)
        assert os.getpgid(grandchild) == grandchild  # new_group: it leads a group of its own
        parent.kill()
        parent.wait(10)
        assert not wait_gone([grandchild], timeout=10)
    finally:
        parent.kill()
        parent.wait()


def test_the_exit_with_parent_variable_names_this_process():
    env = exit_with_parent_environment()
    assert env == {EXIT_WITH_PARENT_ENV: str(os.getpid())}
    assert watched_parent(env) == os.getpid() and watched_parent({}) == 0
    assert parent_gone(os.getpid())  # this process is not its own parent
    assert not parent_gone(os.getppid()) and not parent_gone(0)
