"""Pause, resume and stop during a run (issue 12 items 6 and 7)."""

import json
import threading

import pytest
from system_runs import start_run
from test_distributed_run import C5_SHORT, _assert_equal_to_offline, _logs
from waiting import wait_for_exit

from lss_core.auth import Signer
from lss_core.offline import simulate_plan

# Long enough (2000 steps) that a pause asked for at step 60 arrives while the run goes on.
C5_LONG = C5_SHORT.replace("t_end: 2.5", "t_end: 20.0")


def _signed(command, key, service):
    from lss_msgs.srv import ManagerControl

    from lss_ros import message_auth

    return message_auth.sign(Signer(key), ManagerControl.Request(command=command), service)


def _call(domain, service, command, key, request=None):
    """A signed lss_msgs/srv/ManagerControl call (or ``request`` as it is); returns (ok, message)."""
    import rclpy
    from lss_msgs.srv import ManagerControl
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from lss_ros import message_auth

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("test_operator", context=ctx)
    try:
        client = node.create_client(ManagerControl, service)
        assert client.wait_for_service(timeout_sec=20), f"{service} did not appear"
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        future = client.call_async(
            request or message_auth.sign(Signer(key), ManagerControl.Request(command=command), service)
        )
        ex.spin_until_future_complete(future, timeout_sec=20)
        res = future.result()
        assert res is not None, f"{service} {command}: no answer"
        return res.ok, res.message
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def _start(tmp_path, domain, processes, isolated_db, plan_text=C5_SHORT):
    run = start_run(tmp_path, domain, processes, isolated_db, plan_text)
    return run.plan, run.db, run.key, run.collector, run.procs


def _assert_it_stays_paused(collector, after: str) -> None:
    """Once a pause was accepted: the plant reports "paused", then takes no step for longer than the
    command timeout (1 s)."""
    # The plant reports "paused" while paused (its status, every second, after the "paused at step k"
    # it sends at once); what it published before has arrived by then, so the newest step seen is the
    # step it is paused at.
    seen = len(collector.diagnostics)
    collector.wait_for(
        lambda: any(st.message == "paused" for d in collector.diagnostics[seen:] for st in d.status),
        10,
        f"the plant's 'paused' status after {after}",
    )
    paused_at = collector.latest_step()
    # Paused for longer than the command timeout (1 s): no step, and no timeout, meanwhile.
    quiet = threading.Event()
    assert not quiet.wait(1.5)  # the pause itself: the test holds the run paused this long on purpose
    assert collector.latest_step() == paused_at


@pytest.mark.parametrize("service", ["/lss/plant/control", "/lss/assembly_manager/control"])
def test_pause_and_resume_leave_the_run_equal_to_the_offline_loop(tmp_path, domain, processes, isolated_db, service):
    plan, db, key, collector, procs = _start(tmp_path, domain, processes, isolated_db, C5_LONG)
    try:
        collector.wait_for_step(60, timeout=60)
        pause = _signed("pause", key, service)
        assert _call(domain, service, "pause", key, pause)[0]
        _assert_it_stays_paused(collector, "the pause")
        assert _call(domain, service, "resume", key)[0]
        # The same signed pause, captured and sent again (a peer that recorded it): refused, the run goes on.
        ok, message = _call(domain, service, "pause", key, pause)
        assert not ok and "replayed" in message, message
        codes = wait_for_exit(procs, 120, "the run's exit", detail=lambda: _logs(tmp_path))
        assert codes == [0, 0], _logs(tmp_path)
        collector.wait_for_run_end(tmp_path / "summary.json")
    finally:
        collector.close()
    assert not collector.duplicates  # every step's messages exactly once
    assert "no command from controller" not in _logs(tmp_path)
    _assert_equal_to_offline(simulate_plan(plan, db.load_model), collector)


def _lss_control(domain, tmp_path, *args):
    """``lss control ARGS`` against the run's domain with its key; returns (exit code, output)."""
    import os
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "control", *args, "--key", str(tmp_path / "run.key")],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    return out.returncode, out.stdout + out.stderr


def test_lss_control_pauses_and_resumes_a_run_and_it_stays_equal_to_the_offline_loop(
    tmp_path, domain, processes, isolated_db
):
    """What a user runs (``lss control pause``, ``lss control resume``), not the test's own service calls."""
    plan, db, _key, collector, procs = _start(tmp_path, domain, processes, isolated_db, C5_LONG)
    try:
        collector.wait_for_step(60, timeout=60)
        code, text = _lss_control(domain, tmp_path, "pause")
        assert code == 0 and text.startswith("ok"), text
        _assert_it_stays_paused(collector, "lss control pause")
        code, text = _lss_control(domain, tmp_path, "resume", "--node", "plant")
        assert code == 0 and text.startswith("ok"), text
        codes = wait_for_exit(procs, 120, "the run's exit", detail=lambda: _logs(tmp_path))
        assert codes == [0, 0], _logs(tmp_path)
        collector.wait_for_run_end(tmp_path / "summary.json")
    finally:
        collector.close()
    assert not collector.duplicates
    assert "no command from controller" not in _logs(tmp_path)
    _assert_equal_to_offline(simulate_plan(plan, db.load_model), collector)


def test_lss_control_without_a_run_says_so_and_exits_1(tmp_path, domain):
    (tmp_path / "run.key").write_text("00" * 32)
    (tmp_path / "run.key").chmod(0o600)  # a key others may read is refused
    code, text = _lss_control(domain, tmp_path, "pause", "--timeout", "0.5")
    assert code == 1 and "nothing answers /lss/plant/control" in text, text


def test_stop_is_final(tmp_path, domain, processes, isolated_db):
    _plan, _db, key, collector, procs = _start(tmp_path, domain, processes, isolated_db, C5_LONG)
    try:
        collector.wait_for_step(20, timeout=60)
        ok, message = _call(domain, "/lss/plant/control", "stop", key)
        assert ok and "stopped at step" in message
        stopped_at = int(message.rsplit(" ", 1)[-1])
        codes = wait_for_exit(procs[:1], 30, "the plant's exit after stop", detail=lambda: _logs(tmp_path))
        assert codes == [0]
    finally:
        collector.close()
    assert collector.latest_step() <= stopped_at
    summary_file = tmp_path / "summary.json"
    wait_for_exit(procs[1:], 30, "the manager's exit once the plant is gone", detail=lambda: _logs(tmp_path))
    if summary_file.exists():
        assert json.loads(summary_file.read_text())["steps"] <= stopped_at + 1
