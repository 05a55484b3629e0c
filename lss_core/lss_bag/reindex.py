"""Reindex a rosbag2 bag with MCAP storage: rebuild ``metadata.yaml`` from its ``.mcap`` files.

As ``ros2 bag reindex``: each file is read from its summary when it is
complete, otherwise linearly up to the first incomplete or damaged record (a
file cut by a SIGKILL), and such a file is rewritten as a complete MCAP file
holding every record that was readable.

``mcap`` is imported by the functions that read or write a file, so that
``import lss_bag`` works where it is not installed.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from lss_bag.metadata import (
    INT64_MAX,
    BagMetadata,
    FileEntry,
    TopicEntry,
    bag_metadata,
    default_ros_distro,
    parse_qos_profiles,
    write_metadata_file,
)
from lss_bag.storage_mcap import (
    DEFAULT_CHUNK_SIZE,
    PROFILE,
    DirectFile,
    compression_type,
    library_identifier,
    mcap_module,
)

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from mcap.records import Channel, Header, Metadata, Schema

__all__ = ["reindex"]


@dataclass
class FileScan:
    """What could be read of one ``.mcap`` file (times in ns since the epoch)."""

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
    chunk_size: int = 0  # largest uncompressed chunk seen, bytes
    error: str = ""  # why a linear scan stopped before the end of the data section


def scan_summary(path: Path) -> FileScan | None:
    """The file's statistics from its summary, or None if it has no intact summary."""
    mcap_module()
    from mcap.reader import SeekingReader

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
    scan = FileScan(path=path, complete=True, header=header, metadata=metadata)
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


def scan_linear(path: Path) -> FileScan:
    """Every complete record from the start of the file, up to a cut or damage."""
    mcap_module()
    from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    scan = FileScan(path=path, complete=False)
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


def rewrite(scan: FileScan, default_chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
    """Write the readable records of a damaged file as a complete MCAP file (atomically).

    ``default_chunk_size`` (uncompressed bytes) is used when the scan saw no chunk.
    """
    mcap_module()
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.writer import Writer

    path = scan.path
    tmp = path.with_name(path.name + ".recovering")
    if tmp.exists():
        tmp.unlink()
    stream = DirectFile(tmp)
    try:
        try:
            kind = compression_type(scan.compression)
        except ValueError:  # a compression this writer does not write: zstd, rosbag2's default
            kind = compression_type("zstd")
        writer = Writer(stream, chunk_size=scan.chunk_size or default_chunk_size, compression=kind)
        header = scan.header
        writer.start(
            profile=header.profile if header else PROFILE, library=header.library if header else library_identifier()
        )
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


def _last_rosbag2_metadata(scans: Sequence[FileScan]) -> dict[str, Any]:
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


def reindex(directory: str | os.PathLike, *, recover: bool = True) -> BagMetadata:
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
        scan = scan_summary(path)
        if scan is None:
            scan = scan_linear(path)
            if recover:
                rewrite(scan)
        scans.append(scan)

    topics: dict[str, TopicEntry] = {}
    files: list[FileEntry] = []
    for scan in scans:
        info = FileEntry(scan.path.name, message_count=scan.message_count)
        if scan.message_count:
            info.start, info.end = scan.start, scan.end
        files.append(info)
        for channel_id, channel in sorted(scan.channels.items()):
            schema = scan.schemas.get(channel.schema_id)
            qos_text = channel.metadata.get("offered_qos_profiles", "")
            topic = topics.get(channel.topic)
            if topic is None:
                try:
                    qos = parse_qos_profiles(qos_text, f"{scan.path.name}: {channel.topic}")
                except ValueError:
                    qos = []
                topic = TopicEntry(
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
    metadata = bag_metadata(
        topics.values(),
        files,
        ros_distro=str(stored.get("ros_distro") or default_ros_distro()),
        custom_data=stored.get("custom_data") or None,
        compression_format=str(stored.get("compression_format") or ""),
        compression_mode=str(stored.get("compression_mode") or ""),
    )
    write_metadata_file(directory, metadata)
    return metadata
