"""Rosbag2McapWriter and reindex: bags that rosbags and mcap-ros2-support read.

The CDR bytes are produced by rclpy.serialization.serialize_message (no DDS
traffic); the bags are read back with rosbags (AnyReader, its metadata parser,
its bare-.mcap reader) and with mcap_ros2.reader.read_ros2_messages, and the
MCAP records are checked against what rosbag2_storage_mcap writes.
"""

from __future__ import annotations

import array
import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from lss_bag import (
    INT64_MAX,
    Rosbag2McapWriter,
    qos_profile_dict,
    qos_profiles_yaml,
    read_metadata,
    reindex,
)
from lss_bag import message_definitions as md

rclpy_serialization = pytest.importorskip("rclpy.serialization")
lss_msgs = pytest.importorskip("lss_msgs.msg")

from mcap.exceptions import EndOfFile, McapError  # noqa: E402
from mcap.reader import NonSeekingReader, make_reader  # noqa: E402

with warnings.catch_warnings():  # the module warns that it is deprecated (it still works)
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag2 import Reader as Rosbag2Reader  # noqa: E402
from rosbags.rosbag2.errors import ReaderError  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String  # noqa: E402

serialize_message = rclpy_serialization.serialize_message

# rosbags parses message definitions with lark, which imports the deprecated sre_parse
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

RELIABLE = qos_profile_dict(history="keep_last", depth=100, reliability="reliable", durability="volatile")
LATCHED = qos_profile_dict(
    history=3,
    depth=0,
    reliability=1,
    durability=1,
    deadline_ns=None,
    lifespan_ns=None,
    liveliness_lease_duration_ns=None,
)
T0 = 1_700_000_000_000_000_000


def assert_same(expected, actual, path="msg"):
    """Field by field: an rclpy message against a rosbags / mcap_ros2 decoded one."""
    if hasattr(expected, "get_fields_and_field_types"):
        for name in expected.get_fields_and_field_types():
            assert_same(getattr(expected, name), getattr(actual, name), f"{path}.{name}")
    elif isinstance(expected, (list, tuple, array.array, np.ndarray)):
        expected, actual = list(expected), list(actual)
        assert len(expected) == len(actual), path
        for i, (e, a) in enumerate(zip(expected, actual)):
            assert_same(e, a, f"{path}[{i}]")
    else:
        assert expected == actual, f"{path}: {expected!r} != {actual!r}"


def sample_messages():
    """(topic, type, rclpy message) of several lss_msgs and std_msgs types."""
    msgs = []
    for k in range(5):
        m = lss_msgs.SubstructureMeasurement(stage=2, substructure=k % 2 + 1, step=10 + k, y=1e-3 * k, ydot=-0.5 * k)
        m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = k, 1000 * k, "world"
        m.tip_z, m.tip_zdot = 0.25 + k, -1.5e-7 * k
        msgs.append(("/lss/substructure_1/measurement", "lss_msgs/msg/SubstructureMeasurement", m))
    state = lss_msgs.AssemblyState(stage=2, stage_started_at=5.0, plan="assembly10", finished=False)
    state.substructures = [
        lss_msgs.SubstructureInfo(index=1, type_name="truss_bay13", neighbours=[2], x_offset=0.0, attached_at=0.0),
        lss_msgs.SubstructureInfo(index=2, type_name="truss_bay13", neighbours=[1], x_offset=19.5, attached_at=5.0),
    ]
    msgs.append(("/lss/assembly_state", "lss_msgs/msg/AssemblyState", state))
    for k in range(3):
        c = lss_msgs.ControlCommand(substructure=1, step=10 + k, u=-0.125 * k, law="pd_consensus")
        msgs.append(("/lss/substructure_1/control", "lss_msgs/msg/ControlCommand", c))
        msgs.append(
            ("/lss/assembly_manager/step_ack", "lss_msgs/msg/StepAck", lss_msgs.StepAck(step=10 + k, finish=k == 2))
        )
    msgs.append(("/chatter", "std_msgs/msg/String", String(data="héllo wörld")))
    arr = Float64MultiArray(data=[1.0, -2.5, 3.25])
    arr.layout.dim = [MultiArrayDimension(label="x", size=3, stride=3)]
    msgs.append(("/array", "std_msgs/msg/Float64MultiArray", arr))
    return msgs


