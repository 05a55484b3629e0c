"""What is readable in an ``.mcap`` file: every record checked, damage skipped and reported.

:func:`scan_file` reads a file from its first byte to its last, record by
record, and never trusts the summary alone (a file with 4,000 zero bytes in
its middle still has an intact summary and footer):

- a **chunk** is readable when its record lies inside the file, its
  compression is one mcap reads (``""``, ``zstd``, ``lz4``), it decompresses
  to exactly ``uncompressed_size`` bytes, their CRC32 equals
  ``uncompressed_crc`` (unless that is 0, "not computed"), and the records
  inside parse one after the other to its exact end. Its messages are then
  all kept; otherwise none of them is (a chunk is all or nothing);
- every other record must have a known opcode, lie inside the file and
  parse; the data section's CRC (``DataEnd``) and the summary's CRC
  (``Footer``) are checked when they are not 0.

**Resynchronisation.** When a record is unreadable, the bytes from its start
are skipped up to the next offset where a record that can be *validated on
its own* begins: a chunk passing every check above (its CRC makes a false
match practically impossible), a ``Metadata`` record whose fields use up
exactly its length, or a ``DataEnd`` record (length 4). Reading then goes on
record by record from there, so the chunks after a damaged region, the
summary and the footer are found again. Schema, channel and message records
are never taken as resynchronisation points: inside an uncompressed chunk
they would match the damaged chunk's own records. Each skipped range is
reported as a :class:`Damage` (offset, length, why), and a range that runs
to the end of the file without a footer is a file cut short (a SIGKILL).

Schemas and channels are taken from the chunks and from the summary, so the
messages of a readable chunk stay readable when the chunk that registered
their channel is lost; a message whose channel is found nowhere is counted
in :attr:`FileScan.orphan_messages` and is not readable.

``mcap`` (its record classes) is imported when a file is scanned.
"""

from __future__ import annotations

import io
import mmap
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lss_bag.metadata import INT64_MAX
from lss_bag.storage_mcap import mcap_module

__all__ = ["MAGIC", "Damage", "FileScan", "scan_file"]

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = 9  # opcode (1 byte) and length (8 bytes)
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time


@dataclass
class Damage:
    """A range of bytes that could not be read."""

    offset: int
    length: int
    reason: str

    def __str__(self) -> str:
        return f"bytes {self.offset}-{self.offset + self.length - 1}: {self.reason}"


@dataclass
class FileScan:
    """What could be read of one ``.mcap`` file (times in ns since the epoch)."""

    path: Path
    size: int = 0
    header: Any = None
    schemas: dict[int, Any] = field(default_factory=dict)
    channels: dict[int, Any] = field(default_factory=dict)
    channel_counts: dict[int, int] = field(default_factory=dict)  # readable messages per channel id
    message_count: int = 0  # readable messages (in a readable chunk or record, on a known channel)
    start: int = INT64_MAX
    end: int = -1
    metadata: list[Any] = field(default_factory=list)  # data-section Metadata records, in file order
    records: list[Any] = field(default_factory=list)  # readable Message and Metadata records, in file order
    compression: str = "zstd"
    chunk_size: int = 0  # largest uncompressed chunk seen, bytes
    chunks_readable: int = 0
    chunks_damaged: int = 0  # chunks known to be lost: from the chunk index if there is one, else as met
    damage: list[Damage] = field(default_factory=list)
    footer: bool = False  # the footer and the closing magic were read
    summary_messages: int | None = None  # the message count of the summary's Statistics, when it was read
    orphan_messages: int = 0  # messages of readable chunks whose channel is nowhere in the file

    @property
    def damaged_bytes(self) -> int:
        return sum(d.length for d in self.damage)

    @property
    def cut(self) -> bool:
        """The file ends before its footer (the recorder was killed)."""
        return not self.footer

    @property
    def complete(self) -> bool:
        """Every byte was read, footer included: readers can use the file as it is."""
        return self.footer and not self.damage and not self.orphan_messages

    @property
    def lost_messages(self) -> int | None:
        """Messages the summary counts that are not readable (None without a summary)."""
        if self.summary_messages is None:
            return None
        return max(0, self.summary_messages - self.message_count)

    def describe(self) -> str:
        """One line: ``complete``, or how much is readable and what is damaged."""
        if self.complete:
            return "complete"
        parts = []
        damaged = [d for d in self.damage if not d.reason.startswith("cut")]
        if damaged:
            parts.append(
                f"damaged: {self.chunks_damaged} chunk(s) lost, {sum(d.length for d in damaged)} bytes unreadable "
                f"[{'; '.join(str(d) for d in damaged[:3])}{'; ...' if len(damaged) > 3 else ''}]"
            )
        if self.cut:
            tail = [d for d in self.damage if d.reason.startswith("cut")]
            parts.append(
                "incomplete: cut short, no summary and footer"
                + (f", a partial record of {tail[-1].length} bytes at the end" if tail else "")
            )
        if self.orphan_messages:
            parts.append(f"{self.orphan_messages} message(s) on channels defined nowhere")
        return "; ".join(parts)


