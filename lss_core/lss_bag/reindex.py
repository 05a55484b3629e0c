"""Reindex a rosbag2 bag with MCAP storage: rebuild ``metadata.yaml`` from its ``.mcap`` files.

As ``ros2 bag reindex``, and more: every file is read record by record and
every chunk checked (CRC, decompression, its records), with damaged ranges
skipped (:mod:`lss_bag.integrity`); a file that is not complete (cut by a
SIGKILL, damaged, or with messages on lost channels) is rewritten as a
complete MCAP file holding every readable message.

``mcap`` is imported by the functions that read or write a file, so that
``import lss_bag`` works where it is not installed.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from lss_bag.integrity import FileScan, scan_file
from lss_bag.metadata import (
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

__all__ = ["reindex", "reindex_with_report", "rewrite"]


def rewrite(scan: FileScan, default_chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
    """Write the readable records of a damaged file as a complete MCAP file (atomically).

    ``default_chunk_size`` (uncompressed bytes) is used when the scan saw no chunk.
    """
    mcap_module()
    from mcap.records import Message, Metadata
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
        # Every schema and channel first: the one that registered a channel may be in a lost chunk and be
        # known from the summary only.
        for schema_id, record in sorted(scan.schemas.items()):
            schema_ids[schema_id] = writer.register_schema(record.name, record.encoding, record.data)
        for channel_id, record in sorted(scan.channels.items()):
            channel_ids[channel_id] = writer.register_channel(
                record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0), dict(record.metadata)
            )
        for record in scan.records:
            if isinstance(record, Message):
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
    read in full with :func:`lss_bag.integrity.scan_file`: every chunk's CRC,
    decompression and records are checked, and reading resumes after a
    damaged range at the next chunk that passes those checks, so the summary
    is never taken on trust. With ``recover`` (default) a file that is not
    complete (cut by a SIGKILL, damaged, or holding messages whose channel is
    lost) is rewritten, atomically, as a complete MCAP file with every
    readable message, so that readers which need the summary and footer
    (rosbags, seeking mcap readers) read it in full; the unreadable ranges are
    dropped. Topics come from the channels (type from the schema name, QoS and
    type hash from the channel metadata); ``ros_distro`` and ``custom_data``
    from the last ``rosbag2`` metadata record found. Returns the new metadata
    (``rosbag2_bagfile_information``); :func:`reindex_with_report` returns the
    file scans as well.
    """
    return reindex_with_report(directory, recover=recover)[0]


def reindex_with_report(directory: str | os.PathLike, *, recover: bool = True) -> tuple[BagMetadata, list[FileScan]]:
    """:func:`reindex`, and what was found in each file (as it was before any rewrite)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise NotADirectoryError(f"{directory} is not a bag directory")
    paths = sorted((p for p in directory.glob("*.mcap") if p.is_file()), key=_file_index)
    if not paths:
        raise FileNotFoundError(f"no .mcap files in {directory}")
    scans = []
    for path in paths:
        scan = scan_file(path)
        if recover and not scan.complete:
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
    return metadata, scans
