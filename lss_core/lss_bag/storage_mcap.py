"""MCAP storage of a rosbag2 bag: one ``.mcap`` file, written in chunks.

The records follow rosbag2_storage_mcap's MCAPStorage (Jazzy): the header
profile ``ros2``; one schema per message type, named ``pkg/msg/Type`` with
encoding ``ros2msg``; one channel per topic with message encoding ``cdr`` and
the metadata keys ``offered_qos_profiles`` (the publishers' QoS as YAML text,
metadata version 9) and ``topic_type_hash`` (``RIHS01_...``); a metadata
record ``rosbag2`` with key ``serialized_metadata`` (the bag metadata as
YAML), written when the file is opened and again when it is closed.

Messages are grouped in chunks (zstd or uncompressed). Each chunk goes to the
file with plain ``os.write`` calls as soon as it is full (``chunk_size``
uncompressed bytes) or on :meth:`McapStorage.flush`; nothing is held in a
user-space buffer, so a process killed with SIGKILL leaves a file whose
records up to the last complete chunk are intact (only the chunk being filled
is lost).

``mcap`` is imported when a file is opened, not with this module, so that
its constants are available (to ``lss`` option help, for example) where the
package is not installed.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from lss_core.durable_files import fsync_directory

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from mcap.writer import Writer

    from lss_bag.metadata import TopicEntry

__all__ = [
    "CHUNK_COMPRESSIONS",
    "DEFAULT_CHUNK_SIZE",
    "MESSAGE_ENCODING",
    "MIN_SPLIT_SIZE",
    "PROFILE",
    "SCHEMA_ENCODING",
    "DirectFile",
    "McapStorage",
    "compression_type",
    "library_identifier",
    "mcap_module",
]

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
#: rosbag2_storage_mcap leaves the chunk size at the mcap C++ default, 768 KiB (uncompressed bytes).
DEFAULT_CHUNK_SIZE = 768 * 1024
#: bytes; MCAPStorage::get_minimum_split_file_size()
MIN_SPLIT_SIZE = 1024
#: chunk compressions this storage writes (the MCAP chunk's ``compression`` field is "" for none).
CHUNK_COMPRESSIONS = ("lz4", "none", "zstd")


def mcap_module():
    """The ``mcap`` package, or an ImportError that says how to install it."""
    try:
        import mcap
    except ImportError as err:  # pragma: no cover - mcap is a pinned dependency
        raise ImportError("lss_bag needs the 'mcap' package to read or write .mcap files (pip install mcap)") from err
    return mcap


def library_identifier() -> str:
    """The header's ``library`` field: this writer and the mcap version under it."""
    return f"lss lss_bag (mcap-python {mcap_module().__version__})"


def compression_type(name: str):
    """The mcap ``CompressionType`` of a chunk compression name, one of :data:`CHUNK_COMPRESSIONS`."""
    mcap_module()
    from mcap.writer import CompressionType

    table = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE, "lz4": CompressionType.LZ4}
    try:
        return table[name]
    except KeyError:
        raise ValueError(f"compression must be one of {list(CHUNK_COMPRESSIONS)}, not {name!r}") from None


class DirectFile:
    """A write-only file without a user-space buffer: every write is an os.write.

    The mcap Writer writes whole records (a finished chunk, its message
    indexes, a metadata record) in single calls, so what it has written is in
    the kernel and survives the death of the process. The file must not exist.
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
        """Bytes written so far (the file's size on disk)."""
        return self._position

    def flush(self) -> None:  # nothing is buffered
        pass

    def fsync(self) -> None:
        if self._fd >= 0:
            os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class McapStorage:
    """One ``.mcap`` file of a bag, open for writing (rosbag2's MCAPStorage in write mode).

    Opening writes the header and the first ``rosbag2`` metadata record
    (``serialized_metadata``: the bag metadata YAML at that moment); topics
    are then registered with :meth:`register`. :meth:`close` writes the
    second ``rosbag2`` record, the summary and the footer, and fsyncs the file
    and its directory.

    :param path: the file to create (refused if it exists).
    :param chunk_size: uncompressed bytes per chunk.
    :param compression: ``'zstd'`` or ``'none'``.
    :param serialized_metadata: YAML text of the bag metadata for the first record.
    """

    def __init__(self, path: Path, *, chunk_size: int, compression: str, serialized_metadata: str):
        mcap_module()
        from mcap.writer import Writer

        kind = compression_type(compression)
        self.path = Path(path)
        self._stream: DirectFile | None = DirectFile(self.path)
        try:
            self._writer: Writer | None = Writer(self._stream, chunk_size=chunk_size, compression=kind)
            self._writer.start(profile=PROFILE, library=library_identifier())
            self._write_rosbag2_record(serialized_metadata)
        except BaseException:
            self._stream.close()
            raise
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        #: whether a chunk of messages is on disk; the header, metadata, schemas and channels alone can already
        #: be larger than a small split size, and splitting on those would give one message per file.
        self.has_chunk = False

    def size(self) -> int:
        """Bytes on disk: completed chunks and records only, not the chunk being filled."""
        return self._stream.tell() if self._stream is not None else 0

    def register(self, topic: TopicEntry) -> None:
        """A schema for the topic's type (once per type in this file) and a channel for the topic."""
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

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int) -> None:
        """One serialized message on a registered topic (times in ns since the epoch)."""
        before = self._stream.tell()
        self._writer.add_message(
            channel_id=self._channel_ids[topic],
            log_time=log_time_ns,
            data=data,
            publish_time=publish_time_ns,
            sequence=sequence & 0xFFFFFFFF,
        )
        # The file grows during add_message only when the chunk became full and was written.
        self.has_chunk = self.has_chunk or self._stream.tell() > before

    def flush(self) -> None:
        """Write the chunk being filled to the file now."""
        if self._writer is not None:
            before = self._stream.tell()
            self._writer.flush()
            self.has_chunk = self.has_chunk or self._stream.tell() > before

    def close(self, serialized_metadata: str) -> None:
        """The last ``rosbag2`` record, summary and footer; fsync the file and its directory. Idempotent."""
        if self._writer is None:
            return
        writer, stream = self._writer, self._stream
        self._writer = self._stream = None
        try:
            self._write_rosbag2_record(serialized_metadata, writer)
            writer.finish()
            stream.fsync()
        finally:
            stream.close()
        fsync_directory(self.path.parent)

    def _write_rosbag2_record(self, serialized_metadata: str, writer: Writer | None = None) -> None:
        """The ``rosbag2`` metadata record (MCAPStorage::update_metadata)."""
        (writer or self._writer).add_metadata("rosbag2", {"serialized_metadata": serialized_metadata})

    def __repr__(self) -> str:
        state = "open" if self._writer is not None else "closed"
        return f"McapStorage({str(self.path)!r}, {state})"