def _decompress(chunk) -> bytes:
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(chunk.data)
    if chunk.compression == "":
        return chunk.data
    raise ValueError(f"unknown chunk compression {chunk.compression!r}")


def _chunk_records(chunk) -> list[Any]:
    """The schema, channel and message records of a chunk, or ValueError if any check fails."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Message, Schema

    try:
        data = _decompress(chunk)
    except ImportError:
        raise
    except Exception as err:  # zstd.ZstdError, lz4's RuntimeError, ...
        raise ValueError(f"chunk does not decompress: {err}") from None
    if len(data) != chunk.uncompressed_size:
        raise ValueError(f"chunk decompresses to {len(data)} bytes, not {chunk.uncompressed_size}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    out: list[Any] = []
    pos, n = 0, len(data)
    while pos < n:
        if pos + _RECORD_HEAD > n:
            raise ValueError("chunk ends in a record header")
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        body_start, end = pos + _RECORD_HEAD, pos + _RECORD_HEAD + length
        if end > n:
            raise ValueError("a record runs past the end of its chunk")
        if opcode == 0x05:  # MESSAGE
            if length < _MESSAGE_HEAD.size:
                raise ValueError("message record too short")
            channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(data, body_start)
            out.append(
                Message(
                    channel_id, log_time, bytes(data[body_start + _MESSAGE_HEAD.size : end]), publish_time, sequence
                )
            )
        elif opcode in (0x03, 0x04):  # SCHEMA, CHANNEL
            stream = ReadDataStream(io.BytesIO(data[body_start:end]))
            try:
                out.append((Schema if opcode == 0x03 else Channel).read(stream))
            except Exception as err:
                raise ValueError(f"unparsable record in chunk: {type(err).__name__}") from None
        elif opcode == 0:
            raise ValueError("opcode 0 in chunk")
        pos = end
    return out


class _Reader:
    """One pass over a mapped file; see the module docstring."""

    def __init__(self, buf, scan: FileScan):
        import mcap.records as r

        self.buf, self.n, self.scan, self.r = buf, len(buf), scan, r
        self.classes = {
            0x01: r.Header,
            0x02: r.Footer,
            0x03: r.Schema,
            0x04: r.Channel,
            0x06: r.Chunk,
            0x07: r.MessageIndex,
            0x08: r.ChunkIndex,
            0x09: r.Attachment,
            0x0A: r.AttachmentIndex,
            0x0B: r.Statistics,
            0x0C: r.Metadata,
            0x0D: r.MetadataIndex,
            0x0E: r.SummaryOffset,
            0x0F: r.DataEnd,
        }
        self.good_chunks: set[int] = set()
        self.indexed_chunks: set[int] = set()
        self.chunks_failed = 0
        self.pending: list[Any] = []  # messages waiting for the end, when their channel may be in the summary
        self.data_end: int | None = None  # offset of the DataEnd record

    def record_at(self, pos: int, *, exact: bool = False):
        """(record, end) of the record at ``pos``; ValueError says why it is unreadable."""
        from mcap.data_stream import ReadDataStream

        if pos + _RECORD_HEAD > self.n:
            raise ValueError("cut: record header past the end of the file")
        opcode = self.buf[pos]
        (length,) = struct.unpack_from("<Q", self.buf, pos + 1)
        end = pos + _RECORD_HEAD + length
        if opcode not in self.classes and opcode != 0x05:
            raise ValueError(f"unknown opcode 0x{opcode:02x}")
        if end > self.n:
            raise ValueError(f"cut: a record of {length} bytes runs past the end of the file")
        body = self.buf[pos + _RECORD_HEAD : end]
        if opcode == 0x05:
            if length < _MESSAGE_HEAD.size:
                raise ValueError("message record too short")
            channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(body)
            return self.r.Message(channel_id, log_time, body[_MESSAGE_HEAD.size :], publish_time, sequence), end
        stream = ReadDataStream(io.BytesIO(body))
        try:
            record = self.classes[opcode].read(stream)
        except Exception as err:
            raise ValueError(f"unparsable {self.classes[opcode].__name__} record ({type(err).__name__})") from None
        if (exact or opcode == 0x06) and stream.count != length:
            raise ValueError(f"{self.classes[opcode].__name__} record length mismatch")
        if opcode == 0x02 and length != 20:
            raise ValueError("footer length is not 20")
        if opcode == 0x0F and length != 4:
            raise ValueError("DataEnd length is not 4")
        if opcode == 0x06:
            record = (record, _chunk_records(record))
        return record, end

    def resync(self, start: int) -> int:
        """The next offset >= start where a self-validating record begins, else the end of the file."""
        pos = start
        while pos < self.n:
            candidates = [i for i in (self.buf.find(bytes([op]), pos) for op in (0x06, 0x0C, 0x0F)) if i >= 0]
            if not candidates:
                return self.n
            pos = min(candidates)
            try:
                self.record_at(pos, exact=True)
                return pos
            except ImportError:
                raise
            except Exception:
                pos += 1
        return self.n

    def take(self, record, pos: int) -> None:
        r, scan = self.r, self.scan
        if isinstance(record, tuple):  # a chunk and its records
            chunk, inner = record
            self.good_chunks.add(pos)
            scan.chunks_readable += 1
            scan.chunk_size = max(scan.chunk_size, chunk.uncompressed_size)
            if scan.chunks_readable == 1:
                scan.compression = chunk.compression or "none"
            for item in inner:
                self.take(item, pos)
        elif isinstance(record, r.Header):
            scan.header = scan.header or record
        elif isinstance(record, r.Schema):
            scan.schemas.setdefault(record.id, record)
        elif isinstance(record, r.Channel):
            scan.channels.setdefault(record.id, record)
        elif isinstance(record, r.Message):
            scan.records.append(record)
        elif isinstance(record, r.Metadata):
            if self.data_end is None:
                scan.metadata.append(record)
                scan.records.append(record)
        elif isinstance(record, r.ChunkIndex):
            self.indexed_chunks.add(record.chunk_start_offset)
        elif isinstance(record, r.Statistics):
            scan.summary_messages = record.message_count

    def run(self) -> None:
        r, buf, n, scan = self.r, self.buf, self.n, self.scan
        pos = 0
        if buf[:8] == MAGIC:
            pos = 8
        else:
            nxt = self.resync(0)
            scan.damage.append(Damage(0, nxt, "no MCAP magic" if n >= 8 else "cut: shorter than the magic"))
            pos = nxt
        while pos < n:
            try:
                record, end = self.record_at(pos)
            except ImportError:
                raise
            except Exception as err:
                reason = str(err)
                if self.buf[pos] == 0x06 and not reason.startswith("cut"):
                    self.chunks_failed += 1
                nxt = self.resync(pos + 1)
                if nxt < n and reason.startswith("cut: "):  # a damaged length, not the end of the file
                    reason = reason[len("cut: ") :]
                scan.damage.append(Damage(pos, nxt - pos, reason))
                pos = nxt
                continue
            if isinstance(record, r.DataEnd):
                self.data_end = pos
                if record.data_section_crc and not scan.damage:
                    with memoryview(buf) as view, view[:pos] as data:
                        crc = zlib.crc32(data)
                    if crc != record.data_section_crc:
                        scan.damage.append(Damage(0, pos, "data section CRC mismatch (a record not checked above)"))
            if isinstance(record, r.Footer):
                if end + 8 == n and buf[end:] == MAGIC:
                    scan.footer = self.footer_crc_ok(record, pos)
                    if not scan.footer:
                        scan.damage.append(
                            Damage(record.summary_start, pos - record.summary_start, "summary CRC mismatch")
                        )
                    pos = n
                    break
                scan.damage.append(Damage(end, n - end, "bytes after the footer"))
                pos = n
                break
            self.take(record, pos)
            pos = end
        self.finish()

    def footer_crc_ok(self, footer, pos: int) -> bool:
        if not footer.summary_crc or not footer.summary_start:
            return True
        return zlib.crc32(self.buf[footer.summary_start : pos + _RECORD_HEAD + 16]) == footer.summary_crc

    def finish(self) -> None:
        scan = self.scan
        known = scan.channels
        kept = []
        for record in scan.records:
            if isinstance(record, self.r.Message):
                if record.channel_id not in known:
                    scan.orphan_messages += 1
                    continue
                scan.channel_counts[record.channel_id] = scan.channel_counts.get(record.channel_id, 0) + 1
                scan.message_count += 1
                scan.start = min(scan.start, record.log_time)
                scan.end = max(scan.end, record.log_time)
            kept.append(record)
        scan.records = kept
        if self.indexed_chunks:
            scan.chunks_damaged = len(self.indexed_chunks - self.good_chunks)
        else:
            scan.chunks_damaged = self.chunks_failed


def scan_file(path: str | Path) -> FileScan:
    """Read every record of an ``.mcap`` file; see the module docstring for what counts as readable."""
    mcap_module()
    path = Path(path)
    scan = FileScan(path=path)
    with open(path, "rb") as handle:
        scan.size = size = handle.seek(0, io.SEEK_END)
        if size == 0:
            scan.damage.append(Damage(0, 0, "cut: empty file"))
            return scan
        with mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            _Reader(buf, scan).run()
    return scan
