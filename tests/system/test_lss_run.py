"""``lss run`` end to end: the main job, and Ctrl-C."""

import json
import os
import signal
import stat
import subprocess
import sys
import time

from collector import Collector
from conftest import ros_env
from waiting import wait_for_file, wait_for_processes_gone

C5_SHORT = """
plan:
  name: c5short
  sequence: c5
  t_end: 3.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""


def processes_in_domain(domain: int) -> list:
    """PIDs of live processes whose environment has ROS_DOMAIN_ID=domain (this test's run)."""
    found = []
    marker = f"ROS_DOMAIN_ID={domain}".encode()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as f:
                env = f.read().split(b"\0")
            with open(f"/proc/{entry}/stat") as f:
                state = f.read().split()[2]
        except OSError:
            continue
        if marker in env and state != "Z":
            found.append(int(entry))
    return found


def test_ctrl_c_ends_every_process_of_a_run(tmp_path, domain, isolated_db):
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    out = tmp_path / "run"
    col = Collector(domain, 10)
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "lss_cli.main", "run", "--plan", "c10", "--out", str(out), "--no-record"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        log = out / "launch.log"
        wait_for_file(log, "started controller 10", 90)
        assert "started controller 10" in log.read_text()
        # The run is under way: the last controller started has answered a step.
        col.wait_for(lambda: col.has_command_from(10), 60, "a command from controller 10")
    finally:
        col.close()
    before = processes_in_domain(domain)
    assert len(before) >= 1 + 1 + 2 + 10  # lss run, launcher, plant + manager, controllers
    proc.send_signal(signal.SIGINT)
    proc.wait(30)
    wait_for_processes_gone(lambda: processes_in_domain(domain), 10, "the end of every process of the run")
    assert processes_in_domain(domain) == []
    text = log.read_text()
    assert "shutting down" in text and "escalating" not in text  # each process ended on its SIGINT, in order


def test_lss_run_c5_writes_a_summary_equal_to_the_offline_run(tmp_path, domain, isolated_db):
    import numpy as np

    from lss_core.database import open_database
    from lss_core.offline import simulate_plan
    from lss_core.plan import load_plan

    plan_file = tmp_path / "c5short.yaml"
    plan_file.write_text(C5_SHORT)
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    out = tmp_path / "run"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "lss_cli.main",
            "run",
            "--plan",
            str(plan_file),
            "--out",
            str(out),
            "--deploy",
            "composed",
            "--no-record",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert res.returncode == 0, res.stdout + res.stderr + (out / "launch.log").read_text()
    summary = json.loads((out / "summary.json").read_text())
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    assert summary["stages"] == 5 and summary["steps"] == offline.t.size - 1
    assert abs(summary["peak_y_m"] - np.abs(offline.y).max()) <= 1e-9 * np.abs(offline.y).max()
    assert "5 substructures" in res.stdout and "real-time factor" in res.stdout
    # The run is authenticated: a key only the user can read, and no node ran without it.
    assert stat.S_IMODE((out / "run.key").stat().st_mode) == 0o600
    assert "not authenticated" not in (out / "launch.log").read_text()
    assert processes_in_domain(domain) == []


def test_bag_of_lss_run_holds_every_step_equal_to_the_offline_loop(tmp_path, domain, isolated_db, eq23_commands):
    """Read from outside with rosbags: the default bag's /lss/plant/step holds every step, its
    measurements equal to the offline loop, the U it applied Eq. 23 of them and the law that computed
    each; the loop's streams (per-substructure topics, acks) are not in it (``--record-streams`` adds them)."""
    import numpy as np
    from rosbags.highlevel import AnyReader

    from lss_core.database import open_database
    from lss_core.offline import simulate_plan
    from lss_core.plan import load_plan

    plan_file = tmp_path / "c5short.yaml"
    plan_file.write_text(C5_SHORT)
    out = tmp_path / "run"
    res = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan_file), "--out", str(out)],
        env=ros_env(domain, LSS_DATABASE=isolated_db),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    rows = {}
    with AnyReader([out / "bag"]) as reader:
        topics = {con.topic for con in reader.connections}
        for con, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/lss/plant/step"]):
            m = reader.deserialize(raw, con.msgtype)
            assert m.step not in rows
            laws = [m.laws[i] for i in m.law_index]
            rows[m.step] = (np.array(m.y), np.array(m.ydot), np.array(m.u_applied), laws)
    assert not any(t.startswith("/lss/substructure_") for t in topics), topics
    assert {"/clock", "/lss/assembly_state", "/diagnostics"} <= topics
    assert "/lss/assembly_manager/step_ack" not in topics
    db = open_database(isolated_db)
    off = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    steps, n = off.y.shape
    assert sorted(rows) == list(range(steps))
    y = np.array([rows[k][0] for k in range(steps)])
    yd = np.array([rows[k][1] for k in range(steps)])
    u = np.array([rows[k + 1][2] for k in range(steps - 1)])  # step k+1 carries the U applied after step k
    assert y.shape == (steps, n)
    assert np.abs(y - off.y).max() <= 1e-9 * np.abs(off.y).max()
    assert np.abs(u - off.u[:-1]).max() <= 1e-9 * np.abs(off.u).max()
    assert np.allclose(u, eq23_commands(y, yd)[:-1], rtol=1e-12, atol=1e-15)
    assert rows[0][3] == [""] * len(rows[0][0])  # step 0: nothing applied yet
    for k in range(1, steps):  # the plan's law computed every U applied (a new substructure: "" at first)
        assert set(rows[k][3][: len(rows[k - 1][0])]) == {"pd_consensus"}, (k, rows[k][3])


def test_free_running_plant_is_paced_by_the_wall_clock(tmp_path, domain, isolated_db):
    plan_file = tmp_path / "c5short.yaml"
    plan_file.write_text(C5_SHORT.replace("t_end: 3.0", "t_end: 2.0"))
    out = tmp_path / "run"
    t0 = time.monotonic()
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "lss_cli.main",
            "run",
            "--plan",
            str(plan_file),
            "--out",
            str(out),
            "--no-record",
            "--free-running",
            "2.0",
        ],
        env=ros_env(domain, LSS_DATABASE=isolated_db),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert res.returncode == 0, res.stdout + res.stderr + (out / "launch.log").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["t_end_s"] >= 2.0
    # 2 s of simulated time at a real-time factor of 2: at least 1 s of wall time once running.
    assert time.monotonic() - t0 >= 1.0
    # The plant's rate is at most the pace asked for (RTF / h = 200 steps/s; slower on a loaded machine),
    # and a rate, not the 0 it once logged.
    assert 0.0 < summary["steps_per_s"] <= 250.0, summary["steps_per_s"]


def test_every_process_of_a_run_stays_on_loopback(tmp_path, domain, isolated_db):
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE")  # lss run must set it itself
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", "c5", "--out", str(out), "--no-record"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    col = Collector(domain, 5)
    try:
        log = out / "launch.log"
        wait_for_file(log, "started controller 5", 60)
        # The run is under way: the last controller started has answered a step.
        col.wait_for(lambda: col.has_command_from(5), 60, "a command from controller 5")
        pids = [p for p in processes_in_domain(domain) if p != proc.pid]
        assert len(pids) >= 8
        for pid in pids:
            with open(f"/proc/{pid}/environ", "rb") as f:
                assert b"ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in f.read().split(b"\0"), pid
    finally:
        col.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(30)
