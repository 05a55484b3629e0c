"""``lss bag``: record, inspect and repair rosbag2 bags (Jazzy layout, MCAP storage).

::

    lss bag record [-a | TOPIC ...] [--out DIR] [--domain N] [--split-size BYTES] [--split-duration S]
                   [--compression zstd|none]
    lss bag info DIR [--json]
    lss bag reindex DIR

``record`` runs the recorder node (:mod:`sim_node.recorder_node`)
as a child process with the matching parameters and forwards one SIGINT to
it on Ctrl-C (or SIGTERM/SIGHUP); the recorder finalizes the bag and its exit
code is returned. ``info`` prints what ``ros2 bag info`` prints (rosbag2
Jazzy's ``format_bag_meta_data``), read from ``metadata.yaml``, plus one QoS
line per topic and a ``Readable:`` line: what a check of every chunk of the
``.mcap`` files found (:func:`lss_bag.integrity.scan_file`). ``reindex`` rebuilds ``metadata.yaml`` from the ``.mcap``
files (:func:`lss_bag.reindex`), keeping every readable message of a damaged or
cut file, and says per file how many messages are readable and what is damaged.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

# Constants only: neither module imports mcap (only reading or writing a file does), so every `lss` command,
# `lss db` included, starts without it. reindex and mcap are imported inside the functions that use them.
from lss_bag.gaps import MISSING_KEY, RECORDED_QOS_KEY, parse_report
from lss_bag.metadata import INT64_MAX
from lss_bag.storage_mcap import DEFAULT_CHUNK_SIZE, MIN_SPLIT_SIZE
from lss_cli.common import default_out, domain_id, domain_parent, out_parent
from lss_core.errors import InputError
from lss_core.processes.parent import die_with_parent

#: The recorder node's ``compression`` choices (recorder_node.COMPRESSIONS; that module imports rclpy).
COMPRESSIONS = ("zstd", "none")
#: Topic names and the recorder's patterns (``**``, ``*``, ``?``).
_TOPIC_RE = re.compile(r"^/?[A-Za-z0-9_~{}*?]+(/[A-Za-z0-9_~{}*?]+)*/?$")
#: ``format_bag_meta_data``: the longest label ("Topic information: ") is 19 characters.
INDENT = 19
#: The bag ``lss bag record`` writes without --out (:func:`lss_cli.common.default_out`).
DEFAULT_OUT = "runs/bag-YYYYmmdd-HHMMSS"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bag",
        help="record, inspect and reindex rosbag2 bags (MCAP)",
        description="Bags in Jazzy's rosbag2 layout with MCAP storage: DIR/ holds DIR_0.mcap, DIR_1.mcap, ... and "
        "metadata.yaml.",
    )
    sub = p.add_subparsers(dest="bag_command", metavar="SUBCOMMAND")
    sub.required = True

    rec = sub.add_parser(
        "record",
        help="record topics to a bag (the recorder node); Ctrl-C finalizes it",
        description="Record ROS 2 topics to a bag with the recorder node (/lss/recorder), as a child process. "
        "Ctrl-C (or SIGTERM) is forwarded to it once: it writes the last chunk and metadata.yaml and exits. "
        "Without -a or TOPIC the recorder's default is recorded: /lss/** /clock /diagnostics, the loop's streams "
        "(/lss/substructure_<i>/measurement and /control, /lss/controller_commands, the step acks) left out "
        "unless --streams (or named exactly). "
        "DDS stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set).",
        parents=[
            out_parent(
                "bag directory to create, refused if it exists and is not empty",
                DEFAULT_OUT,
                metavar="DIR",
                deprecated=("-o", "--output"),
            ),
            domain_parent(),
        ],
    )
    rec.add_argument(
        "topics",
        nargs="*",
        metavar="TOPIC",
        help="topic names or patterns (** any characters, * any but /, ? one but /); "
        "a name without a leading / gets one",
    )
    rec.add_argument("-a", "--all", action="store_true", help="record every topic (hidden topics excepted)")
    rec.add_argument(
        "--streams",
        action="store_true",
        help="also record the loop's streams that /lss/** matches (/lss/plant/step holds every "
        "measurement of a step, the U applied and its law; the streams are two more messages per substructure "
        "and step)",
    )
    rec.add_argument(
        "--split-size",
        type=int,
        default=0,
        metavar="BYTES",
        help=f"start a new .mcap file once the current one has this many bytes on disk (0: no split, default; else "
        f">= {MIN_SPLIT_SIZE}). As rosbag2, the size is looked at when a chunk ({DEFAULT_CHUNK_SIZE // 1024} KiB "
        "uncompressed, written compressed) is complete, so a file ends up to one chunk past the size and a size "
        "smaller than one compressed chunk gives one chunk per file",
    )
    rec.add_argument(
        "--split-duration",
        type=float,
        default=0.0,
        metavar="S",
        help="start a new .mcap file after this many seconds of messages (0: no split, default)",
    )
    rec.add_argument(
        "--compression", choices=COMPRESSIONS, default="zstd", help="MCAP chunk compression (default zstd)"
    )
    rec.set_defaults(func=run_record)

    info = sub.add_parser(
        "info",
        help="summary of a bag (as ros2 bag info), with each topic's QoS",
        description="Print a bag's summary from its metadata.yaml in the format of `ros2 bag info` (Jazzy), plus "
        "the offered QoS of each topic (reliability, durability, then 'depth N' for keep_last history or 'history "
        "NAME' for any other: keep_all, system_default, unknown). Start and End are in local time. A last "
        "'Readable:' line says how many messages the .mcap files really hold: every chunk's CRC, decompression and "
        "records are checked, and damaged or cut files are listed with their readable messages, lost chunks and "
        "unreadable bytes (repair them with `lss bag reindex`).",
    )
    info.add_argument("bag", metavar="DIR", help="bag directory")
    info.add_argument(
        "--json", action="store_true", help="print the summary as JSON (times in ns since the epoch, sizes in bytes)"
    )
    info.add_argument(
        "--no-check",
        action="store_true",
        help="do not read the .mcap files (by default every chunk's CRC, decompression and records are checked and "
        "the 'Readable:' line says how many messages are readable; about 1 s per 25 MB)",
    )
    info.set_defaults(func=run_info)

    rx = sub.add_parser(
        "reindex",
        help="rebuild metadata.yaml from the .mcap files (as ros2 bag reindex)",
        description="Rebuild DIR/metadata.yaml from DIR/*.mcap, for example after the recorder was killed. Every "
        "chunk is checked (CRC, decompression, records); after a damaged range reading resumes at the next valid "
        "chunk. A file that is cut short (no summary) or damaged is rewritten, atomically, with every readable "
        "message, and the output says how many messages are readable and how many chunks and bytes were lost.",
    )
    rx.add_argument("bag", metavar="DIR", help="bag directory")
    rx.set_defaults(func=run_reindex)


# ------------------------------------------------------------------ record


def recorder_command(args) -> list[str]:
    """The recorder's command line for parsed ``lss bag record`` arguments (checked here)."""
    given = str(args.out) if args.out is not None else str(default_out("bag"))
    output = Path(given).expanduser()
    if output.exists():
        if not output.is_dir():
            raise InputError(given, "--out", given, "exists and is not a directory")
        if any(output.iterdir()):
            raise InputError(given, "--out", given, "exists and is not empty: choose a new bag directory")
    else:
        check_can_make_directory(output, given)
    if args.all and args.topics:
        raise InputError("command line", "-a/TOPIC", " ".join(args.topics), "give either -a or topics, not both")
    topics = []
    for topic in args.topics:
        if not _TOPIC_RE.match(topic):
            raise InputError(
                "command line", "TOPIC", topic, "not a topic name or pattern (letters, digits, _, /, *, ?)"
            )
        topics.append(topic if topic.startswith("/") else "/" + topic)
    if args.split_size < 0 or 0 < args.split_size < MIN_SPLIT_SIZE:
        raise InputError(
            "--split-size", "split_size", args.split_size, f"must be 0 (no split) or >= {MIN_SPLIT_SIZE} bytes"
        )
    if not math.isfinite(args.split_duration) or args.split_duration < 0:
        raise InputError("--split-duration", "split_duration", args.split_duration, "must be a finite number of s >= 0")

    params = {"output": _yaml_quoted(str(output.absolute()))}  # -p values are YAML: a path like 1e3 stays a string
    if args.all:
        params["all"] = "true"
    elif topics:
        params["topics"] = "[" + ",".join(_yaml_quoted(t) for t in topics) + "]"
    if args.streams:
        params["record_streams"] = "true"
    params["split_size"] = str(int(args.split_size))
    params["split_duration"] = repr(float(args.split_duration))
    params["compression"] = args.compression
    cmd = [sys.executable, "-c", "import sys; from sim_node.recorder_node import main; sys.exit(main())", "--ros-args"]
    for name, value in params.items():
        cmd += ["-p", f"{name}:={value}"]
    return cmd


