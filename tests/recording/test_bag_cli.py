"""``lss bag record | info | reindex``.

``info`` and ``reindex`` run in this process on bags written with
Rosbag2McapWriter (no DDS). ``record`` runs ``lss`` in a subprocess, which
starts the recorder node; this process publishes to it. DDS stays on
loopback in $ROS_DOMAIN_ID (tests/conftest.py); the subprocesses inherit both.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lss_bag import Rosbag2McapWriter, qos_profile_dict, qos_profiles_yaml, read_metadata
from lss_cli.bag import format_file_size, recorder_command
from lss_cli.main import build_parser, main

rclpy = pytest.importorskip("rclpy")
from rclpy.serialization import serialize_message  # noqa: E402
from std_msgs.msg import Int32, String  # noqa: E402

# rosbags parses message definitions with lark, which imports the deprecated sre_parse
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

T0 = 1_700_000_000_123_456_789  # ns: Nov 14 2023 22:13:20.123456789 UTC
LSS = [sys.executable, "-c", "import sys; from lss_cli.main import main; sys.exit(main())"]


@pytest.fixture()
def utc(monkeypatch):
    monkeypatch.setenv("TZ", "UTC")
    time.tzset()
    yield
    monkeypatch.undo()
    time.tzset()


def write_bag(directory: Path) -> dict:
    """100 Strings at 100 Hz on /b/chatter, 25 Int32 on /a/count (latched), split every 0.3 s."""
    with Rosbag2McapWriter(directory, split_duration=0.3, compression="zstd") as writer:
        writer.add_topic("/b/chatter", "std_msgs/msg/String", qos_profiles_yaml([qos_profile_dict(depth=10)]))
        writer.add_topic(
            "/a/count",
            "std_msgs/msg/Int32",
            qos_profiles_yaml([qos_profile_dict(depth=1, reliability="reliable", durability="transient_local")]),
        )
        times = []
        for k in range(100):
            t = T0 + k * 10_000_000
            writer.write("/b/chatter", serialize_message(String(data=f"hello {k}")), t)
            times.append(t)
            if k % 4 == 0:
                writer.write("/a/count", serialize_message(Int32(data=k)), t + 1)
                times.append(t + 1)
        files = [p.name for p in writer.files]
    return {"files": files, "start": min(times), "end": max(times), "counts": {"/b/chatter": 100, "/a/count": 25}}


def run_lss(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_prints_ros2_bag_info_format(tmp_path, capsys, utc):
    bag = tmp_path / "demo"
    wrote = write_bag(bag)
    assert len(wrote["files"]) == 4  # 0.99 s of messages, a new file after 0.3 s
    total = sum((bag / f).stat().st_size for f in wrote["files"])
    assert 1024 <= total < 1024**2
    duration = wrote["end"] - wrote["start"]
    assert duration == 990_000_000

    code, out, err = run_lss(capsys, "bag", "info", str(bag))
    assert code == 0 and err == ""
    pad = " " * 19
    expected = [
        "",
        "Files:             demo_0.mcap",
        pad + "demo_1.mcap",
        pad + "demo_2.mcap",
        pad + "demo_3.mcap",
        f"Bag size:          {total / 1024:.1f} KiB",
        "Storage id:        mcap",
        "ROS Distro:        jazzy",
        "Duration:          0.990000000s",
        "Start:             Nov 14 2023 22:13:20.123456789 (1700000000.123456789)",
        "End:               Nov 14 2023 22:13:21.113456789 (1700000001.113456789)",
        "Messages:          125",
        "Topic information: Topic: /a/count | Type: std_msgs/msg/Int32 | Count: 25 | Serialization Format: cdr",
        pad + "  QoS: reliable, transient_local, depth 1",
        pad + "Topic: /b/chatter | Type: std_msgs/msg/String | Count: 100 | Serialization Format: cdr",
        pad + "  QoS: reliable, volatile, depth 10",
        "Service:           0",
        "Service information: ",
        "Readable:          125 messages, 4 file(s) complete (chunk CRCs and decompression checked)",
    ]
    assert out.split("\n")[:-1] == expected and out.endswith("\n")

    code, out, err = run_lss(capsys, "bag", "info", str(bag), "--json")
    assert code == 0
    info = json.loads(out)
    assert info["message_count"] == 125 and info["bag_size"] == total
    assert (info["start_ns"], info["end_ns"], info["duration_ns"]) == (wrote["start"], wrote["end"], duration)
    assert [f["path"] for f in info["files"]] == wrote["files"]
    assert sum(f["message_count"] for f in info["files"]) == 125
    assert {t["name"]: t["message_count"] for t in info["topics"]} == wrote["counts"]
    latched = next(t for t in info["topics"] if t["name"] == "/a/count")
    assert [(q["reliability"], q["durability"], q["depth"]) for q in latched["offered_qos_profiles"]] == [
        ("reliable", "transient_local", 1)
    ]
    assert latched["type"] == "std_msgs/msg/Int32" and latched["type_description_hash"].startswith("RIHS01_")


def test_file_size_format_as_rosbag2():
    assert format_file_size(0) == "0 B"
    assert format_file_size(1023) == "1023 B"
    assert format_file_size(1024) == "1.0 KiB"
    assert format_file_size(16 * 1024**2 + 1) == "16.0 MiB"
    assert format_file_size(3 * 1024**5) == "3072.0 TiB"


def test_reindex_rebuilds_deleted_metadata_and_a_cut_file(tmp_path, capsys):
    bag = tmp_path / "crashed"
    wrote = write_bag(bag)
    code, out, _ = run_lss(capsys, "bag", "info", str(bag), "--json")
    before = json.loads(out)

    (bag / "metadata.yaml").unlink()
    last = bag / wrote["files"][-1]
    with open(last, "r+b") as handle:  # cut the footer and magic, as a SIGKILL during close would
        handle.truncate(last.stat().st_size - 20)
    code, out, err = run_lss(capsys, "bag", "info", str(bag))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert str(bag) in err and "metadata.yaml" in err and f"lss bag reindex {bag}" in err

    code, out, err = run_lss(capsys, "bag", "reindex", str(bag))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == f"reindexed {bag}: 4 file(s), 2 topic(s), 125 messages; metadata.yaml written"
    assert f"  {wrote['files'][0]}: " in out and "(complete)" in out
    assert f"  {last.name}: " in out and "(incomplete: cut short, no summary and footer" in out
    assert "): rewritten with its readable records" in out
    assert "  /a/count [std_msgs/msg/Int32]: 25 messages" in lines
    assert "  /b/chatter [std_msgs/msg/String]: 100 messages" in lines

    code, out, _ = run_lss(capsys, "bag", "info", str(bag), "--json")
    after = json.loads(out)
    for key in ("message_count", "start_ns", "end_ns", "duration_ns", "storage_identifier", "ros_distro", "topics"):
        assert after[key] == before[key], key
    assert [(f["path"], f["message_count"]) for f in after["files"]] == [
        (f["path"], f["message_count"]) for f in before["files"]
    ]


def test_errors_name_the_path_and_exit_2(tmp_path, capsys):
    missing = tmp_path / "nope"
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    empty = tmp_path / "empty"
    empty.mkdir()
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("just: text\n")
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "keep.txt").write_text("mine")
    cases = [
        (["bag", "info", str(missing)], str(missing)),
        (["bag", "info", str(a_file)], str(a_file)),
        (["bag", "info", str(empty)], str(empty)),
        (["bag", "info", str(broken)], str(broken / "metadata.yaml")),
        (["bag", "reindex", str(missing)], str(missing)),
        (["bag", "reindex", str(empty)], str(empty)),
        (["bag", "record", "--out", str(taken), "/x"], str(taken)),
        (["bag", "record", "-a", "/x", "--out", str(tmp_path / "b1")], "-a"),
        (["bag", "record", "--split-size", "10", "--out", str(tmp_path / "b2")], "--split-size"),
        (["bag", "record", "bad topic!", "--out", str(tmp_path / "b3")], "bad topic!"),
    ]
    for argv, named in cases:
        code, _out, err = run_lss(capsys, *argv)
        assert code == 2, argv
        assert err.startswith("lss bag: error: ") and len(err.strip().splitlines()) == 1, err
        assert named in err, (argv, err)
    assert os.listdir(taken) == ["keep.txt"]
    assert not any((tmp_path / b).exists() for b in ("b1", "b2", "b3"))
    assert "reindex" not in run_lss(capsys, "bag", "info", str(empty))[2]  # no .mcap: nothing to reindex


def test_record_command_line():
    parse = build_parser().parse_args
    cmd = recorder_command(
        parse(
            [
                "bag",
                "record",
                "/a",
                "b/c",
                "/lss/**",
                "--out",
                "out",
                "--split-size",
                "4096",
                "--split-duration",
                "2.5",
                "--compression",
                "none",
            ]
        )
    )
    assert cmd[:3] == [sys.executable, "-c", "import sys; from sim_node.recorder_node import main; sys.exit(main())"]
    params = dict(a.split(":=", 1) for a in cmd[cmd.index("--ros-args") + 1 :] if a != "-p")
    assert params == {
        "output": f"'{Path('out').absolute()}'",
        "topics": "['/a','/b/c','/lss/**']",
        "split_size": "4096",
        "split_duration": "2.5",
        "compression": "none",
    }
    params = dict(
        a.split(":=", 1) for a in recorder_command(parse(["bag", "record", "-a", "--out", "o"]))[5:] if a != "-p"
    )
    assert params["all"] == "true" and "topics" not in params and params["compression"] == "zstd"
    params = dict(a.split(":=", 1) for a in recorder_command(parse(["bag", "record", "--out", "o"]))[5:] if a != "-p")
    assert "topics" not in params and "all" not in params  # the recorder's default topics
    assert "record_streams" not in params  # ... without the per-substructure streams
    params = dict(
        a.split(":=", 1) for a in recorder_command(parse(["bag", "record", "--streams", "--out", "o"]))[5:] if a != "-p"
    )
    assert params["record_streams"] == "true"
    params = dict(
        a.split(":=", 1) for a in recorder_command(parse(["bag", "record", "--out", "it's"]))[5:] if a != "-p"
    )
    assert params["output"].endswith("it''s'")  # YAML single quotes


def test_record_options_match_the_recorder():
    from lss_cli import bag
    from sim_node import recorder_node

    assert bag.COMPRESSIONS == recorder_node.COMPRESSIONS
    assert bag.MIN_SPLIT_SIZE == recorder_node.MIN_SPLIT_SIZE


def test_record_via_cli_until_sigint(tmp_path):
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions
    from rosbags.highlevel import AnyReader

    env = dict(os.environ)
    assert env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST" and env.get("ROS_DOMAIN_ID")
    bag = tmp_path / "rec"
    topic, other = "/bag_cli_test/chatter", "/bag_cli_test/ignored"
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bag_cli_test_publisher", context=context)
    log = tmp_path / "record.log"
    proc = None
    try:
        pub = node.create_publisher(String, topic, QoSProfile(depth=100))
        ignored = node.create_publisher(String, other, QoSProfile(depth=100))
        with open(log, "w") as handle:
            proc = subprocess.Popen(
                [*LSS, "bag", "record", topic, "--out", str(bag), "--compression", "none"],
                env=env,
                stdout=handle,
                stderr=subprocess.STDOUT,
            )
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1:  # the recorder subscribed: nothing published is lost
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "timed out waiting for the recorder's subscription"
            time.sleep(0.02)
        n = 50
        start = time.monotonic()
        for k in range(n):  # ~1 s at 50 Hz
            delay = start + k / n - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            pub.publish(String(data=f"message {k}"))
            ignored.publish(String(data="not recorded"))
        time.sleep(0.5)  # let the last ones arrive
        proc.send_signal(signal.SIGINT)  # to lss only: it forwards one SIGINT to the recorder
        code = proc.wait(timeout=30)
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    output = log.read_text()
    assert code == 0, output
    assert "messages on 1 topics" in output  # the recorder's closing line

    info = read_metadata(bag)
    assert [(t["topic_metadata"]["name"], t["message_count"]) for t in info["topics_with_message_count"]] == [
        (topic, n)
    ]
    with AnyReader([bag]) as reader:
        got = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert got == [f"message {k}" for k in range(n)]
