"""A ROS-free writer of rosbag2 bags (Jazzy layout, MCAP storage), and reindex.

The layout and the records follow rosbag2 Jazzy (rosbag2_cpp SequentialWriter,
rosbag2_storage_mcap MCAPStorage, rosbag2_storage yaml.hpp / qos.cpp):

- a bag is a directory ``NAME/`` holding ``NAME_0.mcap``, ``NAME_1.mcap`` ...
  (one more per split) and ``metadata.yaml``, written at close (atomically:
  a temporary file renamed over the old one);
- each ``.mcap`` has the header profile ``ros2``; one schema per message type,
  named ``pkg/msg/Type`` with encoding ``ros2msg`` (text from
  :mod:`.message_definitions`); one channel per topic with message encoding
  ``cdr`` and the metadata keys ``offered_qos_profiles`` (the publishers'
  QoS as YAML text, policies by name: metadata version 9) and
  ``topic_type_hash`` (``RIHS01_...``); a metadata record ``rosbag2`` with key
  ``serialized_metadata`` (the bag metadata as YAML) written when the file is
  opened and again when it is closed, as rosbag2 does;
- every file re-registers all schemas and channels, so each file of a split
  bag is readable on its own;
- a file is split before the message that finds it at least ``split_size``
  bytes long (as rosbag2, only bytes already on disk count: completed
  chunks), or whose log time is more than ``split_duration`` after the first
  message of the file.

Messages are grouped in chunks (zstd or uncompressed). Each chunk goes to the
file with plain ``os.write`` calls as soon as it is full (``chunk_size``
uncompressed bytes) or on :meth:`Rosbag2McapWriter.flush`; nothing is held in
a user-space buffer, so a process killed with SIGKILL leaves a file whose
records up to the last complete chunk are intact (only the chunk being filled
is lost). Such a file has no summary and no footer: linear MCAP readers read it
up to the cut, seeking readers and rosbags refuse it until :func:`reindex`
rewrites it and rebuilds ``metadata.yaml``.
"""

from __future__ import annotations

import json
import math
import os
import re
import threading
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from lss_bag import message_definitions
from lss_core.durable_files import fsync_directory

try:  # mcap is imported lazily by nothing else; fail with a clear message
    import mcap
    from mcap.reader import SeekingReader
    from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk
    from mcap.writer import CompressionType, Writer
except ImportError as _err:  # pragma: no cover - mcap is a pinned dependency
    raise ImportError("lss_bag needs the 'mcap' package (pip install mcap)") from _err

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "METADATA_VERSION",
    "MIN_SPLIT_SIZE",
    "Rosbag2McapWriter",
    "dump_yaml",
    "qos_profile_dict",
    "qos_profiles_yaml",
    "read_metadata",
    "reindex",
]

METADATA_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_FILE = "metadata.yaml"
#: rosbag2_storage_mcap leaves the chunk size at the mcap C++ default, 768 KiB.
DEFAULT_CHUNK_SIZE = 768 * 1024
#: MCAPStorage::get_minimum_split_file_size()
MIN_SPLIT_SIZE = 1024
INT64_MAX = 2**63 - 1
LIBRARY = f"lss lss_bag (mcap-python {mcap.__version__})"

# rmw enum values -> the names rmw_qos_*_policy_to_str gives (rosbag2 writes
# "unknown" for the UNKNOWN values), as rosbag2 metadata version 9 stores them.
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available"}
_LIVELINESS = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}


# --------------------------------------------------------------------- YAML


def _needs_quotes(text: str) -> bool:
    if text == "" or text != text.strip() or "\n" in text:
        return True
    if text[0] in "!&*-?[]{}|>'\"%@`#,:" or ": " in text or " #" in text or text.endswith(":"):
        return True
    try:
        return yaml.safe_load(text) != text
    except yaml.YAMLError:
        return True


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    return json.dumps(text, ensure_ascii=False) if _needs_quotes(text) else text


