"""The content of a rosbag2 bag's ``metadata.yaml`` (version 9) and its QoS profiles.

As ``rosbags.rosbag2.metadata`` does, the YAML shapes are TypedDicts
(:class:`BagMetadata` and the nodes inside it), and one function,
:func:`qos_profiles_yaml`, dumps QoS profiles in the form of metadata
version 9 (policies by name, durations as ``{sec, nsec}``). The node names
and their order are those of rosbag2 Jazzy's YAML encoder
(rosbag2_storage ``yaml.hpp`` / ``qos.cpp``).

All YAML goes through :func:`yaml.safe_dump` (rosbag2 reads any valid YAML).
The same text is used twice, and it must be the same both times: the MCAP
channel metadata ``offered_qos_profiles`` holds :func:`qos_profiles_yaml` of
a topic's profiles and ``metadata.yaml`` holds the same profiles as a YAML
list. A reader that compares the two (rosbags) silently yields no messages
for a topic whose two QoS descriptions differ, so both are made from one
normalized list (:func:`parse_qos_profiles`).

This module needs only PyYAML (no ``mcap``).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import yaml

from lss_core.durable_files import fsync_directory

__all__ = [
    "INT64_MAX",
    "METADATA_FILE",
    "METADATA_VERSION",
    "STORAGE_IDENTIFIER",
    "BagMetadata",
    "Duration",
    "FileEntry",
    "FileInformation",
    "QosProfile",
    "StartingTime",
    "TopicEntry",
    "TopicMetadata",
    "TopicWithMessageCount",
    "bag_metadata",
    "default_ros_distro",
    "dump_metadata",
    "parse_qos_profiles",
    "qos_profile_dict",
    "qos_profiles_yaml",
    "read_metadata",
    "write_metadata_file",
]

METADATA_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
METADATA_FILE = "metadata.yaml"
#: ns; rosbag2's "no message yet" start time and RMW_DURATION_INFINITE.
INT64_MAX = 2**63 - 1

# rmw enum values -> the names rmw_qos_*_policy_to_str gives (rosbag2 writes
# "unknown" for the UNKNOWN values), as rosbag2 metadata version 9 stores them.
HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
LIVELINESS = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}
_POLICIES = (("history", HISTORY), ("reliability", RELIABILITY), ("durability", DURABILITY), ("liveliness", LIVELINESS))


# ------------------------------------------------------------- YAML shapes


class Duration(TypedDict):
    """``rmw_time_t``: whole seconds and the nanoseconds below one second."""

    sec: int
    nsec: int


class QosProfile(TypedDict):
    """One offered QoS profile, metadata version 9 (policies by name)."""

    history: str
    depth: int
    reliability: str
    durability: str
    deadline: Duration
    lifespan: Duration
    liveliness: str
    liveliness_lease_duration: Duration
    avoid_ros_namespace_conventions: bool


class TopicMetadata(TypedDict):
    name: str
    type: str  # pkg/msg/Type
    serialization_format: str  # "cdr"
    offered_qos_profiles: list[QosProfile]
    type_description_hash: str  # RIHS01_<64 hex digits>, or "" when unknown


class TopicWithMessageCount(TypedDict):
    topic_metadata: TopicMetadata
    message_count: int


class StartingTime(TypedDict):
    nanoseconds_since_epoch: int


class DurationNs(TypedDict):
    nanoseconds: int


class FileInformation(TypedDict):
    path: str  # relative to the bag directory
    starting_time: StartingTime
    duration: DurationNs
    message_count: int


class BagMetadata(TypedDict):
    """``rosbag2_bagfile_information``, keys in rosbag2's order."""

    version: int
    storage_identifier: str
    duration: DurationNs
    starting_time: StartingTime
    message_count: int
    topics_with_message_count: list[TopicWithMessageCount]
    compression_format: str
    compression_mode: str
    relative_file_paths: list[str]
    files: list[FileInformation]
    custom_data: dict[str, str] | None
    ros_distro: str


# --------------------------------------------------------------------- QoS


def _policy_name(value: Any, names: Mapping[int, str], what: str) -> str:
    if isinstance(value, str):
        name = value.lower()
        if name not in names.values():
            raise ValueError(f"unknown {what} policy {value!r}")
        return name
    number = int(value)
    try:
        return names[number]
    except KeyError:
        raise ValueError(f"unknown {what} policy value {number}") from None


