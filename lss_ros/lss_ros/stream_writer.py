"""The writer of a volatile stream: a per-substructure measurement or control topic.

Those topics are VOLATILE (lss_ros.ros_graph): a reader that joins late gets
what is published from then on, with no replay of old steps. Two things follow,
and this class does both:

- A reader the run waits for (the recorder, the plant for a controller's
  commands, a test's collector) must have matched the writer before its first
  message, or it never gets that message. So the first messages wait in a queue
  until every node named in ``wait_for`` reads the topic and this writer has
  matched them (:func:`lss_ros.ros_graph.readers_matched`), or ``timeout``
  wall seconds have passed (then they go out with a warning). A named node
  that reads the topic only with a QoS this writer can never match is not
  waited for (a warning names it): waiting would only hold the run's
  commands back for the whole timeout (issue 21 item 3). The owner calls
  :meth:`poll` from a timer while :attr:`is_open` is False, since the run may
  wait on a queued message and send nothing else meanwhile.
- A message nobody reads reaches nobody: it is not sent (:attr:`read`
  tells the owner, which then need not even build it).

The order of the messages on the topic is kept: the queue goes out first.
"""

from __future__ import annotations

import time

from lss_ros import ros_graph


class StreamWriter:
    """``publisher`` (an rclpy publisher of ``topic``, volatile), gated on the readers of ``wait_for``."""

    def __init__(self, node, publisher, topic: str, wait_for, timeout: float, clock=time.monotonic) -> None:
        self.node = node
        self.publisher = publisher
        self.topic = topic
        self.wait_for = list(wait_for)
        self.timeout = float(timeout)
        self.clock = clock
        #: Serialized messages published before the readers matched, oldest first.
        self.pending: list[bytes] = []
        self.is_open = not self.wait_for
        self._since: float | None = None
        self._said_unmatchable: set[str] = set()

    @property
    def read(self) -> bool:
        """Whether a message published now reaches someone (or waits for the readers in the queue)."""
        return not self.is_open or self.publisher.get_subscription_count() > 0

    def publish(self, data: bytes) -> None:
        """Send ``data`` (serialized), or queue it while the readers of ``wait_for`` have not matched."""
        if not self.is_open:
            self.pending.append(data)
            self.poll()
        elif self.publisher.get_subscription_count():
            self.publisher.publish(data)

    def poll(self) -> bool:
        """Open the gate once the readers have matched (or after ``timeout``), sending the queue; True if open."""
        if self.is_open:
            return True
        now = self.clock()
        if self._since is None:
            self._since = now
        matched = ros_graph.readers_matched(self.node, self.publisher, self.topic, self.wait_for)
        never = set(ros_graph.unmatchable_readers(self.node, self.publisher, self.topic, self.wait_for))
        if never - self._said_unmatchable:
            self._said_unmatchable |= never
            self.node.get_logger().warning(
                f"{self.topic}: {', '.join(sorted(never))} read it only with a QoS this writer can never match "
                f"(e.g. transient-local, chosen after a peer's transient-local writer): not waited for, "
                f"they miss its messages"
            )
        waited = now - self._since
        if not matched and waited < self.timeout:
            return False
        if not matched:
            self.node.get_logger().warning(
                f"{self.topic}: {', '.join(self.wait_for)} do not all read it after {waited:.1f} s: "
                f"they miss its first messages"
            )
        self.is_open = True
        for data in self.pending:
            self.publisher.publish(data)
        self.pending.clear()
        return True
