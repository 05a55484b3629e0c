"""Riding through faults: a killed controller, garbage commands, a killed plant, bad input."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
from collector import Collector
from conftest import node_cmd, ros_env, write_params
from test_lss_run import processes_in_domain

PLAN = """
plan:
  name: c5long
  sequence: c5
  t_end: {t_end}
  loads:
    - {{target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}}
  controller: {{enabled: true, law: pd_consensus, respawn: {respawn}}}
"""


def _pid_of(pattern: str, domain: int) -> int:
    for pid in processes_in_domain(domain):
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            if re.search(pattern.encode(), f.read().replace(b"\0", b" ")):
                return pid
    raise AssertionError(f"no process matches {pattern}")


#: What the fault tests read from the bag: each controller's commands as it sent them (its control topic).
STREAMS = "--record-streams"


def _lss_run(tmp_path, domain, isolated_db, plan_text, *extra):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(plan_text)
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan_file), "--out", str(out), *extra],
        env=ros_env(domain, LSS_DATABASE=isolated_db),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    return proc, out


def _wait_for_steps(domain, steps=200, timeout=120):
    """Until the run has stepped past ``steps`` (watched through the measurement topics)."""
    col = Collector(domain, 1)
    try:
        col.wait_for_step(steps, timeout)
        assert col.latest_step() >= steps
    finally:
        col.close()


def _bag(out):
    """Commands per substructure {i: {step: (u, log_time_ns)}} and the plant's step log times."""
    from rosbags.highlevel import AnyReader

    cmds, steps = {}, {}
    with AnyReader([out / "bag"]) as reader:
        for con, t, raw in reader.messages():
            if con.topic.endswith("/control"):
                c = reader.deserialize(raw, con.msgtype)
                cmds.setdefault(c.substructure, {})[c.step] = (c.u, t)
            elif con.topic == "/lss/plant/step":
                steps[reader.deserialize(raw, con.msgtype).step] = t
    return cmds, steps


def test_a_killed_controller_makes_the_plant_apply_its_policy_and_go_on(tmp_path, domain, isolated_db):
    proc, out = _lss_run(tmp_path, domain, isolated_db, PLAN.format(t_end=20.0, respawn="false"), STREAMS)
    _wait_for_steps(domain)
    os.kill(_pid_of(r"substructure:=3 ", domain), signal.SIGKILL)
    text, _ = proc.communicate(timeout=240)
    assert proc.returncode == 1, text  # the run went on, but it is not a clean one: the summary says why
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["clean"] and summary["lost_controllers"] == [3], summary
    log = (out / "launch.log").read_text()
    noticed = re.search(r"no command from controller 3 for step (\d+) after ([0-9.]+) s: hold_last", log)
    assert noticed, log
    assert float(noticed.group(2)) >= 1.0  # not before command_timeout = 1 s
    assert summary["steps"] == 2000
    cmds, _steps = _bag(out)
    lost = int(noticed.group(1))
    # 3 fell silent, the others went on to the end. The kill can land while controller 3 publishes its
    # command for the lost step: DDS hands a sample to each reader in turn, so the recorder may hold a
    # command that the plant never got (seen once in CI); the plant held U_3 for that step all the same.
    assert max(cmds[3]) in (lost - 1, lost) and max(cmds[2]) == 2000


def test_a_killed_controller_is_respawned_and_answers_again(tmp_path, domain, isolated_db):
    proc, out = _lss_run(tmp_path, domain, isolated_db, PLAN.format(t_end=20.0, respawn="true"), STREAMS)
    _wait_for_steps(domain)
    os.kill(_pid_of(r"substructure:=3 ", domain), signal.SIGKILL)
    text, _ = proc.communicate(timeout=240)
    summary = json.loads((out / "summary.json").read_text())
    # Clean if the new process took over without a substitute or a late answer; else the summary says what.
    assert proc.returncode == (0 if summary["clean"] else 1), text
    assert summary["clean"] == (not summary["degradations"]), summary
    log = (out / "launch.log").read_text()
    assert "controller 3 exited with code -9" in log and log.count("started controller 3 ") == 2
    cmds, steps = _bag(out)
    # The plant held the last command while the new process started (or waited, if it was quick),
    # and controller 3 computes every step again from the one it rejoined at to the end.
    answered = sorted(cmds[3])
    missing = sorted(set(range(2001)) - set(answered))
    assert answered[-1] == 2000
    if missing:
        # While the plant held U_3 without waiting, the new process answered only the newest
        # step it saw (some too late: in the bag, rejected as stale); from the step it rejoined
        # at, it computes every step.
        rejoined = re.search(r"controller 3 answers again at step (\d+)", log)
        assert rejoined and int(rejoined.group(1)) > missing[-1]
        assert set(range(int(rejoined.group(1)), 2001)) <= set(answered)
    gaps = np.diff([steps[k] for k in sorted(steps)]) * 1e-9
    # How long the run stood still around the kill (a process start on a loaded 2-core machine: seconds).
    print(f"longest wait for a step: {gaps.max():.2f} s; steps held by the policy: {len(missing)}")


