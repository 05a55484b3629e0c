"""The messages a recorder missed that it can know of, from the step numbers the run's messages carry.

A run's streams carry the step they belong to: the plant's step (one a step), each substructure's
measurement (one a step once it is attached) and command (one a control step), the manager's acks.
:class:`StepLedger` is told every step number recorded (:meth:`StepLedger.observe`) and, from the
plant's steps, when each substructure was attached (:meth:`StepLedger.observe_plant_step`); it then
says per topic which steps of the range it should hold are missing (:meth:`StepLedger.report`):

* inside the range recorded, a step not recorded (the topic's stride, ``control_every``, is the
  smallest step difference seen between two messages);
* before the first message recorded: the steps since the later of the first plant step recorded and
  the substructure's attachment (a stream whose first messages went by before the recorder took them).

A step recorded twice (a late joiner's replay, a respawned writer) counts once. A missing command can
also be one that was never sent (a controller that was lost): the report says which topics those are.
ROS-free: the recorder decodes the step numbers and calls the ledger.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

#: Topics whose substructure is in the name (``/lss/substructure_<i>/measurement`` or ``/control``).
_SUBSTRUCTURE_TOPIC = re.compile(r"/substructure_(\d+)/(measurement|control)$")
#: The ``custom_data`` key of metadata.yaml under which a recorder stores its report (YAML text).
MISSING_KEY = "lss.missing_messages"
#: The ``custom_data`` key of the QoS each topic was read with (YAML: topic -> reliability, durability,
#: history, depth), beside the offered profiles rosbag2 keeps.
RECORDED_QOS_KEY = "lss.recorded_qos"


@dataclass
class _Track:
    first: int
    last: int
    received: int = 1  # distinct steps recorded (a step at or below ``last`` is not counted again)
    stride: int = 0  # smallest positive step difference seen (0: one message only)
    gaps: list = field(default_factory=list)  # (from, to) step ranges skipped inside, the first ones


@dataclass(frozen=True)
class TopicGap:
    """What one topic misses: ``missing`` messages (``before_first`` of them before its first one),
    in the step range ``[expected_first, last]`` with the topic's ``stride``; ``ranges``: the first
    missing step ranges inside (inclusive); ``maybe_unsent``: commands a lost controller may not have sent."""

    topic: str
    expected_first: int
    first: int
    last: int
    stride: int
    received: int
    missing: int
    before_first: int
    ranges: tuple
    maybe_unsent: bool

    def describe(self) -> str:
        where = []
        if self.before_first:
            where.append(f"{self.before_first} before its first (step {self.first}, from step {self.expected_first})")
        inside = self.missing - self.before_first
        if inside:
            spans = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in self.ranges)
            where.append(f"{inside} inside (steps {spans}{', ...' if len(self.ranges) >= _RANGES_KEPT else ''})")
        text = f"{self.topic}: {self.missing} of {self.missing + self.received} messages missing ({'; '.join(where)})"
        return text + (" (not sent by a lost controller, or lost here)" if self.maybe_unsent else "")


_RANGES_KEPT = 5
#: Skipped ranges kept per topic before the stride is known for sure (a stride > 1 skips every time).
_CANDIDATES_KEPT = 64


class StepLedger:
    """Step numbers recorded per topic; see the module docstring."""

    def __init__(self) -> None:
        self._tracks: dict[str, _Track] = {}
        self.first_plant_step: int | None = None
        #: 1-based substructure -> the first plant step recorded in which it was attached.
        self.attached_at: dict[int, int] = {}

    def observe_plant_step(self, step: int, stage: int) -> None:
        """A plant step ``step`` with ``stage`` substructures attached was recorded."""
        if self.first_plant_step is None or step < self.first_plant_step:
            self.first_plant_step = step
        for i in range(1, int(stage) + 1):
            if i not in self.attached_at or step < self.attached_at[i]:
                self.attached_at[i] = step

    def observe(self, topic: str, step: int) -> None:
        """A message of ``topic`` for step ``step`` was recorded."""
        step = int(step)
        track = self._tracks.get(topic)
        if track is None:
            self._tracks[topic] = _Track(step, step)
            return
        if step <= track.last:
            if step < track.first:  # older than the first (a replay): the range starts there
                track.first = step
                track.received += 1
            return
        delta = step - track.last
        track.stride = delta if track.stride == 0 else min(track.stride, delta)
        if delta > 1 and len(track.gaps) < _CANDIDATES_KEPT:
            track.gaps.append((track.last + 1, step - 1))
        track.last = step
        track.received += 1

    def _expected_first(self, topic: str, track: _Track) -> int:
        m = _SUBSTRUCTURE_TOPIC.search(topic)
        start = self.first_plant_step
        if m and int(m.group(1)) in self.attached_at:
            start = max(start, self.attached_at[int(m.group(1))]) if start is not None else None
        elif m:
            return track.first  # its substructure never appeared in a plant step recorded
        return track.first if start is None else min(start, track.first)

    def report(self) -> list[TopicGap]:
        """Every topic that misses messages, sorted by name."""
        out = []
        for topic, t in sorted(self._tracks.items()):
            stride = max(t.stride, 1)
            expected_first = self._expected_first(topic, t)
            before = (t.first - expected_first) // stride
            expected = (t.last - expected_first) // stride + 1
            missing = max(0, expected - t.received)
            if not missing:
                continue
            ranges = tuple((a, b) for a, b in t.gaps if (b - a + 1) >= stride)[:_RANGES_KEPT]
            out.append(
                TopicGap(
                    topic,
                    expected_first,
                    t.first,
                    t.last,
                    stride,
                    t.received,
                    missing,
                    min(before, missing),
                    ranges,
                    topic.endswith("/control"),
                )
            )
        return out


def report_yaml(gaps: list[TopicGap]) -> str:
    """The report as the YAML text stored under :data:`MISSING_KEY`."""
    import yaml

    return yaml.safe_dump(
        [
            {
                "topic": g.topic,
                "missing": g.missing,
                "received": g.received,
                "before_first": g.before_first,
                "expected_first": g.expected_first,
                "first": g.first,
                "last": g.last,
                "stride": g.stride,
                "ranges": [list(r) for r in g.ranges],
                "maybe_unsent": g.maybe_unsent,
                "text": g.describe(),
            }
            for g in gaps
        ],
        sort_keys=False,
    )


def recorded_qos_yaml(profiles: dict) -> str:
    """The text stored under :data:`RECORDED_QOS_KEY`: ``profiles`` is topic -> {reliability, durability,
    history, depth} (policy names in lower case, depth in messages)."""
    import yaml

    return yaml.safe_dump({topic: dict(q) for topic, q in sorted(profiles.items())}, sort_keys=False)


def parse_report(text: str | None) -> list[dict]:
    """The rows :func:`report_yaml` wrote (``[]`` for none or an unreadable text)."""
    import yaml

    if not text:
        return []
    try:
        rows = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return [r for r in rows if isinstance(r, dict)] if isinstance(rows, list) else []
