"""In-process delivery of the lockstep messages between nodes of one process (the composed deployment).

rclcpp delivers a message between publisher and subscription of one process
without the middleware ("intra-process communication"); rclpy has no such
path, and each delivery through Fast DDS and the executor costs this
process's one thread, two per substructure and step. The composed
deployment (plant, manager and every controller in one process) therefore
hands the plant's measurements to the controller container and the
controllers' commands to the plant directly, through a :class:`LocalDelivery`
the composition owns. What goes through it is the message's fields (a
:mod:`lss_ros.wire` tuple), neither serialized nor signed: a reader in the
process that made it needs neither (encoding, signing and decoding them
would be a tenth of the composed process's step). Every message that has a reader outside the process is
still published on its topic (the recorder, ``ros2 topic echo``), serialized
and signed as in every deployment; the readers in this process do not
subscribe to those topics at all (so they do not get each message twice).

Deliveries are queued and run in order by :meth:`LocalDelivery.drain`, never
inside the publishing call: a command that completes a step would otherwise
advance the plant from inside its own publishing loop, one stack frame
deeper every step.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable


class LocalDelivery:
    """Readers in this process of the measurement and control topics, and a queue of messages for them.

    ``measurement_reader(j, m)`` and ``command_reader(i, c)`` get the
    message's fields as the publisher made them (``wire.Measurement``,
    ``wire.Command``; the MAC is not set).
    """

    def __init__(self) -> None:
        self.measurement_reader: Callable[[int, object], None] | None = None
        #: Takes a whole plant step (a ``wire.PlantStep``, MAC not set) instead of one measurement per
        #: substructure: the container computes its controllers' commands from it in one vectorized call.
        self.step_reader: Callable[[object], None] | None = None
        self.command_reader: Callable[[int, object], None] | None = None
        #: Takes the commands one law computed for one step as columns ``(substructures, steps, u, laws)``
        #: (sequences of equal length), as ``command_reader`` would take each in order.
        self.batch_reader: Callable[[tuple], None] | None = None
        #: Called with i when controller i leaves this process (unloaded): its topic is then read over DDS.
        self.controller_unloaded: Callable[[int], None] | None = None
        self._queue: deque = deque()
        self._draining = False
        self.delivered = 0

    def measurement(self, j: int, data) -> None:
        """Queue topic j's measurement for the readers here; the publisher drains after its last one."""
        if self.measurement_reader is not None:
            self._queue.append((self.measurement_reader, j, data))

    def plant_step(self, data) -> None:
        """Queue the plant's step (``wire.PlantStep``) for ``step_reader``; the publisher drains after it."""
        if self.step_reader is not None:
            self._queue.append((_call_step, self.step_reader, data))

    def command(self, i: int, data) -> None:
        """Deliver controller i's command to the plant (queued behind what is being delivered)."""
        if self.command_reader is not None:
            self._queue.append((self.command_reader, i, data))
            self.drain()

    def command_batch(self, substructures, steps, u, laws) -> None:
        """Deliver the commands of several controllers to the plant at once (``substructures`` 1-based, ``steps``,
        ``u`` (N), ``laws``: sequences of equal length, in the order :meth:`command` would have taken them):
        one delivery, no command tuple per controller. Without a ``batch_reader``, one :meth:`command` each."""
        if self.batch_reader is None:
            from lss_core.auth import NO_MAC
            from lss_ros import wire

            for i, step, ui, law in zip(substructures, steps, u, laws):
                self.command(i, wire.Command(0, i, step, ui, law, NO_MAC))
            return
        self._queue.append((_call_batch, self.batch_reader, (substructures, steps, u, laws)))
        self.drain()

    def drain(self) -> None:
        """Run the queued deliveries (and those they queue) in order; a no-op when already draining.

        Consecutive queued commands (a plant step's, which the controllers here computed while it was
        delivered) go to ``batch_reader`` together, as columns, when there is one: the plant then takes
        them in one offer, not one by one (at N = 300 the commands one at a time were a fifth of the
        composed process). Each must name the substructure it was queued for (anything else is delivered
        alone, to ``command_reader``, which says why it is refused)."""
        if self._draining:
            return
        self._draining = True
        try:
            queue = self._queue
            while queue:
                reader, index, data = queue.popleft()
                if (
                    reader is self.command_reader
                    and self.batch_reader is not None
                    and queue
                    and queue[0][0] is reader
                    and data.substructure == index
                ):
                    subs, steps, u, laws = [index], [data.step], [data.u], [data.law]
                    while queue and queue[0][0] is reader and queue[0][2].substructure == queue[0][1]:
                        _, i, c = queue.popleft()
                        subs.append(i)
                        steps.append(c.step)
                        u.append(c.u)
                        laws.append(c.law)
                    self.delivered += len(subs)
                    self.batch_reader((subs, steps, u, laws))
                    continue
                self.delivered += 1
                reader(index, data)
        finally:
            self._draining = False


def _call_batch(reader, columns) -> None:
    """Queued commands as columns: ``reader(columns)``."""
    reader(columns)


def _call_step(reader, data) -> None:
    """A queued plant step: ``reader(data)`` (the queue's entries are (function, first argument, data))."""
    reader(data)