def check_can_make_directory(path: Path, given: str) -> None:
    """InputError unless a directory can be made at ``path``: its nearest existing ancestor is a
    directory in which one can be made (probed with a temporary directory, removed at once)."""
    import tempfile

    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(given, "--out", given, f"cannot be made: {ancestor} is not a directory")
    try:
        Path(tempfile.mkdtemp(prefix=".lss-probe-", dir=ancestor)).rmdir()
    except OSError as exc:
        raise InputError(given, "--out", given, f"cannot be made in {ancestor}: {exc.strerror or exc}") from None


def _yaml_quoted(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def run_record(args) -> int:
    cmd = recorder_command(args)
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id(args))  # --domain, else $ROS_DOMAIN_ID (checked), else 0: ROS's own default
    if not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # DDS on loopback unless asked otherwise
    forwarded = []
    # Its own process group (the terminal's Ctrl-C reaches lss only, which forwards one SIGINT), and
    # SIGTERM if lss dies, even by SIGKILL: the bag is finalized then too.
    proc = subprocess.Popen(
        cmd, env=env, stdin=subprocess.DEVNULL, preexec_fn=die_with_parent(signal.SIGTERM, new_group=True)
    )

    def forward(signum, frame) -> None:
        if not forwarded:
            forwarded.append(signum)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        else:
            print(f"lss bag record: finalizing the bag (recorder pid {proc.pid})", file=sys.stderr, flush=True)

    handled = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {s: signal.getsignal(s) for s in handled}
    try:
        for s in handled:
            signal.signal(s, forward)
        code = proc.wait()
    finally:
        # A KeyboardInterrupt before the handlers were in place, or an error in lss: still finalize the bag.
        if proc.poll() is None:
            if not forwarded:
                proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for s, h in previous.items():
            signal.signal(s, h)
    return 128 - code if code < 0 else code


