#!/usr/bin/env python3
"""Compare two ``lss run`` output directories record by record: equal runs exit 0.

Usage::

    .venv/bin/python tools/compare_runs.py RUN_A RUN_B [--pairs] [--ignore FIELD ...]

Each RUN is an ``lss run --out`` directory (``bag/``, ``summary.json``,
``plots/``). With ``--pairs`` RUN_A and RUN_B are parent directories and every
run directory found in both (a subdirectory with a ``summary.json``) is
compared with its namesake.

What must be equal:

* the bag: the same topics with the same types, and on each topic the same
  messages in the same order, decoded (rclpy) field by field, floats bit for
  bit. Left out: the fields that differ from one run to the next by design,
  the MACs (``mac``: a new run key each run) and a controller host's random
  ``incarnation``. ``/diagnostics`` holds the plant's status once a wall
  second besides its events: the periodic reports (``running``,
  ``waiting``, ``finished``) are left out, and the events keep every value
  but the wall-clock ``steps_per_s``.
* ``summary.json``: every key but the wall-clock figures (:data:`WALL_KEYS`), the
  bag's path, and the plant status values sampled at a wall-clock instant
  (:data:`WALL_STATUS_KEYS`).
* the figures in ``plots/``: the same files, each byte-equal or else equal in
  its decoded pixels.

Prints one line per compared item and, for a difference, the first field
that differs. Exit status: 0 all equal, 1 a difference, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

#: Message fields that differ per run by design: the MAC under each run's own key, a host's random incarnation.
IGNORED_FIELDS = {"mac", "incarnation"}
#: summary.json keys measured on the wall clock (or naming the output directory).
WALL_KEYS = {"wall_time_s", "step0_wall_time", "startup_s", "steps_per_s", "real_time_factor", "bag"}
#: Keys of summary.json's ``plant_status``: the plant's last periodic report, taken at a wall-clock instant.
WALL_STATUS_KEYS = {"step", "t", "steps", "steps_per_s"}
#: The plant's periodic /diagnostics reports (once a wall second): their number and values depend on the speed.
PERIODIC_STATUS = {"running", "waiting", "finished"}


def _plain(value, ignored):
    """A decoded message as nested dicts and lists, floats as their exact hex form."""
    if hasattr(value, "get_fields_and_field_types"):
        return {
            name: _plain(getattr(value, name), ignored)
            for name in value.get_fields_and_field_types()
            if name not in ignored
        }
    if isinstance(value, float):
        return value.hex() if math.isfinite(value) or math.isinf(value) else "nan:" + repr(value)
    if isinstance(value, (str, bytes, bool, int)) or value is None:
        return value
    try:
        items = list(value)
    except TypeError:
        return repr(value)
    return [_plain(v.item() if hasattr(v, "item") else v, ignored) for v in items]


def _diagnostics(message: dict) -> dict | None:
    """A /diagnostics message without the plant's periodic reports and wall-clock values (None: nothing left)."""
    kept = []
    for status in message.get("status", []):
        if status.get("hardware_id") == "lss_plant" and status.get("message") in PERIODIC_STATUS:
            continue
        status = dict(status)
        status["values"] = [kv for kv in status.get("values", []) if kv.get("key") != "steps_per_s"]
        kept.append(status)
    if not kept:
        return None
    return {**message, "status": kept}


def _files(bag: Path) -> list[Path]:
    files = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rpartition("_")[2] or 0))
    if not files:
        raise FileNotFoundError(f"{bag}: no .mcap file")
    return files


def bag_topics(bag: Path) -> dict[str, str]:
    """{topic: type} of every .mcap file of ``bag``."""
    from mcap.reader import make_reader

    topics = {}
    for path in _files(bag):
        with open(path, "rb") as handle:
            summary = make_reader(handle).get_summary()
            for channel in summary.channels.values():
                topics[channel.topic] = summary.schemas[channel.schema_id].name
    return topics


