"""The rosbag2 bag writer (Jazzy layout, MCAP storage): topics, files and splitting.

The layout follows rosbag2_cpp's SequentialWriter:

- a bag is a directory ``NAME/`` holding ``NAME_0.mcap``, ``NAME_1.mcap`` ...
  (one more per split) and ``metadata.yaml``, written at close (atomically:
  a temporary file renamed over the old one);
- every file re-registers all schemas and channels, so each file of a split
  bag is readable on its own;
- a file is split before the message that finds it at least ``split_size``
  bytes long (as rosbag2, only bytes already on disk count: completed
  chunks; and not before its first chunk is on disk), or whose log time is more than ``split_duration`` after the first
  message of the file.

One file is written by :class:`lss_bag.storage_mcap.McapStorage`; the
metadata shapes are in :mod:`lss_bag.metadata`. A process killed with SIGKILL
leaves a last file without summary and footer: linear MCAP readers read it up
to the cut, seeking readers and rosbags refuse it until
:func:`lss_bag.reindex.reindex` rewrites it and rebuilds ``metadata.yaml``.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Mapping
from pathlib import Path

from lss_bag import message_definitions
from lss_bag.metadata import (
    METADATA_FILE,
    BagMetadata,
    FileEntry,
    TopicEntry,
    bag_metadata,
    default_ros_distro,
    dump_metadata,
    parse_qos_profiles,
    write_metadata_file,
)
from lss_bag.metadata import qos_profiles_yaml as dump_qos_v9  # add_topic's keyword qos_profiles_yaml shadows it
from lss_bag.storage_mcap import (
    CHUNK_COMPRESSIONS,
    DEFAULT_CHUNK_SIZE,
    MESSAGE_ENCODING,
    MIN_SPLIT_SIZE,
    SCHEMA_ENCODING,
    McapStorage,
)

__all__ = ["Rosbag2McapWriter"]


class Rosbag2McapWriter:
    """Writes a rosbag2 bag (Jazzy layout, MCAP storage) from serialized messages.

    ``directory`` is created (its parents too); an existing non-empty
    directory is refused (FileExistsError). Files are named after the
    directory: ``NAME_0.mcap``, ``NAME_1.mcap``, ...

    :param split_size: bytes; start a new file once the current one has at
        least this many bytes on disk (None or 0: no split; minimum 1024).
        Only completed chunks are on disk, so a file ends up to one chunk
        (``chunk_size`` uncompressed bytes) past this size; every file holds
        at least one chunk (a split size below a chunk gives one per file).
    :param split_duration: seconds; start a new file for a message logged
        more than this after the first message of the current file.
    :param compression: chunk compression, ``'zstd'`` (default), ``'lz4'`` or ``'none'``.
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
        if compression not in CHUNK_COMPRESSIONS:
            raise ValueError(f"compression must be one of {list(CHUNK_COMPRESSIONS)}, not {compression!r}")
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
        self.ros_distro = ros_distro or default_ros_distro()
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._lock = threading.RLock()
        self._topics: dict[str, TopicEntry] = {}
        self._files: list[FileEntry] = []
        self._storage: McapStorage | None = None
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
        offered QoS as rosbag2's YAML text (see
        :func:`lss_bag.metadata.qos_profiles_yaml`; empty: none); ``type_hash``
        the ``RIHS01_...`` hash (default: from the installed ``.json``, or
        empty if there is none). ``definition`` overrides the schema text found
        by :func:`message_definitions.message_definition_text`.
        """
        type_name = message_definitions.normalize_type_name(type)
        qos = parse_qos_profiles(qos_profiles_yaml, f"offered_qos_profiles of {name}")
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
            topic = TopicEntry(
                name=name,
                type=type_name,
                serialization_format=serialization_format,
                # The channel's text is dumped from the very list metadata.yaml will hold, so that the two agree
                # (rosbags yields no message of a topic whose two QoS descriptions differ).
                qos_yaml=dump_qos_v9(qos),
                qos=qos,
                type_hash=type_hash,
                definition=definition,
                definition_encoding=definition_encoding,
            )
            self._topics[name] = topic
            self._storage.register(topic)

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None, sequence: int = 0
    ) -> None:
        """Write one serialized (CDR) message; ``log_time_ns`` is the receive time (ns since the epoch)."""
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
            self._storage.write(
                topic,
                data,
                log_time_ns,
                log_time_ns if publish_time_ns is None else int(publish_time_ns),
                int(sequence),
            )
            current.add(log_time_ns)
            info.message_count += 1

    def flush(self) -> None:
        """Write the chunk being filled to the file now (it is then safe from a SIGKILL)."""
        with self._lock:
            if not self._closed and self._storage is not None:
                self._storage.flush()

    def metadata(self) -> BagMetadata:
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
            return write_metadata_file(self.directory, self._metadata())

    def __enter__(self) -> Rosbag2McapWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals ------------------------------------------------------

    def _metadata(self) -> BagMetadata:
        return bag_metadata(
            self._topics.values(), self._files, ros_distro=self.ros_distro, custom_data=self.custom_data
        )

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"bag {self.directory} is closed")

    def _should_split(self, current: FileEntry, log_time_ns: int) -> bool:
        if self.split_size and self._storage.has_chunk and self._storage.size() >= self.split_size:
            return True
        if self._split_duration_ns and current.message_count:
            return log_time_ns - current.start > self._split_duration_ns
        return False

    def _open_file(self) -> None:
        relative = f"{self.name}_{len(self._files)}.mcap"
        # The file is listed before its first rosbag2 record is written, as rosbag2 does.
        self._files.append(FileEntry(relative))
        self._storage = McapStorage(
            self.directory / relative,
            chunk_size=self.chunk_size,
            compression=self.compression,
            serialized_metadata=dump_metadata(self._metadata()),
        )
        for topic in self._topics.values():
            self._storage.register(topic)

    def _close_file(self) -> None:
        if self._storage is None:
            return
        storage, self._storage = self._storage, None
        storage.close(dump_metadata(self._metadata()))
