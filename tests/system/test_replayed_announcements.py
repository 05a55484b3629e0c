"""A replay of an earlier run's host announcements and final state neither stalls nor ends an external start-up.

Issue 21, leftover 3. A recorder of an earlier run that used the same ``--key`` (the documented way
for external hosts) holds messages that verify with the key file's key: the earlier hosts'
announcements (an announcement is signed before a host knows any run) and the earlier run's finished
assembly state (it names its run, outside the MAC). Replayed from before a new ``lss host`` and
``lss run --deploy external`` start, they used to

- make the new host exit at once: a host that no run loaded yet took any finished state of the run it
  named as the end of the run it waited for;
- make the manager load into a host incarnation that refuses (an earlier announcement of the same host
  name), or wait for a host that is gone.

Now the manager takes an announcement only once the host it names answers this run's signed
``list_controllers`` naming that incarnation, and a host of no run yet takes a finished state only of
a run that asked it so: the run has its host, equals the offline loop, and the host exits after it.
"""

import json
import secrets
import subprocess
import sys
import time
from pathlib import Path

from conftest import ros_env
from test_distributed_run import C5_SHORT, _assert_equal_to_offline
from test_external_hosts import _host, _run_external, _stop, bag_as_collected
from test_forged_hosts import assert_clean_but_for_the_attack

from lss_core.auth import KEY_FILE_ENV, RUN_ID_ENV, RunKey, Signer, new_run_id
from lss_core.database import open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan

REPLAYER = Path(__file__).with_name("announcement_replayer.py")


def _earlier_runs_messages(key: RunKey, path: Path) -> dict:
    """What a recorder of an earlier run with ``key`` holds, as ``TOPIC HEX`` lines in ``path``: the earlier
    hosts' announcements (signed as ControllerHost.announcement signs, with the key file's key) and the
    earlier run's finished state (signed as its manager signs, for its run id)."""
    from lss_msgs.msg import AssemblyState, ControllerHostAnnouncement, SubstructureInfo
    from rclpy.serialization import serialize_message

    from lss_ros import message_auth, ros_graph

    host = Signer(key)  # an external host before its first load
    earlier = {
        "incarnation": secrets.randbits(63),
        "run_id": new_run_id(),
    }
    lines = []
    for node, incarnation in [
        ("/lss/controller_host_good", earlier["incarnation"]),  # this test's host's name, an earlier process
        ("/lss/controller_host_gone", secrets.randbits(63)),  # a host of the earlier run that is gone
    ]:
        msg = ControllerHostAnnouncement(
            node=node, substructures="1-5", served=[1, 2, 3, 4, 5], incarnation=incarnation
        )
        lines.append((ros_graph.CONTROLLER_HOSTS_TOPIC, serialize_message(message_auth.sign(host, msg))))
    final = AssemblyState(stage=5, plan="c5short", finished=True, stage_started_at=0.4)
    for i in range(1, 6):
        final.substructures.append(
            SubstructureInfo(index=i, type_name="truss_bay13", neighbours=[j for j in (i - 1, i + 1) if 1 <= j <= 5])
        )
    state = message_auth.sign(Signer(key, earlier["run_id"]), final)
    assert state.header.frame_id == earlier["run_id"] and message_auth.authentic(host, state)  # a host may take it
    lines.append((ros_graph.ASSEMBLY_STATE_TOPIC, serialize_message(state)))
    path.write_text("".join(f"{topic} {data.hex()}\n" for topic, data in lines), encoding="ascii")
    return earlier


def test_a_replayed_earlier_runs_announcements_and_final_state_neither_stall_nor_end_the_start(
    tmp_path, domain, isolated_db
):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT)
    key_path = tmp_path / "run.key"
    key = RunKey.generate()
    key.write(key_path)
    recorded = tmp_path / "earlier_run.txt"
    earlier = _earlier_runs_messages(key, recorded)
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    env.pop(RUN_ID_ENV, None)
    replayer_env = dict(env)
    replayer_env.pop(KEY_FILE_ENV, None)  # a recorder: it holds the messages, not the key
    replayer = subprocess.Popen(
        [sys.executable, str(REPLAYER), str(recorded), str(domain), "20", "300"],
        env=replayer_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    hosts = []
    try:
        assert replayer.stdout.readline().strip() == "started"
        time.sleep(1.5)  # the replayed messages are on the domain before the host and the run
        hosts = [_host(key_path, "1-5", "controller_host_good", domain, env, tmp_path / "good.log")]
        time.sleep(3.0)  # long enough for the host to take the replayed final state, as it used to
        assert hosts[0].poll() is None, (tmp_path / "good.log").read_text()[-3000:]
        out = tmp_path / "run"
        code, output = _run_external(plan_file, key_path, out, env, 300, "--record-streams", "--host-wait", "30")
        assert code in (0, 1), output[-6000:]
        assert hosts[0].wait(30) == 0  # it exits with the run it served
        assert replayer.poll() is None  # the replay lasted the whole run
    finally:
        _stop(hosts)
        replayer.kill()
    summary = json.loads((out / "summary.json").read_text())
    # The replayer's writer on /lss/assembly_state is a foreign writer: the run says it was attacked (exit 1),
    # and nothing else degraded it.
    assert_clean_but_for_the_attack(code, output, summary)
    assert summary["controller_hosts"] == {"/lss/controller_host_good": "1-5"}
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    col = bag_as_collected(out / "bag")
    assert len(col.measurements) == offline.y.size and len(col.commands) == offline.u.size
    _assert_equal_to_offline(offline, col)
    # Said, once per host and incarnation or run, not once per replayed message.
    ignored = [line for line in output.splitlines() if "ignored the announcement of controller host" in line]
    assert any(f"/lss/controller_host_good (incarnation {earlier['incarnation']})" in line for line in ignored), ignored
    assert len(ignored) == 1, ignored
    host_log = (tmp_path / "good.log").read_text()
    said = [line for line in host_log.splitlines() if "ignored the finished state of run" in line]
    assert len(said) == 1 and earlier["run_id"] in said[0], host_log[-3000:]
