"""Bags of real runs, read from outside by both independent readers."""

import os
import signal
import subprocess
import sys

from conftest import ros_env
from test_faults import _pid_of, _wait_for_steps
from test_lss_run import processes_in_domain
from waiting import wait_for_processes_gone

C18 = """
plan:
  name: c18
  sequence: v18
  t_end: 1.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""


def _counts_rosbags(bag):
    from rosbags.highlevel import AnyReader

    counts = {}
    with AnyReader([bag]) as reader:
        for con, _, raw in reader.messages():
            reader.deserialize(raw, con.msgtype)  # every message decodes
            counts[con.topic] = counts.get(con.topic, 0) + 1
    return counts


def _counts_mcap_ros2(bag):
    from mcap_ros2.reader import read_ros2_messages

    counts = {}
    for path in sorted(bag.glob("*.mcap")):
        for m in read_ros2_messages(str(path)):
            counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
    return counts


def test_an_18_substructure_run_with_its_streams_is_read_in_full_by_both_readers(tmp_path, domain, isolated_db):
    plan = tmp_path / "c18.yaml"
    plan.write_text(C18)
    out = tmp_path / "run"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "lss_cli.main",
            "run",
            "--plan",
            str(plan),
            "--out",
            str(out),
            "--deploy",
            "composed",
            "--no-plots",
            "--record-streams",
        ],
        env=ros_env(domain, LSS_DATABASE=isolated_db),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    a, b = _counts_rosbags(out / "bag"), _counts_mcap_ros2(out / "bag")
    assert a == b
    steps = 101  # t = 0 .. 1 s at 100 Hz
    for i in range(1, 19):
        assert a[f"/lss/substructure_{i}/measurement"] == steps
        assert a[f"/lss/substructure_{i}/control"] == steps
    assert a["/lss/plant/step"] == a["/lss/assembly_manager/step_ack"] == a["/clock"] == steps
    assert a["/lss/visualization"] == 11  # 10 Hz of simulation time
    import yaml

    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]} == a


def test_a_recorder_killed_mid_run_leaves_a_bag_that_reads_after_reindex(tmp_path, domain, isolated_db):
    from rosbags.highlevel import AnyReader

    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", "c5", "--out", str(out), "--no-plots"],
        env=ros_env(domain, LSS_DATABASE=isolated_db),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        _wait_for_steps(domain, 1500)
        os.kill(_pid_of(r"sim_node.recorder_node import main|/recorder ", domain), signal.SIGKILL)
        proc.wait(240)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(30)
    bag = out / "bag"
    assert not (bag / "metadata.yaml").exists()
    res = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "bag", "reindex", str(bag)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stdout + res.stderr
    first = []
    with AnyReader([bag]) as reader:
        for con, _, raw in reader.messages():
            if con.topic == "/lss/plant/step":
                first.append(reader.deserialize(raw, con.msgtype).step)
    assert len(first) > 100 and first[:10] == list(range(10))
    wait_for_processes_gone(lambda: processes_in_domain(domain), 10, "the end of every process of the run")
    assert processes_in_domain(domain) == []