# -------------------------------------------------------------------- info


def _bag_directory(path_text: str) -> Path:
    path = Path(path_text).expanduser()
    if not path.exists():
        raise InputError(path_text, "bag", None, "no such directory")
    if path.is_file() and path.name == "metadata.yaml":
        path = path.parent
    if not path.is_dir():
        raise InputError(
            path_text, "bag", path_text, "not a bag directory (a bag is a directory with metadata.yaml and .mcap files)"
        )
    return path


def load_metadata(path_text: str) -> tuple[Path, dict]:
    """The bag directory and its ``rosbag2_bagfile_information``; InputError if it is not a bag."""
    import yaml

    directory = _bag_directory(path_text)
    meta_path = directory / "metadata.yaml"
    if not meta_path.is_file():
        if any(directory.glob("*.mcap")):
            raise InputError(
                path_text,
                "metadata.yaml",
                None,
                f"the bag has .mcap files but no metadata.yaml (the recorder was killed?): "
                f"run `lss bag reindex {path_text}` to rebuild it",
            )
        raise InputError(path_text, "metadata.yaml", None, "not a bag: no metadata.yaml and no .mcap files")
    try:
        data = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise InputError(str(meta_path), "metadata.yaml", None, f"unreadable: {str(err).splitlines()[0]}") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise InputError(str(meta_path), "rosbag2_bagfile_information", None, "not a rosbag2 metadata file")
    return directory, info