def _emit(value: Any, indent: int, out: list[str]) -> None:
    pad = " " * indent
    if isinstance(value, Mapping):
        for key, item in value.items():
            if (isinstance(item, Mapping) and item) or (isinstance(item, (list, tuple)) and item):
                out.append(f"{pad}{_scalar(key)}:")
                _emit(item, indent + 2, out)
            elif isinstance(item, Mapping):
                out.append(f"{pad}{_scalar(key)}: {{}}")
            elif isinstance(item, (list, tuple)):
                out.append(f"{pad}{_scalar(key)}: []")
            else:
                out.append(f"{pad}{_scalar(key)}: {_scalar(item)}")
    elif isinstance(value, (list, tuple)):
        for item in value:
            if isinstance(item, (Mapping, list, tuple)) and item:
                start = len(out)
                _emit(item, indent + 2, out)
                out[start] = pad + "- " + out[start][indent + 2 :]
            elif isinstance(item, Mapping):
                out.append(f"{pad}- {{}}")
            elif isinstance(item, (list, tuple)):
                out.append(f"{pad}- []")
            else:
                out.append(f"{pad}- {_scalar(item)}")
    else:
        out.append(pad + _scalar(value))


def dump_yaml(value: Any) -> str:
    """Block-style YAML as yaml-cpp's ``YAML::Dump`` writes it (no final newline).

    Sequences inside mappings are indented by two, ``- `` items carry their
    first key inline, empty strings are ``""``, ``None`` is ``~``.
    """
    if isinstance(value, (Mapping, list, tuple)) and not value:
        return "{}" if isinstance(value, Mapping) else "[]"
    out: list[str] = []
    _emit(value, 0, out)
    return "\n".join(out)


# ---------------------------------------------------------------------- QoS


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


