"""Issue 12 item 22: a small ``--split-size`` and the QoS text of ``lss bag info`` (no DDS)."""

from __future__ import annotations

import warnings

import pytest

from lss_bag import Rosbag2McapWriter, qos_profile_dict, qos_profiles_yaml, read_metadata
from lss_cli.bag import format_qos
from lss_cli.main import build_parser

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from std_msgs.msg import String  # noqa: E402

with warnings.catch_warnings():  # the module warns that it is deprecated (it still works)
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages

# mcap_ros2 parses message definitions with lark, which imports the deprecated sre_parse
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")


def test_a_split_size_below_one_chunk_gives_one_chunk_per_file_not_one_message(tmp_path):
    # Each new file starts with the header, two rosbag2 records' worth of metadata and the schemas, already more
    # than 1024 bytes: splitting on those alone gave every message after the first chunk a file of its own.
    bag = tmp_path / "small"
    n, chunk = 600, 4096
    with Rosbag2McapWriter(bag, split_size=1024, chunk_size=chunk, compression="none") as writer:
        writer.add_topic("/a", "std_msgs/msg/String", qos_profiles_yaml([qos_profile_dict(depth=10)]))
        for i in range(n):
            writer.write("/a", rclpy_serialization.serialize_message(String(data=f"{i:05d}" + "x" * 40)), 1000 + i)
    info = read_metadata(bag)
    counts = [f["message_count"] for f in info["files"]]
    assert sum(counts) == n == info["message_count"]
    per_chunk = chunk // 60  # a message is about 60 bytes uncompressed (CDR plus its record)
    assert all(c >= per_chunk // 2 for c in counts[:-1]), counts
    assert len(counts) <= 2 * n // per_chunk + 1
    seen = [int(m.ros_msg.data[:5]) for f in info["relative_file_paths"] for m in read_ros2_messages(str(bag / f))]
    assert seen == list(range(n))


def test_info_qos_text_names_the_history_when_there_is_no_depth():
    latched = qos_profile_dict(history="unknown", depth=0, reliability="reliable", durability="transient_local")
    keep_all = qos_profile_dict(history="keep_all", reliability="best_effort")
    assert format_qos([qos_profile_dict(depth=10)]) == "QoS: reliable, volatile, depth 10"
    assert format_qos([latched, keep_all]) == (
        "QoS: reliable, transient_local, history unknown; best_effort, volatile, history keep_all"
    )


def _help(*path: str) -> str:
    parser = build_parser()
    for name in path:
        action = next(a for a in parser._actions if getattr(a, "choices", None) and name in a.choices)
        parser = action.choices[name]
    return " ".join(parser.format_help().split())


def test_help_texts_say_what_info_prints_and_when_a_size_split_happens():
    info = _help("bag", "info")
    assert "'depth N' for keep_last history or 'history NAME'" in info
    record = _help("bag", "record")
    assert "when a chunk (768 KiB uncompressed" in record and "one chunk per file" in record