def _ns(node, key: str) -> int:
    value = (node or {}).get(key, 0) if isinstance(node, dict) else 0
    return int(value or 0)


def _qos_list(topic_metadata: dict) -> list:
    """Offered QoS profiles: a list (version 9) or the YAML text of older versions."""
    import yaml

    value = topic_metadata.get("offered_qos_profiles") or []
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value) or []
        except yaml.YAMLError:
            return []
    return [q for q in value if isinstance(q, dict)] if isinstance(value, list) else []


def bag_summary(path_text: str, *, check: bool = True) -> dict:
    """Everything ``lss bag info`` shows, as plain data (``--json``)."""
    directory, info = load_metadata(path_text)
    files = [str(p) for p in info.get("relative_file_paths") or []]
    per_file = {str(f.get("path")): f for f in info.get("files") or [] if isinstance(f, dict)}
    file_rows, bag_size = [], 0
    for name in files:
        full = directory / name
        size = full.stat().st_size if full.is_file() else None  # as rosbag2: only files that exist count
        bag_size += size or 0
        f = per_file.get(name, {})
        file_rows.append(
            {
                "path": name,
                "size": size,
                "message_count": int(f.get("message_count", 0) or 0),
                "start_ns": _ns(f.get("starting_time"), "nanoseconds_since_epoch") if f else None,
                "duration_ns": _ns(f.get("duration"), "nanoseconds") if f else None,
            }
        )
    topics = []
    for entry in info.get("topics_with_message_count") or []:
        tm = entry.get("topic_metadata") or {}
        topics.append(
            {
                "name": str(tm.get("name", "")),
                "type": str(tm.get("type", "")),
                "message_count": int(entry.get("message_count", 0) or 0),
                "serialization_format": str(tm.get("serialization_format", "")),
                "type_description_hash": str(tm.get("type_description_hash", "") or ""),
                "offered_qos_profiles": _qos_list(tm),
            }
        )
    custom = info.get("custom_data") if isinstance(info.get("custom_data"), dict) else {}
    recorded_qos = _yaml_map(custom.get(RECORDED_QOS_KEY))
    for t in topics:
        q = recorded_qos.get(t["name"])
        t["recorded_qos"] = q if isinstance(q, dict) else None
    topics.sort(key=lambda t: t["name"])  # ros2 bag info's default --sort name
    readable = check_files(directory, files) if check else {"checked": False, "reason": "--no-check", "files": []}
    message_count = int(info.get("message_count", 0) or 0)
    start = _ns(info.get("starting_time"), "nanoseconds_since_epoch")
    duration = _ns(info.get("duration"), "nanoseconds")
    empty = message_count == 0 or start >= INT64_MAX
    return {
        "path": str(directory),
        "version": info.get("version"),
        "storage_identifier": str(info.get("storage_identifier", "")),
        "ros_distro": str(info.get("ros_distro") or "unknown"),
        "files": file_rows,
        "bag_size": bag_size,
        "duration_ns": duration,
        "start_ns": None if empty else start,
        "end_ns": None if empty else start + duration,
        "message_count": message_count,
        "compression_format": str(info.get("compression_format") or ""),
        "compression_mode": str(info.get("compression_mode") or ""),
        "topics": topics,
        "readable": readable,
        # Messages the recorder knows it missed (lss_bag.gaps): one row per topic; [] for none.
        "missing": parse_report(custom.get(MISSING_KEY)),
    }


def _yaml_map(text) -> dict:
    import yaml

    if not text:
        return {}
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    return value if isinstance(value, dict) else {}