def test_a_killed_controller_host_loses_its_controllers_and_is_restarted(tmp_path, domain, isolated_db):
    """hosts:2 over c5 (1-3 and 4-5): SIGKILL of host 1 is a dead controller for 1, 2 and 3."""
    proc, out = _lss_run(
        tmp_path, domain, isolated_db, PLAN.format(t_end=20.0, respawn="true"), STREAMS, "--deploy", "hosts:2"
    )
    _wait_for_steps(domain)
    os.kill(_pid_of(r"__node:=controller_host_1 ", domain), signal.SIGKILL)
    text, _ = proc.communicate(timeout=240)
    summary = json.loads((out / "summary.json").read_text())
    assert proc.returncode == (0 if summary["clean"] else 1), text
    log = (out / "launch.log").read_text()
    assert "controller host 1 exited with code -9: controllers 1-3 lost" in log, log
    assert log.count("started controller host 1 ") == 2 and log.count("started controller host 2 ") == 1
    assert summary["steps"] == 2000
    cmds, _steps = _bag(out)
    for i in (1, 2, 3):  # loaded again into the new host, they answer to the end
        assert max(cmds[i]) == 2000, i
    for i in (4, 5):  # host 2 never stopped: every step
        assert set(range(2001)) <= set(cmds[i]), i


def test_garbage_commands_are_rejected_counted_and_never_integrated(tmp_path, domain, processes, isolated_db):
    import rclpy
    from lss_msgs.msg import ControlCommand
    from rclpy.context import Context

    from lss_cli.run_config import manager_parameters, plant_parameters
    from lss_core.database import open_database
    from lss_core.offline import simulate_plan
    from lss_core.plan import load_plan
    from lss_core.resolved_plan import write_resolved_plan
    from lss_ros import ros_graph

    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(PLAN.format(t_end=3.0, respawn="false"))
    db = open_database(isolated_db, create=True)
    plan = load_plan(str(plan_file), sequences=db.sequence)
    resolved = write_resolved_plan(plan, tmp_path)
    params = write_params(
        tmp_path / "params.yaml",
        {
            "/lss/plant": plant_parameters(resolved, database=str(isolated_db), wait_for_readers="/test_collector"),
            "/lss/assembly_manager": manager_parameters(
                resolved,
                database=str(isolated_db),
                summary=str(tmp_path / "s.json"),
                wait_for_readers="/test_collector",  # the collector sees the run (and its statuses) from step 0
            ),
        },
    )
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    col = Collector(domain, 5)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    rogue = rclpy.create_node("rogue", context=ctx)
    pub = rogue.create_publisher(ControlCommand, ros_graph.control_topic(2), ros_graph.qos_profiles()["control"])
    try:
        procs = [
            processes.start(node_cmd("sim_node.plant_node", "--params-file", str(params)), env, tmp_path / "plant.log"),
            processes.start(
                node_cmd("sim_node.assembly_manager_node", "--params-file", str(params)), env, tmp_path / "manager.log"
            ),
        ]
        sent = 0
        deadline = time.monotonic() + 120
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
            k = max(col.latest_step(), 0)
            for msg in (
                ControlCommand(substructure=2, step=k, u=float("nan"), law="rogue"),
                ControlCommand(substructure=4, step=k, u=1.0, law="rogue"),
                ControlCommand(substructure=2, step=0, u=5.0, law="rogue") if k > 5 else None,
            ):
                if msg is not None:
                    pub.publish(msg)
                    sent += 1
            # Garbage again once the plant has published the next step (or, while none comes, after
            # at most 0.2 s: the processes may have ended).
            with col.changed:
                col.changed.wait_for(lambda k=k: col.latest_step() > k, 0.2)
        assert [p.poll() for p in procs] == [0, 0]
        col.wait_for_run_end(tmp_path / "s.json", final_status=True)
    finally:
        col.close()
        rogue.destroy_node()
        ctx.try_shutdown()
    off = simulate_plan(plan, db.load_model)
    for (k, i), (_stage, y, _ydot, _tip_z) in col.measurements.items():
        assert abs(y - off.y[k, i - 1]) <= 1e-9 * np.abs(off.y).max()
    counters = {}
    for d in col.diagnostics:
        for st in d.status:
            for kv in st.values:
                if kv.key.startswith("rejected_"):
                    counters[kv.key] = max(counters.get(kv.key, 0), int(kv.value))
    assert sent > 30
    assert (
        counters["rejected_nonfinite"] > 0 and counters["rejected_substructure"] > 0 and counters["rejected_stale"] > 0
    )