def _duration(ns: int | None) -> Duration:
    """rmw_time_t as rosbag2 writes it; None or >= INT64_MAX is RMW_DURATION_INFINITE."""
    if ns is None or ns >= INT64_MAX:
        ns = INT64_MAX
    ns = max(int(ns), 0)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_profile_dict(
    *,
    history: int | str = "keep_last",
    depth: int = 0,
    reliability: int | str = "reliable",
    durability: int | str = "volatile",
    deadline_ns: int | None = 0,
    lifespan_ns: int | None = 0,
    liveliness: int | str = "automatic",
    liveliness_lease_duration_ns: int | None = 0,
    avoid_ros_namespace_conventions: bool = False,
) -> QosProfile:
    """One QoS profile in rosbag2's metadata-version-9 form (rosbag2_storage qos.cpp).

    Policies may be given as rmw enum values or names; ``depth`` in messages;
    durations in ns (``None`` = infinite, written as
    ``{sec: 9223372036, nsec: 854775807}``).
    """
    return {
        "history": _policy_name(history, HISTORY, "history"),
        "depth": int(depth),
        "reliability": _policy_name(reliability, RELIABILITY, "reliability"),
        "durability": _policy_name(durability, DURABILITY, "durability"),
        "deadline": _duration(deadline_ns),
        "lifespan": _duration(lifespan_ns),
        "liveliness": _policy_name(liveliness, LIVELINESS, "liveliness"),
        "liveliness_lease_duration": _duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def _dump(value: Any) -> str:
    # No line folding (width) and key order kept: the text reads as rosbag2 writes it.
    return yaml.safe_dump(value, sort_keys=False, default_flow_style=False, allow_unicode=True, width=1 << 30)


def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` text of metadata version 9 (rosbags' ``dump_qos_v9``).

    A block sequence of the profiles (``[]`` for none), without a final
    newline, as rosbag2 stores it in the MCAP channel metadata.
    """
    return _dump([dict(p) for p in profiles]).rstrip("\n")


def parse_qos_profiles(text: str, where: str = "offered_qos_profiles") -> list[dict[str, Any]]:
    """QoS profiles from their YAML text, policies normalized to version-9 names.

    Empty text is no profile. ``where`` names the text in the ValueError raised
    for text that is not a YAML sequence of mappings or has an unknown policy.
    """
    if not text or not text.strip():
        return []
    try:
        items = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"{where}: not YAML: {err}") from None
    if items is None:
        return []
    if not isinstance(items, list):
        raise ValueError(f"{where}: expected a YAML sequence of QoS profiles, got {type(items).__name__}")
    result = []
    for item in items:
        if not isinstance(item, Mapping):
            raise ValueError(f"{where}: a QoS profile must be a mapping, got {item!r}")
        profile = dict(item)
        for key, names in _POLICIES:
            if key in profile:
                profile[key] = _policy_name(profile[key], names, f"{where}: {key}")
        result.append(profile)
    return result


# ------------------------------------------------------ bookkeeping -> YAML


@dataclass
class TopicEntry:
    """A topic of a bag as it is counted while writing or reindexing."""

    name: str
    type: str
    serialization_format: str
    qos_yaml: str  # the channel metadata text, qos_profiles_yaml(qos) when written here
    qos: list[dict[str, Any]]
    type_hash: str
    definition: str = ""
    definition_encoding: str = "ros2msg"
    message_count: int = 0

    def metadata(self) -> TopicWithMessageCount:
        return {
            "topic_metadata": {
                "name": self.name,
                "type": self.type,
                "serialization_format": self.serialization_format,
                "offered_qos_profiles": self.qos,
                "type_description_hash": self.type_hash,
            },
            "message_count": self.message_count,
        }


@dataclass
class FileEntry:
    """One ``.mcap`` file of a bag: log times in ns since the epoch."""

    path: str
    start: int = INT64_MAX  # smallest log time in the file
    end: int = -1  # largest log time in the file
    message_count: int = 0

    def add(self, log_time: int) -> None:
        self.start = min(self.start, log_time)
        self.end = max(self.end, log_time)
        self.message_count += 1

    def metadata(self) -> FileInformation:
        return {
            "path": self.path,
            "starting_time": {"nanoseconds_since_epoch": self.start},
            "duration": {"nanoseconds": max(self.end - self.start, 0) if self.message_count else 0},
            "message_count": self.message_count,
        }


def bag_metadata(
    topics: Iterable[TopicEntry],
    files: Sequence[FileEntry],
    *,
    ros_distro: str,
    custom_data: Mapping[str, str] | None,
    compression_format: str = "",
    compression_mode: str = "",
) -> BagMetadata:
    """The BagMetadata node, in the key order of rosbag2's YAML encoder.

    With no message, the start time is INT64_MAX and the duration 0, as rosbag2 writes them.
    """
    topics = list(topics)
    with_messages = [f for f in files if f.message_count]
    start = min((f.start for f in with_messages), default=INT64_MAX)
    end = max((f.end for f in with_messages), default=start)
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": max(end - start, 0) if with_messages else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(t.message_count for t in topics),
        "topics_with_message_count": [t.metadata() for t in topics],
        "compression_format": compression_format,
        "compression_mode": compression_mode,
        "relative_file_paths": [f.path for f in files],
        "files": [f.metadata() for f in files],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro,
    }


def dump_metadata(metadata: Mapping[str, Any]) -> str:
    """YAML text of a BagMetadata node (the ``serialized_metadata`` of the MCAP ``rosbag2`` record)."""
    return _dump(dict(metadata))


def write_metadata_file(directory: Path, metadata: Mapping[str, Any]) -> Path:
    """``metadata.yaml`` written to a temporary file, fsynced and renamed into place."""
    path = directory / METADATA_FILE
    tmp = directory / (METADATA_FILE + ".tmp")
    text = _dump({"rosbag2_bagfile_information": dict(metadata)})
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    fsync_directory(directory)
    return path


def read_metadata(directory: str | os.PathLike) -> BagMetadata:
    """The ``rosbag2_bagfile_information`` mapping of a bag's metadata.yaml."""
    path = Path(directory) / METADATA_FILE
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    return data["rosbag2_bagfile_information"]


def default_ros_distro() -> str:
    """``$ROS_DISTRO``, or ``jazzy`` (the layout written here) when it is not set."""
    return os.environ.get("ROS_DISTRO") or "jazzy"
