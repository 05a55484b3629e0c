"""The ``recorder`` node: records ROS 2 topics to a rosbag2 bag (Jazzy layout, MCAP).

Run it as ``recorder --ros-args -p output:=runs/bag1`` (console script) or
``python -c 'from sim_node.recorder_node import main; main()' --ros-args ...``.
The node is ``/lss/recorder``; ``-r __node:=NAME -r __ns:=/NS`` rename it.

Every ``discovery_period`` seconds it lists the graph's topics and subscribes
to each new topic that matches ``topics`` (or every visible topic with
``all``) once the topic has a publisher. The per-substructure streams
(``/lss/substructure_<i>/measurement`` and ``/control``) and the rest of
the loop's traffic (the hosts' command batches, the manager's step acks),
whose values ``/lss/plant/step`` carries, match ``/lss/**`` but are recorded
only with ``record_streams`` (or ``all``, or when ``topics`` names one
exactly). The subscription is raw (the CDR
bytes are written as received). A topic of the run (:func:`run_profile`) is
read with the reliability and durability the run's own writers use, whatever
another writer on the topic offers (a foreign transient-local writer that
came first must not make the reader refuse the run's volatile one). Any other
topic is read with the QoS that matches all publishers, as rosbag2 adapts it:
RELIABLE if every publisher is reliable, else BEST_EFFORT; TRANSIENT_LOCAL if
every publisher is transient-local (so a latched message published before the
recorder started is recorded), else VOLATILE; a publisher that appears later
and the reader cannot match makes it subscribe again with what matches all.
Always KEEP_LAST with depth 1000 (5000 for ``/lss/plant/step``, as the run's readers of it). A recorder of a
run (``$LSS_RUN_KEY_FILE`` and ``$LSS_RUN_ID`` set) checks each plant step's MAC on its bytes and does not
write a forged one (it counts and logs them): writing each forged step of a flood left it behind the flood,
and real steps were lost from its history. The publishers' offered QoS profiles (with
the history and depth of the run's writers where DDS discovery does not tell
them: it never does) and the type hash go into the bag (channel metadata and
metadata.yaml), and the QoS each topic was read with into metadata.yaml's
``custom_data`` (:data:`RECORDED_QOS_KEY`).

What it missed: the run's streams carry their step (the plant's step, each
measurement, command and ack); the recorder keeps a ledger of the steps it
recorded (:class:`lss_bag.gaps.StepLedger`) and, at the end, writes the
messages it knows it missed (steps skipped inside a topic's range, and steps
before a topic's first message since the run's first recorded plant step or
the substructure's attachment) into ``custom_data``
(:data:`lss_bag.gaps.MISSING_KEY`), says them on stderr, and exits 1.

Log time: rclpy 7.1.6's EventsExecutor cannot call a subscription callback
that takes the message info (``received_timestamp``): it raises SystemError.
So each message is stamped with the system (wall) clock, ``time.time_ns()``
(the clock of RCL_SYSTEM_TIME), when its callback starts; log time and publish
time of the MCAP message are both that time.

SIGINT and SIGTERM (rclpy's signal handlers) shut the context down and stop
the executor; the recorder then takes what DDS delivered that no callback took
yet (a reliable writer counts it as acknowledged already), finalizes the bag
(last chunk, summary, metadata.yaml) and exits 0 (1 if it missed messages). The executor is spun with a
timeout: in rclpy 7.1.6 ``EventsExecutor.spin()`` busy-loops at 100 % CPU and
never returns on a signal.
"""

from __future__ import annotations

import contextlib
import re
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from lss_bag import (
    DEFAULT_CHUNK_SIZE,
    MIN_SPLIT_SIZE,
    Rosbag2McapWriter,
    message_definitions,
    qos_profile_dict,
    qos_profiles_yaml,
)
from lss_bag.gaps import MISSING_KEY, RECORDED_QOS_KEY, StepLedger, recorded_qos_yaml, report_yaml
from lss_ros import message_auth, ros_graph, wire
from lss_ros.authentic_reader import RejectionLog, plant_step_check
from lss_ros.node_parameters import ParameterSpec, declare_parameters

__all__ = ["DEFAULT_TOPICS", "RecorderConfigError", "RecorderNode", "main", "offered_qos_dict", "topic_pattern"]

