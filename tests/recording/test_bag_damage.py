"""Issue 12 item 16: a damaged chunk is reported, and reindex keeps every readable message.

The bag is written with small chunks; zero bytes are then written over a
range of one ``.mcap`` file (its size unchanged, the summary and footer
intact). What should stay readable is worked out from the undamaged file
with mcap's own reader: the messages of every chunk that does not overlap
the range. ``lss bag info`` and ``lss bag reindex`` must say exactly that,
and the reindexed bag must be read in full by rosbags and mcap-ros2-support.
"""

from __future__ import annotations

import json
import random
import warnings
from pathlib import Path

import pytest

pytest.importorskip("mcap")

from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from rosbags.highlevel import AnyReader

import lss_bag
from lss_bag.integrity import scan_file
from lss_cli.main import main

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages

pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

COUNT = 3000
T0 = 1_700_000_000_000_000_000


def string_cdr(text: str) -> bytes:
    raw = text.encode() + b"\0"
    return b"\x00\x01\x00\x00" + len(raw).to_bytes(4, "little") + raw + b"\0" * (-len(raw) % 4)


def write_bag(bag: Path, compression: str = "zstd") -> Path:
    rnd = random.Random(7)
    with lss_bag.Rosbag2McapWriter(bag, chunk_size=4096, compression=compression) as writer:
        writer.add_topic("/x", "std_msgs/msg/String", lss_bag.qos_profiles_yaml([lss_bag.qos_profile_dict(depth=5)]))
        for i in range(COUNT):
            noise = "".join(rnd.choice("abcdefghijklmnop") for _ in range(rnd.randint(0, 60)))
            writer.write("/x", string_cdr(f"m{i}:{noise}"), T0 + i * 1000)
    (path,) = bag.glob("*.mcap")
    return path


def chunk_messages(path: Path) -> list[tuple[int, int, list[int]]]:
    """(start offset, length, message log times) of every chunk, from the intact file's chunk index."""
    out = []
    with open(path, "rb") as handle:
        summary = make_reader(handle).get_summary()
        for index in summary.chunk_indexes:
            handle.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(handle))
            times = [r.log_time for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]
            out.append((index.chunk_start_offset, index.chunk_length, times))
    return out


def overwrite(path: Path, offset: int, data: bytes) -> None:
    with open(path, "r+b") as handle:
        handle.seek(offset)
        handle.write(data)


def survivors(chunks, ranges) -> tuple[set[int], int]:
    """Log times of the messages in chunks that no damaged range touches, and how many chunks are hit."""
    kept, hit = set(), 0
    for start, length, times in chunks:
        if any(a < start + length and start < a + n for a, n in ranges):
            hit += 1
        else:
            kept.update(times)
    return kept, hit