def _duration(ns: int | None) -> dict[str, int]:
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
) -> dict[str, Any]:
    """One QoS profile in rosbag2's metadata-version-9 form (rosbag2_storage qos.cpp).

    Policies may be given as rmw enum values or names; durations in ns
    (``None`` = infinite, written as ``{sec: 9223372036, nsec: 854775807}``).
    """
    return {
        "history": _policy_name(history, _HISTORY, "history"),
        "depth": int(depth),
        "reliability": _policy_name(reliability, _RELIABILITY, "reliability"),
        "durability": _policy_name(durability, _DURABILITY, "durability"),
        "deadline": _duration(deadline_ns),
        "lifespan": _duration(lifespan_ns),
        "liveliness": _policy_name(liveliness, _LIVELINESS, "liveliness"),
        "liveliness_lease_duration": _duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` text: ``YAML::Dump`` of the profile sequence."""
    return dump_yaml([dict(p) for p in profiles])


def _parse_qos_yaml(text: str, where: str = "offered_qos_profiles") -> list[dict[str, Any]]:
    """QoS profiles from their YAML text, policies normalized to v9 names."""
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
        for key, names in (
            ("history", _HISTORY),
            ("reliability", _RELIABILITY),
            ("durability", _DURABILITY),
            ("liveliness", _LIVELINESS),
        ):
            if key in profile:
                profile[key] = _policy_name(profile[key], names, key)
        result.append(profile)
    return result


# ------------------------------------------------------------ bag metadata


@dataclass
class _TopicInfo:
    name: str
    type: str
    serialization_format: str
    qos_yaml: str
    qos: list[dict[str, Any]]
    type_hash: str
    definition: str = ""
    definition_encoding: str = SCHEMA_ENCODING
    message_count: int = 0

    def metadata(self) -> dict[str, Any]:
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
class _FileInfo:
    path: str
    start: int = INT64_MAX  # ns, smallest log time in the file
    end: int = -1  # ns, largest log time in the file
    message_count: int = 0

    def add(self, log_time: int) -> None:
        self.start = min(self.start, log_time)
        self.end = max(self.end, log_time)
        self.message_count += 1

    def metadata(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "starting_time": {"nanoseconds_since_epoch": self.start},
            "duration": {"nanoseconds": max(self.end - self.start, 0) if self.message_count else 0},
            "message_count": self.message_count,
        }


def _bag_metadata(
    topics: Iterable[_TopicInfo],
    files: Sequence[_FileInfo],
    *,
    ros_distro: str,
    custom_data: Mapping[str, str] | None,
    compression_format: str = "",
    compression_mode: str = "",
) -> dict[str, Any]:
    """The BagMetadata node, in the key order of rosbag2's YAML encoder."""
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


def _write_metadata_file(directory: Path, metadata: Mapping[str, Any]) -> Path:
    """``metadata.yaml`` written to a temporary file, fsynced and renamed into place."""
    path = directory / METADATA_FILE
    tmp = directory / (METADATA_FILE + ".tmp")
    text = dump_yaml({"rosbag2_bagfile_information": metadata}) + "\n"
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    fsync_directory(directory)
    return path


def read_metadata(directory: str | os.PathLike) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag's metadata.yaml."""
    path = Path(directory) / METADATA_FILE
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    return data["rosbag2_bagfile_information"]


def _default_ros_distro() -> str:
    return os.environ.get("ROS_DISTRO") or "jazzy"


# ------------------------------------------------------------------ writer


class _DirectFile:
    """A write-only file without a user-space buffer: every write is an os.write.

    The mcap Writer writes whole records (a finished chunk, its message
    indexes, a metadata record) in single calls, so what it has written is in
    the kernel and survives the death of the process.
    """

    def __init__(self, path: Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
        self._position = 0

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        total = len(view)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += total
        return total

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


_COMPRESSION = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE, "lz4": CompressionType.LZ4}


class Rosbag2McapWriter:
    """Writes a rosbag2 bag (Jazzy layout, MCAP storage) from serialized messages.

    ``directory`` is created (its parents too); an existing non-empty
    directory is refused (FileExistsError). Files are named after the
    directory: ``NAME_0.mcap``, ``NAME_1.mcap``, ...

    :param split_size: bytes; start a new file once the current one has at
        least this many bytes on disk (None or 0: no split; minimum 1024).
    :param split_duration: seconds; start a new file for a message logged
        more than this after the first message of the current file.
    :param compression: chunk compression, ``'zstd'`` (default) or ``'none'``.
    :param chunk_size: uncompressed bytes per chunk; a full chunk is written
        to the file at once. It bounds what a SIGKILL can lose.
    :param ros_distro: stored in the metadata (default ``$ROS_DISTRO`` or ``jazzy``).
    :param custom_data: string key/values stored as ``custom_data``.

    A lock serializes add_topic, write, flush and close, so callbacks of a
    multi-threaded executor may share one writer.
    """

    def __init__(
        self,
        directory: str | os.PathLike,
        *,
        split_size: int | None = None,
        split_duration: float | None = None,
        compression: str = "zstd",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        ros_distro: str | None = None,
        custom_data: Mapping[str, str] | None = None,
    ):
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, not {compression!r}")
        if split_size is not None and split_size < 0:
            raise ValueError(f"split_size must be >= 0 bytes, not {split_size}")
        if split_size and split_size < MIN_SPLIT_SIZE:
            raise ValueError(f"split_size must be 0 (no split) or >= {MIN_SPLIT_SIZE} bytes, not {split_size}")
        if split_duration is not None and (split_duration < 0 or not math.isfinite(split_duration)):
            raise ValueError(f"split_duration must be a finite number of seconds >= 0, not {split_duration}")
        if int(chunk_size) < 1:
            raise ValueError(f"chunk_size must be >= 1 byte, not {chunk_size}")
        self.directory = Path(directory).absolute()
        if self.directory.exists():
            if not self.directory.is_dir():
                raise FileExistsError(f"{self.directory} exists and is not a directory")
            if any(self.directory.iterdir()):
                raise FileExistsError(f"bag directory {self.directory} exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        self.name = self.directory.name or "rosbag2"
        self.split_size = int(split_size or 0)
        self._split_duration_ns = round((split_duration or 0) * 1e9)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.ros_distro = ros_distro or _default_ros_distro()
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._lock = threading.RLock()
        self._topics: dict[str, _TopicInfo] = {}
        self._files: list[_FileInfo] = []
        self._writer: Writer | None = None
        self._stream: _DirectFile | None = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._closed = False
        self._open_file()

    # -- public API ---------------------------------------------------

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self._topics.values())

    @property
    def files(self) -> list[Path]:
        """The .mcap files written so far (the last one is open until close)."""
        return [self.directory / f.path for f in self._files]

    @property
    def topics(self) -> dict[str, int]:
        """Messages written per topic."""
        return {name: t.message_count for name, t in self._topics.items()}

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def add_topic(
        self,
        name: str,
        type: str,
        qos_profiles_yaml: str = "",
        type_hash: str | None = None,
        *,
        definition: str | None = None,
        definition_encoding: str = SCHEMA_ENCODING,
        serialization_format: str = MESSAGE_ENCODING,
    ) -> None:
        """Register a topic: a schema for its type (once per type) and a channel.

        ``type`` is ``pkg/msg/Type``; ``qos_profiles_yaml`` the publishers'
        offered QoS as rosbag2's YAML text (see :func:`qos_profiles_yaml`);
        ``type_hash`` the ``RIHS01_...`` hash (default: from the installed
        ``.json``, or empty if there is none). ``definition`` overrides the
        schema text found by :func:`message_definitions.message_definition_text`.
        """
        type_name = message_definitions.normalize_type_name(type)
        qos = _parse_qos_yaml(qos_profiles_yaml, f"offered_qos_profiles of {name}")
        if definition is None:
            try:
                definition = message_definitions.message_definition_text(type_name)
            except message_definitions.MessageDefinitionNotFound:
                definition, definition_encoding = "", "unknown"  # as rosbag2 does
        if type_hash is None:
            try:
                type_hash = message_definitions.type_description_hash(type_name)
            except message_definitions.MessageDefinitionNotFound:
                type_hash = ""
        with self._lock:
            self._check_open()
            if name in self._topics:
                existing = self._topics[name]
                if existing.type != type_name:
                    raise ValueError(f"topic {name} already has type {existing.type}, not {type_name}")
                return
            topic = _TopicInfo(
                name=name,
                type=type_name,
                serialization_format=serialization_format,
                qos_yaml=qos_profiles_yaml if qos_profiles_yaml.strip() else "[]",
                qos=qos,
                type_hash=type_hash,
                definition=definition,
                definition_encoding=definition_encoding,
            )
            self._topics[name] = topic
            self._register(topic)

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None, sequence: int = 0
    ) -> None:
        """Write one serialized (CDR) message; ``log_time_ns`` is the receive time."""
        log_time_ns = int(log_time_ns)
        with self._lock:
            self._check_open()
            info = self._topics.get(topic)
            if info is None:
                raise KeyError(f"unknown topic {topic!r}: call add_topic() first")
            current = self._files[-1]
            if self._should_split(current, log_time_ns):
                self._close_file()
                self._open_file()
                current = self._files[-1]
            self._writer.add_message(
                channel_id=self._channel_ids[topic],
                log_time=log_time_ns,
                data=data,
                publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
                sequence=int(sequence) & 0xFFFFFFFF,
            )
            current.add(log_time_ns)
            info.message_count += 1

    def flush(self) -> None:
        """Write the chunk being filled to the file now (it is then safe from a SIGKILL)."""
        with self._lock:
            if not self._closed and self._writer is not None:
                self._writer.flush()

    def metadata(self) -> dict[str, Any]:
        """The bag metadata as it stands (what metadata.yaml will hold)."""
        with self._lock:
            return self._metadata()

    def close(self) -> Path:
        """Finish the current file (summary, footer) and write metadata.yaml. Idempotent."""
        with self._lock:
            if self._closed:
                return self.directory / METADATA_FILE
            try:
                self._close_file()
            finally:
                self._closed = True
            return _write_metadata_file(self.directory, self._metadata())

    def _metadata(self) -> dict[str, Any]:
        return _bag_metadata(
            self._topics.values(), self._files, ros_distro=self.ros_distro, custom_data=self.custom_data
        )

    def __enter__(self) -> Rosbag2McapWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals ------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"bag {self.directory} is closed")

    def _should_split(self, current: _FileInfo, log_time_ns: int) -> bool:
        if self.split_size and self._stream.tell() >= self.split_size:
            return True
        if self._split_duration_ns and current.message_count:
            return log_time_ns - current.start > self._split_duration_ns
        return False

    def _open_file(self) -> None:
        relative = f"{self.name}_{len(self._files)}.mcap"
        self._stream = _DirectFile(self.directory / relative)
        self._writer = Writer(
            self._stream,
            chunk_size=self.chunk_size,
            compression=_COMPRESSION[self.compression],
        )
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._files.append(_FileInfo(relative))
        self._schema_ids = {}
        self._channel_ids = {}
        self._write_rosbag2_record(self._writer)
        for topic in self._topics.values():
            self._register(topic)

    def _register(self, topic: _TopicInfo) -> None:
        schema_id = self._schema_ids.get(topic.type)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=topic.type, encoding=topic.definition_encoding, data=topic.definition.encode("utf-8")
            )
            self._schema_ids[topic.type] = schema_id
        self._channel_ids[topic.name] = self._writer.register_channel(
            topic=topic.name,
            message_encoding=topic.serialization_format,
            schema_id=schema_id,
            metadata={"offered_qos_profiles": topic.qos_yaml, "topic_type_hash": topic.type_hash},
        )

    def _write_rosbag2_record(self, writer: Writer) -> None:
        """The ``rosbag2`` metadata record (MCAPStorage::update_metadata)."""
        writer.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(self._metadata())})

    def _close_file(self) -> None:
        if self._writer is None:
            return
        writer, stream = self._writer, self._stream
        self._writer = self._stream = None
        try:
            self._write_rosbag2_record(writer)
            writer.finish()
            stream.fsync()
        finally:
            stream.close()
        fsync_directory(self.directory)


# ----------------------------------------------------------------- reindex


@dataclass
class _FileScan:
    path: Path
    complete: bool  # summary and footer were intact
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    channel_counts: dict[int, int] = field(default_factory=dict)
    message_count: int = 0
    start: int = INT64_MAX
    end: int = -1
    metadata: list[Metadata] = field(default_factory=list)
    records: list[Any] = field(default_factory=list)  # in file order, only for a linear scan
    compression: str = "zstd"
    chunk_size: int = 0
    error: str = ""


def _scan_summary(path: Path) -> _FileScan | None:
    """The file's statistics from its summary, or None if it has no intact summary."""
    try:
        with open(path, "rb") as handle:
            reader = SeekingReader(handle)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            metadata = list(reader.iter_metadata())
    except Exception:  # McapError, OSError, struct.error ...: no intact summary and footer
        return None
    stats = summary.statistics
    scan = _FileScan(path=path, complete=True, header=header, metadata=metadata)
    scan.schemas = dict(summary.schemas)
    scan.channels = dict(summary.channels)
    scan.channel_counts = dict(stats.channel_message_counts)
    scan.message_count = stats.message_count
    if stats.message_count:
        scan.start, scan.end = stats.message_start_time, stats.message_end_time
    if summary.chunk_indexes:
        scan.compression = summary.chunk_indexes[0].compression or "none"
        scan.chunk_size = max(ci.uncompressed_size for ci in summary.chunk_indexes)
    return scan


def _scan_linear(path: Path) -> _FileScan:
    """Every complete record from the start of the file, up to a cut or damage."""
    scan = _FileScan(path=path, complete=False)
    compressions: list[str] = []

    def take(record: Any) -> None:
        if isinstance(record, Schema):
            scan.schemas[record.id] = record
        elif isinstance(record, Channel):
            scan.channels[record.id] = record
        elif isinstance(record, Message):
            scan.channel_counts[record.channel_id] = scan.channel_counts.get(record.channel_id, 0) + 1
            scan.message_count += 1
            scan.start = min(scan.start, record.log_time)
            scan.end = max(scan.end, record.log_time)
        else:
            return
        scan.records.append(record)

    with open(path, "rb") as handle:
        reader = StreamReader(handle, skip_magic=False, emit_chunks=True)
        try:
            for record in reader.records:
                if isinstance(record, Header):
                    scan.header = record
                elif isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)  # all or nothing per chunk
                    compressions.append(record.compression or "none")
                    scan.chunk_size = max(scan.chunk_size, record.uncompressed_size)
                    for item in inner:
                        take(item)
                elif isinstance(record, Metadata):
                    scan.metadata.append(record)
                    scan.records.append(record)
                elif isinstance(record, (DataEnd, Footer)):
                    break
                else:
                    take(record)
        except Exception as err:  # a record cut by the kill, or damage: stop there
            scan.error = f"{type(err).__name__}: {err}"
    if compressions:
        scan.compression = compressions[0]
    return scan


def _rewrite(scan: _FileScan, default_chunk_size: int) -> None:
    """Write the readable records of a damaged file as a complete MCAP file (atomically)."""
    path = scan.path
    tmp = path.with_name(path.name + ".recovering")
    if tmp.exists():
        tmp.unlink()
    stream = _DirectFile(tmp)
    try:
        writer = Writer(
            stream,
            chunk_size=scan.chunk_size or default_chunk_size,
            compression=_COMPRESSION.get(scan.compression, CompressionType.ZSTD),
        )
        header = scan.header
        writer.start(profile=header.profile if header else PROFILE, library=header.library if header else LIBRARY)
        schema_ids: dict[int, int] = {0: 0}
        channel_ids: dict[int, int] = {}
        for record in scan.records:
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0), dict(record.metadata)
                )
            elif isinstance(record, Message):
                if record.channel_id in channel_ids:
                    writer.add_message(
                        channel_ids[record.channel_id],
                        record.log_time,
                        record.data,
                        record.publish_time,
                        record.sequence,
                    )
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
        stream.fsync()
    except BaseException:
        stream.close()
        tmp.unlink(missing_ok=True)
        raise
    stream.close()
    os.replace(tmp, path)


def _file_index(path: Path) -> tuple[int, str]:
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _last_rosbag2_metadata(scans: Sequence[_FileScan]) -> dict[str, Any]:
    for scan in reversed(scans):
        for record in reversed(scan.metadata):
            if record.name == "rosbag2" and "serialized_metadata" in record.metadata:
                try:
                    data = yaml.safe_load(record.metadata["serialized_metadata"])
                except yaml.YAMLError:
                    continue
                if isinstance(data, dict):
                    return data
    return {}


def reindex(directory: str | os.PathLike, *, recover: bool = True) -> dict[str, Any]:
    """Rebuild ``metadata.yaml`` of a bag from its ``.mcap`` files, as ``ros2 bag reindex``.

    Each ``*.mcap`` in the directory (ordered by the number in ``_N.mcap``) is
    read: from its summary when the file is complete, otherwise linearly up to
    the first incomplete or damaged record (a file cut by a SIGKILL). With
    ``recover`` (default) such a file is rewritten, atomically, as a complete
    MCAP file holding every record that was readable, so that readers which
    need the summary and footer (rosbags, seeking mcap readers) accept it;
    the unreadable tail is dropped. Topics come from the channels (type from
    the schema name, QoS and type hash from the channel metadata);
    ``ros_distro`` and ``custom_data`` from the last ``rosbag2`` metadata
    record found. Returns the new metadata (``rosbag2_bagfile_information``).
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise NotADirectoryError(f"{directory} is not a bag directory")
    paths = sorted((p for p in directory.glob("*.mcap") if p.is_file()), key=_file_index)
    if not paths:
        raise FileNotFoundError(f"no .mcap files in {directory}")
    scans = []
    for path in paths:
        scan = _scan_summary(path)
        if scan is None:
            scan = _scan_linear(path)
            if recover:
                _rewrite(scan, DEFAULT_CHUNK_SIZE)
        scans.append(scan)

    topics: dict[str, _TopicInfo] = {}
    files: list[_FileInfo] = []
    for scan in scans:
        info = _FileInfo(scan.path.name, message_count=scan.message_count)
        if scan.message_count:
            info.start, info.end = scan.start, scan.end
        files.append(info)
        for channel_id, channel in sorted(scan.channels.items()):
            schema = scan.schemas.get(channel.schema_id)
            qos_text = channel.metadata.get("offered_qos_profiles", "")
            topic = topics.get(channel.topic)
            if topic is None:
                try:
                    qos = _parse_qos_yaml(qos_text, f"{scan.path.name}: {channel.topic}")
                except ValueError:
                    qos = []
                topic = _TopicInfo(
                    name=channel.topic,
                    type=schema.name if schema else "",
                    serialization_format=channel.message_encoding,
                    qos_yaml=qos_text,
                    qos=qos,
                    type_hash=channel.metadata.get("topic_type_hash", ""),
                )
                topics[channel.topic] = topic
            topic.message_count += scan.channel_counts.get(channel_id, 0)

    stored = _last_rosbag2_metadata(scans)
    metadata = _bag_metadata(
        topics.values(),
        files,
        ros_distro=str(stored.get("ros_distro") or _default_ros_distro()),
        custom_data=stored.get("custom_data") or None,
        compression_format=str(stored.get("compression_format") or ""),
        compression_mode=str(stored.get("compression_mode") or ""),
    )
    _write_metadata_file(directory, metadata)
    return metadata