NODE_NAME = ros_graph.RECORDER_NODE
NODE_NAMESPACE = ros_graph.NAMESPACE
DEFAULT_TOPICS = list(ros_graph.RECORDED_TOPICS)
SUBSCRIPTION_DEPTH = 1000
COMPRESSIONS = ("zstd", "none")
SPIN_TIMEOUT = 1.0  # s, one spin of the executor between two looks at rclpy.ok()
_STREAM_TOPIC = re.compile(r"^" + re.escape(ros_graph.NAMESPACE) + r"/substructure_\d+/(measurement|control)$")


def run_profile(topic: str) -> str | None:
    """The name of the profile (:func:`lss_ros.ros_graph.qos_profiles`) the run's writers of ``topic`` use,
    or None for a topic that is not the run's."""
    fixed = {
        ros_graph.PLANT_STEP_TOPIC: "plant_step",
        ros_graph.STEP_ACK_TOPIC: "step_ack",
        ros_graph.COMMAND_BATCH_TOPIC: "command_batch",
        ros_graph.ASSEMBLY_STATE_TOPIC: "assembly_state",
        ros_graph.CONTROLLER_HOSTS_TOPIC: "controller_hosts",
        ros_graph.CLOCK_TOPIC: "clock",
        ros_graph.DIAGNOSTICS_TOPIC: "diagnostics",
        ros_graph.VISUALIZATION_TOPIC: "visualization",
    }
    if topic in fixed:
        return fixed[topic]
    m = _STREAM_TOPIC.match(topic)
    return m.group(1) if m else None


def _step_of(topic: str):
    """For a topic whose messages carry their step: ``decode(data) -> (step, stage or None)``; else None."""
    if topic == ros_graph.PLANT_STEP_TOPIC:
        return wire.plant_step_head  # the step and stage alone: no array read (O(1) at any N)
    if topic == ros_graph.STEP_ACK_TOPIC:
        return lambda data: (wire.decode_ack(data).step, None)
    m = _STREAM_TOPIC.match(topic)
    if m and m.group(1) == "measurement":
        return lambda data: (wire.decode_measurement(data).step, None)
    if m:
        return lambda data: (wire.decode_command(data).step, None)
    return None


class RecorderConfigError(ValueError):
    """A parameter of the recorder is missing or invalid."""


def topic_pattern(pattern: str) -> re.Pattern:
    """A compiled full-match regex for a topic pattern.

    ``**`` matches any characters (``/`` included), ``*`` any characters but
    ``/``, ``?`` one character but ``/``; everything else matches itself.
    Patterns are absolute topic names (they start with ``/``).
    """
    if not pattern.startswith("/"):
        raise RecorderConfigError(f"topics: {pattern!r} is not an absolute topic name or pattern (start it with /)")
    parts = []
    i = 0
    while i < len(pattern):
        if pattern.startswith("**", i):
            parts.append(".*")
            i += 2
        elif pattern[i] == "*":
            parts.append("[^/]*")
            i += 1
        elif pattern[i] == "?":
            parts.append("[^/]")
            i += 1
        else:
            parts.append(re.escape(pattern[i]))
            i += 1
    return re.compile("".join(parts))


def _is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/") if part)


def _duration_ns(duration) -> int:
    return int(duration.nanoseconds)