def check_files(directory: Path, files: list[str]) -> dict:
    """What is readable in the bag's files (:func:`lss_bag.integrity.scan_file`: every chunk's CRC,
    decompression and records), or ``checked: False`` where ``mcap`` is not installed."""
    try:
        from lss_bag.integrity import scan_file
        from lss_bag.storage_mcap import mcap_module

        mcap_module()
    except ImportError as err:
        return {"checked": False, "reason": str(err), "files": []}
    rows = []
    for name in files:
        path = directory / name
        if not path.is_file():
            rows.append({"path": name, "missing": True, "complete": False, "message_count": 0, "state": "missing"})
            continue
        try:
            scan = scan_file(path)
        except ImportError as err:  # a chunk compression whose decompressor is not installed
            return {"checked": False, "reason": str(err), "files": []}
        except OSError as err:
            rows.append({"path": name, "missing": True, "complete": False, "message_count": 0, "state": str(err)})
            continue
        rows.append(
            {
                "path": name,
                "missing": False,
                "complete": scan.complete,
                "message_count": scan.message_count,
                "summary_message_count": scan.summary_messages,
                "chunks_readable": scan.chunks_readable,
                "chunks_damaged": scan.chunks_damaged,
                "damaged_bytes": scan.damaged_bytes,
                "damage": [{"offset": d.offset, "length": d.length, "reason": d.reason} for d in scan.damage],
                "state": "complete" if scan.complete else scan.describe(),
            }
        )
    return {
        "checked": True,
        "complete": all(r["complete"] for r in rows),
        "message_count": sum(r["message_count"] for r in rows),
        "files": rows,
    }


def format_file_size(size: int) -> str:
    """rosbag2's format_file_size: B without decimals, then KiB, MiB, GiB, TiB with one."""
    value, index = float(size), 0
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    while value >= 1024 and index < 4:
        value /= 1024
        index += 1
    return f"{value:.{0 if index == 0 else 1}f} {units[index]}"


def _seconds(ns: int) -> str:
    """``S.NNNNNNNNN`` as rosbag2 Jazzy's format_duration (nanoseconds, zero-padded)."""
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def format_time_point(ns: int | None) -> str:
    """``Mon DD YYYY HH:MM:SS.NNNNNNNNN (S.NNNNNNNNN)`` in local time (%b %e %Y %H:%M:%S)."""
    if ns is None:
        return "- (no messages)"
    seconds = ns // 1_000_000_000
    local = time.localtime(seconds)
    return f"{time.strftime('%b %e %Y', local)} {time.strftime('%H:%M:%S', local)}.{ns % 1_000_000_000:09d} ({_seconds(ns)})"


def _qos_text(q: dict) -> str:
    return f"{q.get('reliability', '?')}, {q.get('durability', '?')}, " + (
        f"depth {q.get('depth', '?')}" if q.get("history", "keep_last") == "keep_last" else f"history {q['history']}"
    )


def format_qos(profiles: list) -> str:
    """``QoS: reliability, durability, depth N`` per profile (``history NAME`` instead of the depth unless
    keep_last: the depth means nothing for the others), profiles separated by ``; ``."""
    if not profiles:
        return "QoS: (none recorded)"
    return "QoS: " + "; ".join(_qos_text(q) for q in profiles)


def format_summary(s: dict) -> str:
    """The text of ``ros2 bag info`` (Jazzy), with a QoS line under each topic."""
    pad = " " * INDENT
    out = [""]
    files = s["files"] or [{"path": ""}]
    out.append("Files:             " + files[0]["path"])
    out += [pad + f["path"] for f in files[1:]]
    out.append("Bag size:          " + format_file_size(s["bag_size"]))
    out.append("Storage id:        " + s["storage_identifier"])
    out.append("ROS Distro:        " + s["ros_distro"])
    out.append("Duration:          " + _seconds(s["duration_ns"]) + "s")
    out.append("Start:             " + format_time_point(s["start_ns"]))
    out.append("End:               " + format_time_point(s["end_ns"]))
    out.append("Messages:          " + str(s["message_count"]))
    first = True
    for t in s["topics"]:
        line = (
            f"Topic: {t['name']} | Type: {t['type']} | Count: {t['message_count']} | "
            f"Serialization Format: {t['serialization_format']}"
        )
        out.append(("Topic information: " if first else pad) + line)
        recorded = t.get("recorded_qos")
        out.append(
            pad
            + "  "
            + format_qos(t["offered_qos_profiles"])
            + (f"; recorded with {_qos_text(recorded)}" if recorded else "")
        )
        first = False
    if first:
        out.append("Topic information: ")
    out.append("Service:           0")
    out.append("Service information: ")
    out += format_readable(s)
    out += format_missing(s)
    return "\n".join(out)