def run_lss(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def read_with_both_readers(bag: Path) -> tuple[list[int], list[int]]:
    with AnyReader([bag]) as reader:
        rosbags_times = [t for _, t, _ in reader.messages()]
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)  # every message decodes
    mcap_times = []
    for path in sorted(bag.glob("*.mcap")):
        mcap_times += [m.log_time_ns for m in read_ros2_messages(str(path))]
    return rosbags_times, mcap_times


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_zeroed_middle_is_reported_and_reindex_keeps_every_readable_message(tmp_path, capsys, compression):
    bag = tmp_path / "bag"
    path = write_bag(bag, compression)
    chunks = chunk_messages(path)
    assert len(chunks) > 20 and sum(len(t) for *_, t in chunks) == COUNT
    damage = [(path.stat().st_size // 2, 4000)]
    overwrite(path, damage[0][0], bytes(damage[0][1]))
    kept, hit = survivors(chunks, damage)
    assert 0 < len(kept) < COUNT and hit >= 1

    scan = scan_file(path)
    assert not scan.complete and scan.footer  # the summary and footer are intact: not a reason to trust them
    assert scan.message_count == len(kept) and scan.summary_messages == COUNT
    assert scan.chunks_damaged == hit and scan.chunks_readable == len(chunks) - hit
    assert {m.log_time for m in scan.records if hasattr(m, "log_time")} == kept
    (region,) = scan.damage
    assert region.offset <= damage[0][0] and region.offset + region.length >= sum(damage[0])

    code, out, err = run_lss(capsys, "bag", "info", str(bag))
    assert code == 0, err
    assert "Messages:          3000" in out  # what metadata.yaml says ...
    assert f"Readable:          {len(kept)} of {COUNT} messages in metadata.yaml; DAMAGED" in out  # ... and what is
    assert f"bag_0.mcap: {len(kept)} of {COUNT} messages readable (damaged: {hit} chunk(s) lost" in out
    assert f"{region.length} bytes unreadable" in out
    code, out, _ = run_lss(capsys, "bag", "info", str(bag), "--json")
    readable = json.loads(out)["readable"]
    assert readable["checked"] and not readable["complete"] and readable["message_count"] == len(kept)
    assert readable["files"][0]["chunks_damaged"] == hit

    code, out, _ = run_lss(capsys, "bag", "info", str(bag), "--no-check")
    assert "Readable:          not checked (--no-check)" in out

    code, out, err = run_lss(capsys, "bag", "reindex", str(bag))
    assert code == 0, err
    assert f"1 topic(s), {len(kept)} messages; metadata.yaml rebuilt" in out.splitlines()[0]
    assert f"  bag_0.mcap: {len(kept)} of {COUNT} messages readable (damaged: {hit} chunk(s) lost" in out
    assert "(complete)" not in out and "rewritten with its readable records" in out
    assert lss_bag.read_metadata(bag)["message_count"] == len(kept)

    rosbags_times, mcap_times = read_with_both_readers(bag)
    assert sorted(rosbags_times) == sorted(mcap_times) == sorted(kept)
    assert scan_file(path).complete
    code, out, _ = run_lss(capsys, "bag", "info", str(bag))
    assert f"Readable:          {len(kept)} messages, 1 file(s) complete" in out

    code, out, _ = run_lss(capsys, "bag", "reindex", str(bag))  # now there is nothing to repair
    assert f"  bag_0.mcap: {len(kept)} messages (complete)" in out


def test_damage_at_the_start_and_a_cut_end(tmp_path, capsys):
    """The header and the chunk that registered the channel are lost (the summary still has the channel),
    garbage in the middle, and the end cut off with the summary: the chunks in between are kept."""
    bag = tmp_path / "bag"
    path = write_bag(bag)
    chunks = chunk_messages(path)
    size = path.stat().st_size
    garbage = random.Random(3).randbytes(3000)
    ranges = [(0, chunks[0][0] + chunks[0][1] + 10), (size // 3, len(garbage))]
    overwrite(path, 0, bytes(ranges[0][1]))
    overwrite(path, ranges[1][0], garbage)
    kept, _ = survivors(chunks, ranges)

    scan = scan_file(path)
    assert scan.message_count == len(kept) and scan.orphan_messages == 0  # channel known from the summary

    code, out, err = run_lss(capsys, "bag", "reindex", str(bag))
    assert code == 0, err
    assert read_with_both_readers(bag) == (sorted(kept), sorted(kept))

    # now cut the repaired file in its last chunk: no summary, so no channel after the first chunk
    path = next(bag.glob("*.mcap"))
    chunks = chunk_messages(path)
    last_start, last_length, last_times = chunks[-1]
    with open(path, "r+b") as handle:
        handle.truncate(last_start + last_length // 2)
    scan = scan_file(path)
    assert scan.cut and not scan.complete and scan.summary_messages is None
    assert scan.message_count == len(kept) - len(last_times)
    code, out, err = run_lss(capsys, "bag", "reindex", str(bag))
    assert code == 0, err
    assert f"bag_0.mcap: {len(kept) - len(last_times)} messages readable (incomplete: cut short" in out
    kept -= set(last_times)
    assert read_with_both_readers(bag) == (sorted(kept), sorted(kept))