def offered_qos_dict(qos, declared=None) -> dict:
    """An rclpy QoSProfile (a publisher's offer) in rosbag2's metadata form.

    DDS discovery does not carry a writer's history: the graph reports it UNKNOWN with depth 0. With
    ``declared`` (the profile the run's writers of the topic use) its history and depth are written instead.
    """
    history, depth = int(qos.history), int(qos.depth)
    if declared is not None and qos.history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
        history, depth = int(declared.history), int(declared.depth)
    return qos_profile_dict(
        history=history,
        depth=depth,
        reliability=int(qos.reliability),
        durability=int(qos.durability),
        deadline_ns=_duration_ns(qos.deadline),
        lifespan_ns=_duration_ns(qos.lifespan),
        liveliness=int(qos.liveliness),
        liveliness_lease_duration_ns=_duration_ns(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def request_qos(offers, declared=None) -> QoSProfile:
    """The subscription QoS: the reliability and durability of ``declared`` (the run's writers' profile of
    the topic), else compatible with every offer (rosbag2's adapt_request_to_offers); KEEP_LAST 1000."""
    if declared is not None:
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=SUBSCRIPTION_DEPTH,
            reliability=declared.reliability,
            durability=declared.durability,
        )
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=SUBSCRIPTION_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _topic_list(value) -> list:
    """``topics`` as a list: a list of strings, or one string of names separated by commas."""
    if isinstance(value, str):
        return [t for t in value.split(",") if t.strip()]
    return list(value)


def _topics_problem(value) -> str | None:
    items = value.split(",") if isinstance(value, str) else value
    if not isinstance(items, (list, tuple)) or not all(isinstance(t, str) for t in items):
        return f"topics: must be a list of strings, not {value!r}"
    return None


def _bool_problem(name: str):
    return lambda v: None if isinstance(v, bool) else f"{name}: must be true or false, not {v!r}"


def _integer_problem(name: str, minimum: int, unit: str, also=None):
    def problem(v):
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            return f"{name}: must be an integer >= {minimum} ({unit}), not {v!r}"
        return also(v) if also else None

    return problem


def _seconds_problem(name: str, strictly_positive: bool = False):
    def problem(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return f"{name}: must be a number (s), not {v!r}"
        if v < 0 or v != v or v == float("inf"):
            return f"{name}: must be a finite number >= 0.0, not {v!r}"
        if strictly_positive and v <= 0:
            return f"{name}: must be > 0 s, not {v!r}"
        return None

    return problem


def _split_size_problem(v: int) -> str | None:
    if 0 < v < MIN_SPLIT_SIZE:
        return f"split_size: must be 0 or >= {MIN_SPLIT_SIZE} bytes, not {v}"
    return None


#: The recorder's parameters. Each takes any type (``dynamic``: ``-p split_duration:=5`` is a number too,
#: ``-p topics:=/a,/b`` a list) and is checked by its own rule.
PARAMETERS = (
    ParameterSpec(
        "output",
        "",
        "bag directory to create (required); an existing non-empty directory is refused",
        dynamic=True,
        check=lambda v: (
            None
            if isinstance(v, str) and v.strip()
            else "output: required, the bag directory (--ros-args -p output:=DIR)"
        ),
    ),
    ParameterSpec(
        "topics",
        list(DEFAULT_TOPICS),
        "topic names or patterns to record (** any characters, * any but /, ? one but /)",
        dynamic=True,
        check=_topics_problem,
    ),
    ParameterSpec(
        "all",
        False,
        "record every topic (hidden topics excepted); ignores topics",
        dynamic=True,
        check=_bool_problem("all"),
    ),
    ParameterSpec(
        "record_streams",
        False,
        "also record the loop's streams: /lss/substructure_<i>/measurement and /control, the hosts' "
        "command batches and the step acks (/lss/plant/step holds every measurement of a step, the U "
        "applied and its law)",
        dynamic=True,
        check=_bool_problem("record_streams"),
    ),
    ParameterSpec(
        "split_size",
        0,
        "start a new .mcap file at this size in bytes (0: no split)",
        dynamic=True,
        check=_integer_problem("split_size", 0, "bytes", _split_size_problem),
    ),
    ParameterSpec(
        "split_duration",
        0.0,
        "start a new .mcap file after this many seconds of messages (0: no split)",
        dynamic=True,
        check=_seconds_problem("split_duration"),
    ),
    ParameterSpec("compression", "zstd", "MCAP chunk compression: zstd or none", choices=COMPRESSIONS, dynamic=True),
    ParameterSpec(
        "discovery_period",
        0.2,
        "seconds between two looks at the graph for new topics",
        dynamic=True,
        check=_seconds_problem("discovery_period", strictly_positive=True),
    ),
    ParameterSpec(
        "chunk_size",
        DEFAULT_CHUNK_SIZE,
        "uncompressed bytes per MCAP chunk; a full chunk goes to disk at once (bounds loss on a crash)",
        dynamic=True,
        check=_integer_problem("chunk_size", 1, "bytes"),
    ),
)


def _note_step(ledger: StepLedger, topic: str, step_of, data) -> None:
    try:
        step, stage = step_of(data)
    except (wire.DecodeError, ValueError, IndexError):
        return  # not the run's message (a foreign writer's): nothing to count
    if stage is not None:
        ledger.observe_plant_step(step, stage)
    ledger.observe(topic, step)


def _recorded_qos_yaml(profiles: dict) -> str:
    return recorded_qos_yaml(
        {
            topic: {
                "reliability": q.reliability.name.lower(),
                "durability": q.durability.name.lower(),
                "history": q.history.name.lower(),
                "depth": int(q.depth),
            }
            for topic, q in profiles.items()
        }
    )


class RecorderNode(Node):
    """Records matching topics to a rosbag2 MCAP bag; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, namespace=NODE_NAMESPACE, **kwargs)
        self._writer = None
        try:
            p = declare_parameters(self, PARAMETERS)
        except ValueError as err:
            raise RecorderConfigError(str(err)) from None
        output, record_all, record_streams = p["output"], p["all"], p["record_streams"]
        topics = _topic_list(p["topics"])
        if not record_all and not topics:
            raise RecorderConfigError("topics: empty; give topic names or patterns, or all:=true")
        self._patterns = [topic_pattern(t.strip()) for t in topics]
        self._exact = {t.strip() for t in topics if not any(c in t for c in "*?")}
        self._record_all = record_all
        self._record_streams = record_streams
        split_size, split_duration = p["split_size"], float(p["split_duration"])
        period, compression, chunk_size = float(p["discovery_period"]), p["compression"], p["chunk_size"]

        directory = Path(output).expanduser()
        try:
            self._writer = Rosbag2McapWriter(
                directory,
                split_size=split_size or None,
                split_duration=split_duration or None,
                compression=compression,
                chunk_size=chunk_size,
            )
        except (FileExistsError, NotADirectoryError, PermissionError) as err:
            raise RecorderConfigError(f"output: {err}") from None

        self._recorded: dict[str, object] = {}
        #: Per topic: what records one of its samples (:meth:`_recorder_of`).
        self._records: dict[str, object] = {}
        self._recorded_qos: dict[str, QoSProfile] = {}
        self._types: dict[str, str] = {}
        self._ignored: set[str] = set()
        self._warned: set[str] = set()
        self._declared = ros_graph.qos_profiles()
        self._ledger = StepLedger()
        self._gaps = []
        # A recorder of a run (its key and id in the environment) keeps forged plant steps out of the bag: it
        # checks each on its bytes (a few µs) instead of writing it. Writing every forged step of a flood of
        # 6,000 a second left it behind, and its history then lost real steps (29 of 255 in a 20 s flood).
        signer = message_auth.node_signer()
        self._step_check = plant_step_check(signer) if signer.run_id is not None else None
        self._refusals = RejectionLog(self.get_logger(), f"plant step on {ros_graph.PLANT_STEP_TOPIC} (not recorded)")
        try:
            self.get_logger().info(
                f"recording to {self._writer.directory} "
                + ("(all topics)" if record_all else "(topics: " + ", ".join(topics) + ")")
                + ("" if record_all or record_streams else "; not the loop's streams")
            )
            self._timer = self.create_timer(period, self._discover)
            self._discover()
        except BaseException:
            self._writer.close()
            raise

    # -- discovery -------------------------------------------------------

    @property
    def writer(self) -> Rosbag2McapWriter | None:
        return self._writer

    def selected(self, topic: str) -> bool:
        """Whether a topic name is to be recorded."""
        if topic in self._exact:
            return True
        if _is_hidden(topic):
            return False
        if self._record_all:
            return True
        if not self._record_streams and ros_graph.is_stream_topic(topic):
            return False
        return any(p.fullmatch(topic) for p in self._patterns)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def _discover(self) -> None:
        if self._writer is None or self._writer.closed:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._recorded:
                self._match_new_offers(name)
                continue
            if name in self._ignored or not self.selected(name):
                continue
            if len(types) != 1:
                self._warn_once(name, f"not recording {name}: it has several types ({', '.join(types)})")
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # the subscription QoS follows the offers: wait for a publisher
            self._subscribe(name, types[0], publishers)

    def _declared_profile(self, name: str):
        key = run_profile(name)
        return self._declared.get(key) if key else None

    def _subscribe(self, name: str, type_name: str, publishers, qos: QoSProfile | None = None) -> None:
        # Only a message type the ament index lists is imported: the type name comes from a peer.
        try:
            message_class = message_definitions.import_message_class(type_name)
        except (ImportError, ValueError) as err:
            self._ignored.add(name)
            self._warn_once(name, f"not recording {name}: {type_name} cannot be used ({err})")
            return
        offers = [p.qos_profile for p in publishers]
        declared = self._declared_profile(name)
        if name not in self._types:
            try:
                type_hash = message_definitions.type_description_hash(type_name)
            except message_definitions.MessageDefinitionNotFound:
                type_hash = str(publishers[0].topic_type_hash)
                if not type_hash.startswith("RIHS"):
                    type_hash = ""
            offered = [offered_qos_dict(q, declared) for q in offers]
            self._writer.add_topic(name, type_name, qos_profiles_yaml(offered), type_hash)
            self._types[name] = type_name
        qos = qos or request_qos(offers, declared)
        if name == ros_graph.PLANT_STEP_TOPIC and qos.depth < ros_graph.PLANT_STEP_READER_DEPTH:
            # As every reader of the plant step: a flood of forged steps does not push the real one out
            # while the recorder is less than 5000 behind (it lost one at a stage change at depth 1000).
            qos.depth = ros_graph.PLANT_STEP_READER_DEPTH
        self._recorded[name] = self.create_subscription(message_class, name, self._recorder_of(name), qos, raw=True)
        self._recorded_qos[name] = qos
        self.get_logger().info(
            f"recording {name} [{type_name}] ({qos.reliability.name.lower()}, {qos.durability.name.lower()})"
        )

    def _match_new_offers(self, name: str) -> None:
        """A topic not the run's whose new publisher the reader cannot match: subscribe again to match all."""
        if self._declared_profile(name) is not None:
            return  # the run's topic: read as the run's writers offer, whatever another writer does
        qos = self._recorded_qos[name]
        publishers = self.get_publishers_info_by_topic(name)
        offers = [p.qos_profile for p in publishers]
        unmatched = [
            q
            for q in offers
            if (qos.durability == DurabilityPolicy.TRANSIENT_LOCAL and q.durability != DurabilityPolicy.TRANSIENT_LOCAL)
            or (qos.reliability == ReliabilityPolicy.RELIABLE and q.reliability != ReliabilityPolicy.RELIABLE)
        ]
        if not unmatched:
            return
        wanted = request_qos(offers)
        self.get_logger().warning(
            f"{name}: a writer offers what the reader cannot match: reading it again "
            f"({wanted.reliability.name.lower()}, {wanted.durability.name.lower()})"
        )
        old = self._recorded.pop(name)
        self._drain(name, old)
        self.destroy_subscription(old)
        self._subscribe(name, self._types[name], publishers, wanted)

    def _recorder_of(self, name: str):
        """``record(data) -> bool`` for a sample of topic ``name`` as it came (raw CDR): written with the time it
        is taken at and noted in the step ledger; False for a forged plant step (refused, counted, not
        written). A recorder of a run checks the plant's steps: written, a flood of forged ones put the
        recorder behind and it lost real steps. One per topic, its subscriptions' and :meth:`_drain`'s."""
        if name in self._records:
            return self._records[name]
        write, now, ledger = self._writer.write, time.time_ns, self._ledger
        check = self._step_check if name == ros_graph.PLANT_STEP_TOPIC else None
        step_of = _step_of(name)
        if check is not None:
            refused = self._refusals.refused
            newest = [-1]  # the newest step written: the plant sends a waiting step again under a flood

            def record(data) -> bool:
                stamp = now()
                step = check(data)
                if step is None:
                    refused()
                    return False
                if step.step <= newest[0]:
                    return False  # a repeat (lss_core.lockstep.step_repeats): written once
                newest[0] = step.step
                write(name, data, stamp, stamp)
                ledger.observe_plant_step(step.step, step.stage)
                ledger.observe(name, step.step)
                return True

        elif step_of is None:

            def record(data) -> bool:
                stamp = now()
                write(name, data, stamp, stamp)
                return True

        else:

            def record(data) -> bool:
                stamp = now()
                write(name, data, stamp, stamp)
                _note_step(ledger, name, step_of, data)
                return True

        self._records[name] = record
        return record

    # -- shutdown ----------------------------------------------------------

    def _drain(self, name: str, subscription) -> int:
        """Write what DDS delivered to ``subscription`` but no callback took yet; returns how many.

        A reliable writer counts a sample as acknowledged once the reader's
        DDS history holds it, before the executor calls back, so a signal
        right after a burst would otherwise lose the last ones. rcl can still
        take from a subscription after a signal has shut the context down.
        """
        count = 0
        record = self._recorder_of(name)
        while True:
            try:
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
            except Exception:  # the subscription is no longer valid: nothing more to take
                return count
            if taken is None:
                return count
            count += record(taken[0])

    def close(self) -> Path | None:
        """Finalize the bag (idempotent): last chunk, summaries, metadata.yaml."""
        writer = self._writer
        if writer is None or writer.closed:
            return None
        drained = sum(self._drain(name, subscription) for name, subscription in self._recorded.items())
        for subscription in list(self._recorded.values()):
            with contextlib.suppress(Exception):
                self.destroy_subscription(subscription)
        self._gaps = self._ledger.report()
        writer.custom_data[RECORDED_QOS_KEY] = _recorded_qos_yaml(self._recorded_qos)
        if self._gaps:
            writer.custom_data[MISSING_KEY] = report_yaml(self._gaps)
        path = writer.close()
        counts = writer.topics
        text = (
            f"bag {writer.directory}: {sum(counts.values())} messages on {len(counts)} topics "
            f"in {len(writer.files)} file(s)"
            + (f" ({drained} taken after the stop)" if drained else "")
            + (f"; {self._refusals.count} forged plant steps not recorded" if self._refusals.count else "")
        )
        lines = [text] + [
            f"MISSING {gap.describe()}" for gap in self._gaps
        ]  # stderr too: the context (and /rosout) may be gone
        for line in lines:
            if self.context.ok() and not line.startswith("MISSING"):
                self.get_logger().info(line)
            else:  # after a signal the context is gone and /rosout with it
                print(f"[recorder] {line}", file=sys.stderr, flush=True)
        return path

    def missing_messages(self) -> int:
        """Messages of the run's streams the recorder knows it missed (after :meth:`close`)."""
        return sum(g.missing for g in self._gaps)


def main(args=None) -> None:
    """Console-script entry: init, spin an EventsExecutor, finalize the bag on exit."""
    from rclpy.experimental import EventsExecutor

    # rclpy's SIGINT handler shuts the context down (which ends the loop below), then calls the handler
    # that was there before it: Python's default one raised KeyboardInterrupt wherever the main thread
    # was, once in the middle of a callback's MCAP record, and the stop then wrote the last messages
    # after the half-written one (a bag unreadable from there, seen in CI). This handler does nothing:
    # the stop comes between two writes. (It also notes the signal, for one that came before rclpy's
    # handler was there.)
    stopping = []
    signal.signal(signal.SIGINT, lambda signum, frame: stopping.append(signum))
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        try:
            node = RecorderNode()
        except RecorderConfigError:
            raise
        except Exception:
            if rclpy.ok():
                raise
            return  # SIGINT/SIGTERM while the node was being made: nothing recorded
        executor = EventsExecutor()
        executor.add_node(node)
        # Not executor.spin(): in rclpy 7.1.6 the EventsExecutor's spin() (and any
        # spin without a timeout) busy-loops and never sees SIGINT/SIGTERM. With a
        # timeout it sleeps, and the shutdown from rclpy's signal handler wakes it.
        never = Future()
        while rclpy.ok() and not stopping:
            try:
                executor.spin_until_future_complete(never, timeout_sec=SPIN_TIMEOUT)
            except Exception:
                # A signal shut the context down between the check and the spin (rclpy raises an
                # RCLError, "the given context is not valid", seen in CI): finalize as after any signal.
                if rclpy.ok():
                    raise
    except RecorderConfigError as err:
        print(f"recorder: {err}", file=sys.stderr)
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            if node.missing_messages() and not status:
                status = 1  # the bag is finalized, but it misses messages the recorder knows of
            node.destroy_node()
        rclpy.try_shutdown()
    if status:
        sys.exit(status)


if __name__ == "__main__":
    main()