def write_sample_bag(directory: Path, **options):
    msgs = sample_messages()
    with Rosbag2McapWriter(directory, **options) as writer:
        for topic, type_name, _ in msgs:
            qos = [LATCHED] if topic == "/lss/assembly_state" else [RELIABLE]
            writer.add_topic(topic, type_name, qos_profiles_yaml(qos), md.type_description_hash(type_name))
        for i, (topic, _, msg) in enumerate(msgs):
            writer.write(topic, serialize_message(msg), T0 + i * 1_000_000, T0 + i * 1_000_000 - 500)
    return msgs


def test_round_trip_rosbags_anyreader(tmp_path):
    bag = tmp_path / "rt"
    msgs = write_sample_bag(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "rt_0.mcap"]
    with AnyReader([bag]) as reader:
        got = [(c.topic, c.msgtype, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert len(got) == len(msgs)
    for i, ((topic, type_name, msg), (g_topic, g_type, g_time, g_msg)) in enumerate(zip(msgs, got)):
        assert (g_topic, g_type, g_time) == (topic, type_name, T0 + i * 1_000_000)
        assert_same(msg, g_msg)


def test_round_trip_mcap_ros2(tmp_path):
    bag = tmp_path / "rt"
    msgs = write_sample_bag(bag)
    got = list(read_ros2_messages(str(bag / "rt_0.mcap")))
    assert len(got) == len(msgs)
    for i, ((topic, type_name, msg), item) in enumerate(zip(msgs, got)):
        assert item.channel.topic == topic and item.schema.name == type_name
        assert item.log_time_ns == T0 + i * 1_000_000
        assert item.publish_time_ns == T0 + i * 1_000_000 - 500
        assert_same(msg, item.ros_msg)


def test_metadata_yaml_counts_and_rosbags_metadata_parser(tmp_path):
    bag = tmp_path / "meta"
    msgs = write_sample_bag(bag)
    info = read_metadata(bag)
    expected = {}
    for topic, _, _ in msgs:
        expected[topic] = expected.get(topic, 0) + 1
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts == expected
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["message_count"] == len(msgs)
    assert info["relative_file_paths"] == ["meta_0.mcap"]
    assert info["files"] == [
        {
            "path": "meta_0.mcap",
            "starting_time": {"nanoseconds_since_epoch": T0},
            "duration": {"nanoseconds": (len(msgs) - 1) * 1_000_000},
            "message_count": len(msgs),
        }
    ]
    assert info["starting_time"] == {"nanoseconds_since_epoch": T0}
    assert info["duration"] == {"nanoseconds": (len(msgs) - 1) * 1_000_000}
    assert info["compression_format"] == "" and info["compression_mode"] == "" and info["custom_data"] is None
    topic = next(t for t in info["topics_with_message_count"] if t["topic_metadata"]["name"] == "/lss/assembly_state")
    meta = topic["topic_metadata"]
    assert meta["type"] == "lss_msgs/msg/AssemblyState" and meta["serialization_format"] == "cdr"
    assert meta["type_description_hash"] == md.type_description_hash("lss_msgs/msg/AssemblyState")
    assert meta["offered_qos_profiles"] == [LATCHED]  # v9: a YAML list with policy names

    with Rosbag2Reader(bag) as reader:  # rosbags' own metadata.yaml parser
        assert reader.message_count == len(msgs)
        assert reader.start_time == T0
        assert {c.topic: c.msgcount for c in reader.connections} == expected
        conn = next(c for c in reader.connections if c.topic == "/lss/assembly_state")
        qos = conn.ext.offered_qos_profiles[0]
        assert (qos.history.name, qos.reliability.name, qos.durability.name) == (
            "UNKNOWN",
            "RELIABLE",
            "TRANSIENT_LOCAL",
        )
        assert (qos.deadline.sec, qos.deadline.nsec) == (9223372036, 854775807)
        assert sum(1 for _ in reader.messages()) == len(msgs)


def test_mcap_records_are_rosbag2s(tmp_path):
    bag = tmp_path / "rec"
    msgs = write_sample_bag(bag)
    with open(bag / "rec_0.mcap", "rb") as handle:
        reader = make_reader(handle)
        header = reader.get_header()
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
    assert header.profile == "ros2"
    types = {type_name for _, type_name, _ in msgs}
    assert sorted(s.name for s in summary.schemas.values()) == sorted(types)  # one schema per type
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == md.message_definition_text(schema.name)
    assert len(summary.channels) == len({t for t, _, _ in msgs})
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert channel.metadata["topic_type_hash"] == md.type_description_hash(summary.schemas[channel.schema_id].name)
        assert channel.metadata["offered_qos_profiles"].startswith("- history: ")
    rosbag2 = [r for r in records if r.name == "rosbag2"]
    assert len(rosbag2) == 2  # written at open and at close, as rosbag2 does
    assert set(rosbag2[-1].metadata) == {"serialized_metadata"}
    final = yaml.safe_load(rosbag2[-1].metadata["serialized_metadata"])
    assert final == read_metadata(bag)
    first = yaml.safe_load(rosbag2[0].metadata["serialized_metadata"])
    assert first["message_count"] == 0 and first["starting_time"]["nanoseconds_since_epoch"] == INT64_MAX


def test_qos_yaml_text_is_yaml_cpp_dump_of_v9_profiles():
    text = qos_profiles_yaml([RELIABLE, LATCHED])
    assert text == textwrap.dedent(
        """\
        - history: keep_last
          depth: 100
          reliability: reliable
          durability: volatile
          deadline:
            sec: 0
            nsec: 0
          lifespan:
            sec: 0
            nsec: 0
          liveliness: automatic
          liveliness_lease_duration:
            sec: 0
            nsec: 0
          avoid_ros_namespace_conventions: false
        - history: unknown
          depth: 0
          reliability: reliable
          durability: transient_local
          deadline:
            sec: 9223372036
            nsec: 854775807
          lifespan:
            sec: 9223372036
            nsec: 854775807
          liveliness: automatic
          liveliness_lease_duration:
            sec: 9223372036
            nsec: 854775807
          avoid_ros_namespace_conventions: false"""
    )
    assert qos_profiles_yaml([]) == "[]"


def read_file_alone(path: Path):
    """Messages of one .mcap file by both readers, without metadata.yaml."""
    with Rosbag2Reader(path) as reader:  # rosbags reads a bare .mcap file too
        rosbags_times = [t for _, t, _ in reader.messages()]
        channels = {c.topic for c in reader.connections}
    ros2 = [(m.channel.topic, m.log_time_ns, m.ros_msg.data) for m in read_ros2_messages(str(path))]
    assert [t for _, t, _ in ros2] == rosbags_times
    return ros2, channels


def write_strings(bag: Path, times, **options):
    with Rosbag2McapWriter(bag, **options) as writer:
        writer.add_topic("/a", "std_msgs/msg/String", qos_profiles_yaml([RELIABLE]))
        writer.add_topic("/b", "std_msgs/msg/String", qos_profiles_yaml([RELIABLE]))
        for i, t in enumerate(times):
            writer.write("/a" if i % 3 else "/b", serialize_message(String(data=f"message {i:05d} " + "x" * 40)), t)
    return read_metadata(bag)


def test_split_by_size_each_file_readable_alone(tmp_path):
    bag = tmp_path / "bysize"
    n = 1500
    info = write_strings(bag, [T0 + i * 1000 for i in range(n)], split_size=8192, chunk_size=2048)
    paths = [bag / p for p in info["relative_file_paths"]]
    assert len(paths) >= 3
    assert [p.name for p in paths] == [f"bysize_{k}.mcap" for k in range(len(paths))]
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(p.name for p in paths)
    seen = []
    for k, (path, file_info) in enumerate(zip(paths, info["files"])):
        messages, channels = read_file_alone(path)
        assert channels == {"/a", "/b"}  # every file has every channel
        assert len(messages) == file_info["message_count"] > 0
        if k < len(paths) - 1:
            assert path.stat().st_size >= 8192
        seen += [int(data.split()[1]) for _, _, data in messages]
    assert seen == list(range(n))
    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == n == info["message_count"]


def test_split_by_duration_each_file_readable_alone(tmp_path):
    bag = tmp_path / "bytime"
    times = [T0 + i * 100_000_000 for i in range(50)]  # 0.1 s apart, 4.9 s in all
    info = write_strings(bag, times, split_duration=1.0)
    # rosbag2's rule: a new file for the message more than 1 s after the file's first
    assert [f["message_count"] for f in info["files"]] == [11, 11, 11, 11, 6]
    for path, file_info in zip(info["relative_file_paths"], info["files"]):
        messages, channels = read_file_alone(bag / path)
        assert channels == {"/a", "/b"}
        assert len(messages) == file_info["message_count"]
        assert file_info["duration"]["nanoseconds"] <= 1_000_000_000
        assert messages[0][1] == file_info["starting_time"]["nanoseconds_since_epoch"]
    with AnyReader([bag]) as reader:
        assert [t for _, t, _ in reader.messages()] == times


CHILD = """
import os, signal, sys
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from lss_bag import Rosbag2McapWriter, qos_profile_dict, qos_profiles_yaml
writer = Rosbag2McapWriter(sys.argv[1], chunk_size=256, split_size=4096)
writer.add_topic("/chatter", "std_msgs/msg/String", qos_profiles_yaml([qos_profile_dict(depth=10)]))
n = int(sys.argv[2])
for i in range(n):
    writer.write("/chatter", serialize_message(String(data="m%d" % i)), 1000 + i)
writer.flush()
for i in range(n, n + 2):  # left in the open chunk: lost with the process
    writer.write("/chatter", serialize_message(String(data="m%d" % i)), 1000 + i)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_sigkill_leaves_a_bag_readable_after_reindex(tmp_path):
    bag = tmp_path / "killed"
    n = 300
    proc = subprocess.run([sys.executable, "-c", CHILD, str(bag), str(n)], timeout=60, capture_output=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
    assert not (bag / "metadata.yaml").exists()
    paths = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    assert len(paths) >= 3  # split files closed before the kill, and the one cut by it
    *closed, cut = paths

    # The closed files are complete ...
    before = [m.ros_msg.data for path in closed for m in read_ros2_messages(str(path))]
    # ... the cut one has no footer, so seeking readers refuse it ...
    # (the bytes where the footer belongs are message-index bytes: read as a record, its length is absurd)
    with pytest.raises(McapError, match="record has length"):
        list(read_ros2_messages(str(cut)))
    with pytest.raises(ReaderError, match="File end magic is invalid"), Rosbag2Reader(cut) as reader:
        list(reader.messages())
    # ... but a linear reader gets every complete chunk: all flushed messages, then the end of the file mid-record.
    with open(cut, "rb") as handle, pytest.raises(EndOfFile):
        for _, _, message in NonSeekingReader(handle).iter_messages(log_time_order=False):
            before.append(message.data)
    assert len(before) == n

    info = reindex(bag)
    assert info["message_count"] == n == sum(f["message_count"] for f in info["files"])
    assert info["relative_file_paths"] == [p.name for p in paths]
    assert info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"] == [
        qos_profile_dict(depth=10)
    ]
    assert read_metadata(bag) == info
    got = [m.ros_msg.data for path in paths for m in read_ros2_messages(str(path))]
    assert got == [f"m{i}" for i in range(n)]
    with AnyReader([bag]) as reader:
        data = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
        assert {c.topic for c in reader.connections} == {"/chatter"}
    assert data == got
    assert not list(bag.glob("*.recovering"))


def test_reindex_of_a_complete_bag_rebuilds_the_same_metadata(tmp_path):
    bag = tmp_path / "whole"
    times = [T0 + i * 100_000_000 for i in range(30)]
    original = write_strings(bag, times, split_duration=1.0)
    contents = {p.name: p.read_bytes() for p in bag.glob("*.mcap")}
    (bag / "metadata.yaml").unlink()
    rebuilt = reindex(bag)
    assert rebuilt == original
    assert {p.name: p.read_bytes() for p in bag.glob("*.mcap")} == contents  # files untouched


def test_empty_bag_and_refusals(tmp_path):
    bag = tmp_path / "empty"
    writer = Rosbag2McapWriter(bag)
    writer.add_topic("/a", "std_msgs/msg/String", "")
    writer.close()
    writer.close()  # idempotent
    info = read_metadata(bag)
    assert info["message_count"] == 0 and info["starting_time"]["nanoseconds_since_epoch"] == INT64_MAX
    assert info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"] == []
    with AnyReader([bag]) as reader:
        assert list(reader.messages()) == []
    with pytest.raises(ValueError, match="closed"):
        writer.write("/a", b"", 1)
    with pytest.raises(FileExistsError, match="not empty"):
        Rosbag2McapWriter(bag)
    with pytest.raises(ValueError, match="split_size"):
        Rosbag2McapWriter(tmp_path / "x", split_size=100)
    with pytest.raises(ValueError, match="compression"):
        Rosbag2McapWriter(tmp_path / "y", compression="bz2")
    empty_dir = tmp_path / "existing_empty"
    empty_dir.mkdir()
    with Rosbag2McapWriter(empty_dir, compression="none") as writer:
        writer.add_topic("/a", "std_msgs/msg/String", "")
        with pytest.raises(KeyError):
            writer.write("/unknown", b"", 1)
    assert sorted(os.listdir(empty_dir)) == ["existing_empty_0.mcap", "metadata.yaml"]
    with open(empty_dir / "existing_empty_0.mcap", "rb") as handle:
        assert all(ci.compression == "" for ci in make_reader(handle).get_summary().chunk_indexes)