def topic_messages(bag: Path, topic: str, ignored=IGNORED_FIELDS):
    """The decoded messages of ``topic`` in ``bag``, one at a time, in file and log order."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from lss_bag.message_definitions import import_message_class

    cls = None
    for path in _files(bag):
        with open(path, "rb") as handle:
            for schema, _channel, message in make_reader(handle).iter_messages(topics=[topic]):
                if cls is None:
                    cls = import_message_class(schema.name)
                decoded = _plain(deserialize_message(message.data, cls), ignored)
                if topic == "/diagnostics":
                    decoded = _diagnostics(decoded)
                    if decoded is None:
                        continue
                yield decoded


def first_difference(a, b, path: str = "") -> str | None:
    """Where ``a`` and ``b`` first differ (a field path and both values), or None when equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            if key not in a or key not in b:
                return f"{path}.{key}: only in {'B' if key not in a else 'A'}"
            found = first_difference(a[key], b[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} items against {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            found = first_difference(x, y, f"{path}[{i}]")
            if found:
                return found
        return None
    return None if a == b else f"{path}: {a!r} against {b!r}"


def compare_bags(a: Path, b: Path) -> list[str]:
    """One line per topic: equal, or the first difference (the messages are read one pair at a time)."""
    import itertools

    topics_a, topics_b = bag_topics(a), bag_topics(b)
    lines = []
    missing = object()
    for topic in sorted(set(topics_a) | set(topics_b)):
        if topic not in topics_a or topic not in topics_b:
            lines.append(f"DIFF bag {topic}: only in {'B' if topic not in topics_a else 'A'}")
            continue
        if topics_a[topic] != topics_b[topic]:
            lines.append(f"DIFF bag {topic}: type {topics_a[topic]} against {topics_b[topic]}")
            continue
        count, found = 0, None
        pairs = itertools.zip_longest(topic_messages(a, topic), topic_messages(b, topic), fillvalue=missing)
        for i, (x, y) in enumerate(pairs):
            if x is missing or y is missing:
                found = f": {'A' if x is missing else 'B'} ends at message {i}"
                break
            found = first_difference(x, y)
            if found:
                found = f": message {i}{found}"
                break
            count += 1
        lines.append(f"DIFF bag {topic}{found}" if found else f"same bag {topic}: {count} messages")
    return lines


def comparable_summary(path: Path) -> dict:
    """summary.json without its wall-clock figures."""
    summary = json.loads(path.read_text())
    out = {k: v for k, v in summary.items() if k not in WALL_KEYS}
    status = out.get("plant_status")
    if isinstance(status, dict):
        out["plant_status"] = {k: v for k, v in status.items() if k not in WALL_STATUS_KEYS}
    return out


def compare_summaries(a: Path, b: Path) -> list[str]:
    found = first_difference(comparable_summary(a), comparable_summary(b))
    return [f"DIFF summary.json{found}" if found else "same summary.json"]


def _pixels(path: Path):
    import matplotlib.image

    return matplotlib.image.imread(path)


def compare_plots(a: Path, b: Path) -> list[str]:
    if not a.is_dir() and not b.is_dir():
        return []
    names_a = {p.name for p in a.glob("*")} if a.is_dir() else set()
    names_b = {p.name for p in b.glob("*")} if b.is_dir() else set()
    lines = []
    for name in sorted(names_a | names_b):
        if name not in names_a or name not in names_b:
            lines.append(f"DIFF plots/{name}: only in {'B' if name not in names_a else 'A'}")
        elif (a / name).read_bytes() == (b / name).read_bytes():
            lines.append(f"same plots/{name}")
        elif name.endswith(".png"):
            import numpy as np

            pa, pb = _pixels(a / name), _pixels(b / name)
            same = pa.shape == pb.shape and np.array_equal(pa, pb)
            lines.append(f"{'same' if same else 'DIFF'} plots/{name}{' (pixels)' if same else ': pixels differ'}")
        else:
            lines.append(f"DIFF plots/{name}: bytes differ")
    return lines


def compare_runs(a: Path, b: Path) -> list[str]:
    """Every comparison of two run directories, one line each."""
    lines = compare_summaries(a / "summary.json", b / "summary.json")
    if (a / "bag").is_dir() or (b / "bag").is_dir():
        lines += compare_bags(a / "bag", b / "bag")
    return lines + compare_plots(a / "plots", b / "plots")


def _runs_in(parent: Path) -> set[str]:
    return {p.parent.name for p in parent.glob("*/summary.json")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("a", type=Path, help="a run directory (or, with --pairs, a directory of runs)")
    parser.add_argument("b", type=Path, help="the run directory to compare it with")
    parser.add_argument("--pairs", action="store_true", help="compare each run found in both directories")
    parser.add_argument(
        "--ignore", action="append", default=[], metavar="FIELD", help="also leave out this message field"
    )
    args = parser.parse_args(argv)
    IGNORED_FIELDS.update(args.ignore)
    if args.pairs:
        names = sorted(_runs_in(args.a) & _runs_in(args.b))
        missing = sorted(_runs_in(args.a) ^ _runs_in(args.b))
        if not names:
            print(f"no run directory in both {args.a} and {args.b}", file=sys.stderr)
            return 2
        pairs = [(args.a / n, args.b / n, n) for n in names]
    else:
        missing = []
        pairs = [(args.a, args.b, args.a.name)]
    differ = bool(missing)
    for name in missing:
        print(f"DIFF {name}: in one directory only")
    for a, b, name in pairs:
        for path in (a, b):
            if not (path / "summary.json").is_file():
                print(f"{path}: not a run directory (no summary.json)", file=sys.stderr)
                return 2
        lines = compare_runs(a, b)
        bad = [line for line in lines if line.startswith("DIFF")]
        differ |= bool(bad)
        print(f"{name}: {'equal' if not bad else f'{len(bad)} difference(s)'}")
        for line in lines:
            print(f"  {line}")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
