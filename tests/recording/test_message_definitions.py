"""ros2msg schema texts and type hashes from the installed interface files."""

from __future__ import annotations

import re

import pytest

from lss_bag import message_definitions as md

SEP = "=" * 80

# Written out by hand from msgs_config/msg and the std_msgs / builtin_interfaces
# .msg files of ros-jazzy-common-interfaces 5.3.6 (one line per line; the Time.msg
# line with a trailing blank is kept as it is in the installed file). Order as
# rosbag2_storage_mcap writes it: the type itself, then the dependencies depth
# first, each once, the dependencies of one message in sorted order.
EXPECTED_ASSEMBLY_STATE = "\n".join(
    [
        "# State of the assembly; published latched (TRANSIENT_LOCAL durability).",
        "std_msgs/Header header      # stamp = simulation time",
        "uint32 stage                # current stage (number of attached substructures)",
        "SubstructureInfo[] substructures  # attached substructures, in index order",
        "float64 stage_started_at    # s, simulation time at which this stage started",
        "string plan                 # name of the assembly plan (sequence) being run",
        "bool finished               # true once the plan is complete",
        "string plan_hash            # sha256 (hex) of the run's resolved plan file (DIR/plan.resolved.yaml, lss_core.resolved_plan)",
        "uint8[16] mac               # HMAC-SHA256 (first 16 bytes) under the run key (lss_core.auth); zeros: unauthenticated run",
        "",
        "================================================================================",
        "MSG: lss_msgs/SubstructureInfo",
        "# One assembled substructure, as part of AssemblyState.",
        "uint32 index                # substructure index, 1-based",
        "string type_name            # substructure type in the database (e.g. truss_bay13)",
        "uint32[] neighbours         # 1-based indices of the adjacent substructures",
        "float64 x_offset            # m, x position of the substructure root frame in the assembly",
        "float64 attached_at         # s, simulation time at which it was attached",
        "",
        "================================================================================",
        "MSG: std_msgs/Header",
        "# Standard metadata for higher-level stamped data types.",
        "# This is generally used to communicate timestamped data",
        "# in a particular coordinate frame.",
        "",
        "# Two-integer timestamp that is expressed as seconds and nanoseconds.",
        "builtin_interfaces/Time stamp",
        "",
        "# Transform frame with which this data is associated.",
        "string frame_id",
        "",
        "================================================================================",
        "MSG: builtin_interfaces/Time",
        "# This message communicates ROS Time defined here:",
        "# https://design.ros2.org/articles/clock_and_time.html",
        "",
        "# The seconds component, valid over all int32 values.",
        "int32 sec",
        "",
        "# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component. ",
        "# e.g.",
        "# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}",
        "# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}",
        "uint32 nanosec",
        "",
    ]
)


def test_assembly_state_schema_text_matches_hand_written():
    text = md.message_definition_text("lss_msgs/msg/AssemblyState")
    assert text == EXPECTED_ASSEMBLY_STATE
    # the short form names the same type
    assert md.message_definition_text("lss_msgs/AssemblyState") == text


def test_each_dependency_once_with_an_80_character_separator():
    text = md.message_definition_text("lss_msgs/msg/AssemblyState")
    separators = [line for line in text.splitlines() if set(line) == {"="}]
    assert separators and all(len(line) == 80 for line in separators)
    names = re.findall(r"^MSG: (\S+)$", text, flags=re.M)
    assert names == ["lss_msgs/SubstructureInfo", "std_msgs/Header", "builtin_interfaces/Time"]
    # every MSG line directly follows a separator line
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("MSG: "):
            assert lines[i - 1] == SEP


def test_measurement_schema_has_header_and_time_once():
    text = md.message_definition_text("lss_msgs/msg/SubstructureMeasurement")
    assert text.startswith("# Measurement of one assembled substructure")
    assert re.findall(r"^MSG: (\S+)$", text, flags=re.M) == ["std_msgs/Header", "builtin_interfaces/Time"]


def test_type_hash_from_installed_json_and_class_import():
    value = md.type_description_hash("lss_msgs/msg/AssemblyState")
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", value)
    assert md.type_description_hash("std_msgs/msg/String") != value
    cls = md.import_message_class("lss_msgs/msg/AssemblyState")
    assert cls.__name__ == "AssemblyState" and cls.__module__.startswith("lss_msgs.msg")


def test_field_types_resolved(tmp_path, monkeypatch):
    """Arrays, bounded strings, constants, same-package short names and Header."""
    share = tmp_path / "share"
    (share / "pkg_a" / "msg").mkdir(parents=True)
    (share / "pkg_b" / "msg").mkdir(parents=True)
    (share / "pkg_a" / "msg" / "Top.msg").write_text(
        "# comment naming a Type that is not a field\n"
        "Header header\n"
        "uint8 MODE_A=1\n"
        "string<=10 short_name\n"
        "string<=10[<=3] names\n"
        "int32[<=5] bounded\n"
        "float64[9] fixed\n"
        "Item[] items\n"
        "pkg_b/Other other  # comment\n"
        "pkg_b/Other[2] others\n"
    )
    (share / "pkg_a" / "msg" / "Item.msg").write_text("pkg_b/Other other\nwstring w\n")
    (share / "pkg_b" / "msg" / "Other.msg").write_text("bool flag\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    md.message_definition_text.cache_clear()
    md._read_text.cache_clear()
    try:
        text = md.message_definition_text("pkg_a/msg/Top")
    finally:
        md.message_definition_text.cache_clear()
        md._read_text.cache_clear()
    assert re.findall(r"^MSG: (\S+)$", text, flags=re.M) == [
        "pkg_a/Item",
        "pkg_b/Other",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    ]
    assert text.count("MSG: pkg_b/Other") == 1
    assert md.dependencies("Header h\nstring<=4 s\nuint8[] data\n", "x") == ["std_msgs/Header"]


def test_unknown_type_is_reported():
    with pytest.raises(md.MessageDefinitionNotFound, match="NoSuchType"):
        md.message_definition_text("lss_msgs/msg/NoSuchType")
    with pytest.raises(ValueError):
        md.split_type_name("not a type")
