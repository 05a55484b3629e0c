"""``lss run --deploy external`` with ``lss host`` processes (on this machine; tests/netns runs one in another
network namespace): the run equals the offline loop; a substructure no host serves, or a host without the
run's key, is a clear error after --host-wait, not a stall."""

import json
import re
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

from conftest import ros_env
from test_distributed_run import C5_SHORT, _assert_equal_to_offline
from test_lss_run import processes_in_domain
from waiting import wait_for_processes_gone

from lss_core.auth import RunKey
from lss_core.database import open_database
from lss_core.lockstep.host_ranges import parse_substructures
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan


def lss(*args) -> list:
    return [sys.executable, "-m", "lss_cli.main", *map(str, args)]


def bag_as_collected(bag: Path):
    """The measurements and commands of a bag, keyed as tests/system/collector.py keys them."""
    from mcap_ros2.reader import read_ros2_messages

    col = SimpleNamespace(measurements={}, commands={})
    for path in sorted(bag.glob("*.mcap")):
        for m in read_ros2_messages(str(path)):
            msg = m.ros_msg
            if m.channel.topic.endswith("/measurement"):
                col.measurements[(msg.step, msg.substructure)] = (msg.stage, msg.y, msg.ydot, msg.tip_z)
            elif m.channel.topic.endswith("/control"):
                col.commands[(msg.step, msg.substructure)] = (msg.u, msg.law)
    return col


def _host(key, ranges, name, domain, env, log):
    cmd = lss("host", "--substructures", ranges, "--name", name, "--key", key, "--domain", domain)
    return subprocess.Popen(cmd, env=env, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)


def _run_external(plan_file, key, out, env, timeout, *extra):
    """``lss run --deploy external`` to the end: (exit status, its output and launch.log)."""
    res = subprocess.run(
        lss("run", "--plan", plan_file, "--deploy", "external", "--key", key, "--out", out, "--no-plots", *extra),
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    log = out / "launch.log"
    return res.returncode, res.stdout + res.stderr + (log.read_text() if log.exists() else "")


def _processes_named(text: str, domain: int) -> list[int]:
    """PIDs of live processes of this test's domain whose command line contains ``text``."""
    found = []
    for pid in processes_in_domain(domain):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                if text.encode() in f.read():
                    found.append(pid)
        except OSError:
            pass
    return found


def _stop(procs):
    """Ctrl-C for each lss host still running (it stops its launcher and host in order), SIGKILL after 10 s."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()  # its launcher gets SIGTERM (PR_SET_PDEATHSIG) and still ends the host
            p.wait()


def test_two_lss_hosts_serve_an_external_run_equal_to_the_offline_loop(tmp_path, domain, isolated_db):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT)
    key = RunKey.generate().write(tmp_path / "run.key")
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    # The hosts first: they wait for the run (its manager finds their latched announcements).
    hosts = [
        _host(key, "1-2", "controller_host_left", domain, env, tmp_path / "left.log"),
        _host(key, "3,4-5", "controller_host_right", domain, env, tmp_path / "right.log"),
    ]
    try:
        out = tmp_path / "run"
        code, output = _run_external(plan_file, key, out, env, 300, "--record-streams")
        assert code == 0, output
        assert [h.wait(30) for h in hosts] == [0, 0]  # each host exits with the run it served
    finally:
        _stop(hosts)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["deploy"] == "external:2"
    assert summary["controller_hosts"] == {"/lss/controller_host_left": "1-2", "/lss/controller_host_right": "3-5"}
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    col = bag_as_collected(out / "bag")
    assert len(col.measurements) == offline.y.size and len(col.commands) == offline.u.size
    _assert_equal_to_offline(offline, col)
    loaded = set()  # the right host's "loaded ... /lss/controller_4 (id 2)" or "/lss/controller_{3-5} (ids 1-3)"
    for m in re.finditer(
        r"/lss/controller_(\d+) \(id |/lss/controller_\{([0-9,-]+)\}", (tmp_path / "right.log").read_text()
    ):
        loaded |= {int(m[1])} if m[1] else parse_substructures(m[2])
    assert loaded == {3, 4, 5}


def test_a_substructure_no_host_serves_and_a_host_without_the_key_end_the_run_after_host_wait(
    tmp_path, domain, isolated_db
):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT)
    key = RunKey.generate().write(tmp_path / "run.key")
    other_key = RunKey.generate().write(tmp_path / "other.key")
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    hosts = [
        _host(key, "1-3", "controller_host_good", domain, env, tmp_path / "good.log"),
        _host(other_key, "4-5", "controller_host_rogue", domain, env, tmp_path / "rogue.log"),
    ]
    try:
        out = tmp_path / "run"
        code, log = _run_external(plan_file, key, out, env, 120, "--host-wait", 4)
        assert code == 1, log
        assert "FAILED: the assembly manager ended the run: no controller host serves substructure 4-5 after" in log
        assert "/lss/controller_host_good serves 1-3" in log
        # The manager's reader refuses it (lss_ros.authentic_reader) and says so once, naming the channel.
        assert "refused an unauthenticated controller-host announcement on /lss/controller_hosts" in log
        assert hosts[0].wait(30) == 0  # the failed run's finished state ends the host that served it
    finally:
        _stop(hosts)
    # Nothing of the rogue host is left: lss host and the launcher and host process it started.
    wait_for_processes_gone(lambda: _processes_named("controller_host_rogue", domain), 15, "the rogue host's processes")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] in (0, None)