def test_a_killed_plant_leaves_a_readable_bag(tmp_path, domain, isolated_db):
    from rosbags.highlevel import AnyReader

    proc, out = _lss_run(tmp_path, domain, isolated_db, PLAN.format(t_end=60.0, respawn="false"), "--no-plots")
    _wait_for_steps(domain)
    plant = _pid_of(r"sim_node.plant_node import main|/plant ", domain)
    t_kill = time.monotonic()
    os.kill(plant, signal.SIGKILL)
    # Everything ends within 5 s of the kill (issue 22 item 2: 5.1 s on a loaded machine before). Where the
    # time goes: the manager notices the plant's silence (PLANT_SILENCE, 2 s), ends the run without lingering,
    # its controllers get 0.5 s, the launcher stops the recorder, lss run prints its summary.
    while processes_in_domain(domain) and time.monotonic() - t_kill < 60:
        time.sleep(0.05)
    graph_gone = time.monotonic() - t_kill
    _text, _ = proc.communicate(timeout=120)
    ended = time.monotonic() - t_kill
    print(f"after the plant's SIGKILL: the graph gone in {graph_gone:.2f} s, lss run ended in {ended:.2f} s")
    assert ended < 4.5, f"lss run ended {ended:.2f} s after the plant's SIGKILL (goal 5 s, with margin)"
    # Noticed from the lockstep (no step and no status for PLANT_SILENCE), which is the one thing that
    # makes the manager end a run with "the plant is gone"; the DDS lease (about 20 s) plays no part.
    assert re.search(
        r"\[ERROR\] \[\d+\.\d+\] \[lss\.assembly_manager\]: the plant is gone", (out / "launch.log").read_text()
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["end_reason"] == "the plant is gone" and summary["end_code"] == 1, summary
    assert proc.returncode != 0
    assert "the plant is gone" in (out / "launch.log").read_text()
    counts = {}
    with AnyReader([out / "bag"]) as reader:
        for con, _, _raw in reader.messages():
            counts[con.topic] = counts.get(con.topic, 0) + 1
    assert counts["/lss/plant/step"] > 100  # the default bag: every y and ydot of each step in one message
    assert processes_in_domain(domain) == []


def test_bad_input_fails_before_anything_starts(tmp_path, domain, isolated_db):
    cases = {
        "missing_type.yaml": ("plan:\n  name: x\n  stages: [{type: no_such_truss}]\n  t_end: 1.0\n", "no_such_truss"),
        "malformed.yaml": ("plan:\n  name: x\n  t_end: [1.0\n", "YAML syntax error"),
        "range.yaml": ("plan:\n  name: x\n  sequence: c5\n  t_end: 1.0\n  rho_inf: 1.5\n", "rho_inf"),
    }
    for name, (text, expected) in cases.items():
        path = tmp_path / name
        path.write_text(text)
        res = subprocess.run(
            [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(path), "--out", str(tmp_path / name[:-5])],
            env=ros_env(domain, LSS_DATABASE=isolated_db),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert res.returncode == 2 and expected in res.stderr and name in res.stderr, (name, res.stderr)
        assert not (tmp_path / name[:-5] / "launch.log").exists()
    assert processes_in_domain(domain) == []