def format_missing(s: dict) -> list[str]:
    """The ``Missing:`` lines: the messages the recorder knows it missed (not in ``ros2 bag info``)."""
    rows = s.get("missing") or []
    if not rows:
        return []
    total = sum(int(r.get("missing", 0) or 0) for r in rows)
    out = [
        "Missing:           " + f"{total} messages the recorder knows it missed (step numbers), on {len(rows)} topic(s)"
    ]
    out += [" " * INDENT + str(r.get("text") or r.get("topic")) for r in rows]
    return out


def format_readable(s: dict) -> list[str]:
    """The ``Readable:`` lines: what the check of every chunk found (not in ``ros2 bag info``)."""
    check = s.get("readable") or {}
    label = "Readable:          "
    if not check.get("checked"):
        return [label + f"not checked ({check.get('reason', 'no check')})"]
    count, files = check["message_count"], check["files"]
    if check["complete"]:
        return [label + f"{count} messages, {len(files)} file(s) complete (chunk CRCs and decompression checked)"]
    out = [
        label + f"{count} of {s['message_count']} messages in metadata.yaml; DAMAGED or INCOMPLETE: "
        f"`lss bag reindex {s['path']}` keeps the readable ones"
    ]
    for row in files:
        if not row["complete"]:
            total = row.get("summary_message_count")
            of = f" of {total}" if total is not None and total != row["message_count"] else ""
            out.append(" " * INDENT + f"{row['path']}: {row['message_count']}{of} messages readable ({row['state']})")
    return out


def run_info(args) -> int:
    """Exit status 0, or 1 for a bag whose recorder knows it missed messages."""
    summary = bag_summary(args.bag, check=not getattr(args, "no_check", False))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_summary(summary))
    return 1 if summary["missing"] else 0


# ----------------------------------------------------------------- reindex


def run_reindex(args) -> int:
    from lss_bag.reindex import reindex_with_report

    directory = _bag_directory(args.bag)
    paths = sorted(p for p in directory.glob("*.mcap") if p.is_file())
    if not paths:
        raise InputError(args.bag, ".mcap files", None, "not a bag: no .mcap files in the directory")
    had_metadata = (directory / "metadata.yaml").is_file()
    try:
        meta, scans = reindex_with_report(directory)
    except ImportError as err:  # mcap (or its zstd/lz4 decompressor) is not installed
        raise InputError(args.bag, "reindex", None, f"{err}; `lss bag info` works without it") from None
    except (OSError, ValueError) as err:
        raise InputError(args.bag, "reindex", None, f"{type(err).__name__}: {err}") from None
    topics = meta["topics_with_message_count"]
    files = meta["files"]
    print(
        f"reindexed {directory}: {len(files)} file(s), {len(topics)} topic(s), {meta['message_count']} messages; "
        f"metadata.yaml {'rebuilt' if had_metadata else 'written'}"
    )
    for scan in scans:
        if scan.complete:
            print(f"  {scan.path.name}: {scan.message_count} messages (complete)")
        else:
            print(f"  {scan.path.name}: {_readable(scan)} ({scan.describe()}): rewritten with its readable records")
    for t in sorted(topics, key=lambda t: t["topic_metadata"]["name"]):
        tm = t["topic_metadata"]
        print(f"  {tm['name']} [{tm['type']}]: {t['message_count']} messages")
    return 0


def _readable(scan) -> str:
    """``N messages readable``, with ``of M`` when the file's summary counts another number."""
    total = scan.summary_messages
    of = f" of {total}" if total is not None and total != scan.message_count else ""
    return f"{scan.message_count}{of} messages readable"
