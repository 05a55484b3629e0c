"""The readers a run waits for (the recorder, ``wait_for_readers``, ``watchers``) and the step acks held for them.

A reader that matches a volatile topic late gets none of its earlier
messages, and the bag must hold every step. So the assembly manager starts
the run only when these readers read the assembly state and every topic of
step 0, and acknowledges the first step of a stage (the plant steps on) only
when they read the new substructures' measurement and control topics, their
writers are on the graph, and :data:`READER_SETTLE` wall s have passed; a
control topic that does not appear within ``startup_timeout`` (a controller
that did not start) is given up on, with a warning.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterable

from lss_core.lockstep.host_ranges import format_ranges
from lss_core.lockstep.run_state import Ack
from lss_ros import ros_graph

#: Wall s a new topic's writer and the run's readers must have been on the graph before the first step
#: of a stage is acknowledged: the time a reader needs to match a writer it has just discovered.
READER_SETTLE = 0.1
#: Wall s between two looks at the graph for the new topics' writers and readers while some are not seen.
LOOK_PERIOD = 0.05
#: The launch files' ``watchers`` when nobody watches the run (lss launch refuses an empty parameter value).
NO_WATCHER = "none"

_PER_SUBSTRUCTURE = re.compile(r"(.*_)(\d+)(/[^/]+)")


def topics_text(topics: Iterable[str]) -> str:
    """``topics`` for a log line, the per-substructure ones of each kind as one entry with index ranges:
    ``/lss/substructure_{1-1000}/measurement`` (one index: the topic itself; a line naming 2000 topics one by
    one was 60 kB at N = 1000)."""
    others: list[str] = []
    kinds: dict[tuple[str, str], list[int]] = {}
    for t in topics:
        m = _PER_SUBSTRUCTURE.fullmatch(t)
        if m is None:
            others.append(t)
        else:
            kinds.setdefault((m[1], m[3]), []).append(int(m[2]))
    grouped = [f"{h}{ix[0]}{t}" if len(ix) == 1 else f"{h}{{{format_ranges(ix)}}}{t}" for (h, t), ix in kinds.items()]
    return ", ".join(others + grouped)


class RunReaders:
    """What the manager ``node`` (its parameters, plan and graph) knows of the readers; ``send_ack``
    publishes an ack once they read what it waits for; ``deployment``: the run's deployment."""

    def __init__(self, node, deployment, send_ack: Callable[[Ack], None]) -> None:
        self.node = node
        self.p = node.p
        self.plan = node.plan
        self.deployment = deployment
        self.send_ack = send_ack
        self.held_acks: list[Ack] = []  # acks waiting for the readers to read a stage's new topics
        self.stage_seen = 0  # substructures in the newest plant step
        self.readers_have = 0  # substructures whose topics the run's readers were seen reading
        self.held_since = time.monotonic()
        self._topics_seen: dict[str, tuple[float, set[str]]] = {}  # node -> (when, the topics it read then)
        self.readers_seen_at: float | None = None  # since when the new topics' writers and readers are seen
        #: The new topics not yet seen with a writer and their readers, and the (readers_have, stage_seen)
        #: they are of: each tick looks at the first of them only, until it is seen (O(1) graph queries per
        #: tick and O(N) in all; looking at all 2N topics of N controllers every 10 ms tick was O(N) per tick).
        self._unseen: list[str] = []
        self._unseen_of: tuple[int, int] | None = None
        self._looked_at = -float("inf")

    # -- acks ------------------------------------------------------------------------------------
    def stage_grew(self, stage: int) -> None:
        """The newest plant step has ``stage`` substructures."""
        if stage > self.stage_seen:
            self.stage_seen = stage
            self.held_since = time.monotonic()

    def ack(self, action: Ack) -> None:
        """Acknowledge a step, or hold the ack while the readers miss a new stage's topic."""
        self.held_acks.append(action)
        self.release()

    def release(self) -> None:
        """Send the held acks whose topics the readers read (or that waited ``startup_timeout``)."""
        log = self.node.get_logger()
        while self.held_acks:
            topics = self._new_topics()
            if topics:
                now = time.monotonic()
                seen = self._all_seen(topics)
                if seen and self.readers_seen_at is None:
                    self.readers_seen_at = now
                settled = seen and now - self.readers_seen_at >= READER_SETTLE
                if not seen:
                    self.readers_seen_at = None
                if not settled:
                    if now - self.held_since < self.p["startup_timeout"]:
                        return
                    log.warning(
                        f"the run's readers do not read {topics_text(topics)}: their first messages may be missing"
                    )
            if topics:
                log.info(
                    f"step {self.held_acks[0].step}: the run's readers read {topics_text(topics)} "
                    f"(acknowledged after {time.monotonic() - self.held_since:.3f} s)"
                )
            self.readers_have = self.stage_seen
            self.readers_seen_at = None
            self.send_ack(self.held_acks.pop(0))
            self.held_since = time.monotonic()

    def _all_seen(self, topics: list[str]) -> bool:
        """Whether each of ``topics`` has been seen with a writer and read by the run's readers (a topic seen
        once counts as seen from then on)."""
        key = (self.readers_have, self.stage_seen)
        if self._unseen_of != key:
            self._unseen_of, self._unseen = key, list(topics)
        unseen = self._unseen
        now = time.monotonic()
        if unseen and now - self._looked_at < LOOK_PERIOD:
            return False  # a graph query costs ~1 ms with thousands of endpoints: not at every 10 ms tick
        self._looked_at = now
        while unseen and self.node.count_publishers(unseen[0]) and self.read(unseen[:1]):
            unseen.pop(0)
        return not unseen

    def _new_topics(self) -> list[str]:
        """Measurement and control topics of the substructures attached since the readers were last checked."""
        if not (self.record_streams() or self.waited_for()):
            return []
        topics = []
        places = self.plan.controller.enabled and self.deployment.placement != "none"
        for i in range(self.readers_have + 1, self.stage_seen + 1):
            topics.append(ros_graph.measurement_topic(i))
            if places:
                topics.append(ros_graph.control_topic(i))
        return topics

    # -- who reads what --------------------------------------------------------------------------
    def control_readers(self, i: int) -> str:
        """The nodes controller i's first command waits for (its control topic is a volatile stream).

        The plant when it reads the topic (no host carries the controller's commands in a
        batch), the recorder when it records the streams, and each node of ``wait_for_readers``
        that already subscribes to the topic (a test's collector does from the start).
        """
        names = []
        if self.deployment.plant_reads_control_topics:
            names.append(ros_graph.node_fqn(ros_graph.PLANT_NODE))
        if self.record_streams():
            names.append(ros_graph.node_fqn(ros_graph.RECORDER_NODE))
        topic = ros_graph.control_topic(i)
        names += [n for n in self.waited_for() if topic in self._subscribed_topics_lately(n)]
        return ",".join(names)

    def _subscribed_topics_lately(self, fqn: str) -> set[str]:
        """:meth:`_subscribed_topics` of ``fqn`` as seen at most :data:`LOOK_PERIOD` s ago (empty: not on the
        graph). The manager asks for each controller it loads: a graph query per controller (a topic's readers
        among thousands of endpoints) was a seventh of the manager's start-up at N = 1000."""
        now = time.monotonic()
        seen = self._topics_seen.get(fqn)
        if seen is None or now - seen[0] >= LOOK_PERIOD:
            seen = self._topics_seen[fqn] = (now, self._subscribed_topics(fqn) or set())
        return seen[1]

    def step0_topics(self, n: int) -> list[str]:
        """The topics of step 0 with n substructures, which the readers must read before the run steps."""
        topics = [ros_graph.CLOCK_TOPIC, ros_graph.PLANT_STEP_TOPIC, ros_graph.STEP_ACK_TOPIC]
        if self.node.count_publishers(ros_graph.VISUALIZATION_TOPIC):
            topics.append(ros_graph.VISUALIZATION_TOPIC)
        if self.plan.controller.enabled and self.deployment.batches_commands:
            topics.append(ros_graph.COMMAND_BATCH_TOPIC)  # the hosts' batches, recorded from the first
        return topics + [ros_graph.measurement_topic(i) for i in range(1, n + 1)]

    def read(self, topics) -> bool:
        """Whether the readers the run waits for subscribe to ``topics``.

        The recorder (``/lss/recorder``, when ``wait_for_recorder``) must read
        all of them (the per-substructure streams only with ``record_streams``);
        each node of ``wait_for_readers`` the assembly state and the
        measurement topics among them, and each watcher (lss run's monitor,
        which reads no assembly state) ``/diagnostics``.
        """
        wanted = {}
        if self.p["wait_for_recorder"]:
            recorded = [t for t in topics if self.record_streams() or not ros_graph.is_stream_topic(t)]
            wanted[ros_graph.node_fqn(ros_graph.RECORDER_NODE)] = recorded
        readers = set(ros_graph.parse_node_names(self.p["wait_for_readers"]))
        for name in self.waited_for():
            reads = self._subscribed_topics(name)
            # Up once it reads what it waits on: the state (a reader of the run), the plant's status (a watcher)
            up = ros_graph.ASSEMBLY_STATE_TOPIC if name in readers else ros_graph.DIAGNOSTICS_TOPIC
            if reads is None or up not in reads:
                return False
            wanted[name] = [t for t in [*topics, ros_graph.DIAGNOSTICS_TOPIC] if t in reads]
        for name, needed in wanted.items():
            for topic in needed:
                readers = self.node.get_subscriptions_info_by_topic(topic)
                if not any(ros_graph.endpoint_node(r) == name for r in readers):
                    return False
        return True

    def waited_for(self) -> list[str]:
        """The nodes of ``wait_for_readers`` and ``watchers`` (the launch file's: lss run's monitor), in order."""
        names = ros_graph.parse_node_names(self.p["wait_for_readers"])
        watchers = [n for n in ros_graph.parse_node_names(self.p["watchers"]) if n != NO_WATCHER]
        return names + [n for n in watchers if n not in names]

    def record_streams(self) -> bool:
        """Whether the recorder the run waits for records the per-substructure streams."""
        return bool(self.p["wait_for_recorder"] and self.p["record_streams"])

    def _subscribed_topics(self, fqn: str) -> set[str] | None:
        """Topics node ``fqn`` subscribes to, as the graph shows them (None while it is not discovered)."""
        ns, _, name = fqn.rpartition("/")
        try:
            return {t for t, _ in self.node.get_subscriber_names_and_types_by_node(name, ns or "/")}
        except Exception:  # rclpy's NodeNameNonExistentError: not (yet) on the graph
            return None
