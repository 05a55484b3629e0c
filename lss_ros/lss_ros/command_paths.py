"""The paths a controller's command takes to the plant, shared by controllers, controller hosts and the plant.

A step's command (a :class:`lss_ros.wire.Command`) goes from controller i to
the plant by one of three paths, set by where the two run (the deployment,
:mod:`lss_core.deployments`):

- its control topic ``/lss/substructure_<i>/control``, signed and serialized:
  a controller in a process of its own, and every command that anyone else
  reads (the recorder, ``ros2 topic echo``);
- its host's batch on ``/lss/controller_commands``: the commands the
  controllers of one controller host computed from one plant step, in one
  signed message (:class:`CommandBatcher`); the plant then does not read
  their control topics;
- in-process (:class:`lss_ros.intra_process.LocalDelivery`): plant and
  controller in one process (the composed deployment), the fields themselves.

Controller side, the *sinks*: a controller sends each command to every sink
it has, in order (:class:`ControlTopicSink`; a host adds its
:class:`CommandBatcher` first, the run's container a :class:`LocalSink` last).
Plant side, the *sources* (:class:`CommandSources`): the control topics no
batch carries, the batches, and the in-process deliveries; each command is
offered to the plant's gate once, whichever path brought it.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from typing import NamedTuple

from lss_msgs.msg import ControlCommand, ControlCommandBatch

from lss_core.auth import NO_MAC
from lss_core.lockstep.plant_gate import Verdict
from lss_ros import message_auth, ros_graph, wire

# ----------------------------------------------------------------------------- sinks (controllers)


class ControlTopicSink:
    """Controller i's control topic (a :class:`lss_ros.stream_writer.StreamWriter`): the command signed, if read."""

    def __init__(self, writer, signer) -> None:
        self.writer = writer
        self.signer = signer

    def send(self, cmd: wire.Command) -> None:
        if self.writer.read:  # nobody reads the control topic (a hosted controller, no bag): nothing to build
            self.writer.publish(message_auth.signed_encoded(self.signer, cmd))


class LocalSink:
    """The plant of this process (:class:`lss_ros.intra_process.LocalDelivery`): the fields, no MAC needed."""

    def __init__(self, local, index: int) -> None:
        self.local = local
        self.index = index

    def send(self, cmd: wire.Command) -> None:
        self.local.command(self.index, cmd)


class CommandBatcher:
    """A controller host's batches: the commands its controllers compute from one plant step, in one message.

    ``publisher``: an rclpy publisher of /lss/controller_commands (raw bytes); ``host``: the host's fully
    qualified node name; ``hosted()``: the substructures it holds now. The host dispatches a plant step
    inside :meth:`one_batch`; a command computed outside one (from an assembly state, a load catching up)
    goes out in a batch of its own.
    """

    def __init__(self, publisher, host: str, hosted: Callable[[], list[int]], signer) -> None:
        self.publisher = publisher
        self.host = host
        self.hosted = hosted
        self.signer = signer
        #: The commands of the plant step being dispatched (None: not dispatching).
        self._collecting: list | None = None

    @contextlib.contextmanager
    def one_batch(self):
        """The commands sent inside go out together, in one batch."""
        self._collecting = []
        try:
            yield
        finally:
            commands, self._collecting = self._collecting, None
        if commands:
            self.publish(commands)

    def send(self, cmd: wire.Command) -> None:
        """A hosted controller's command: into the batch of the step being dispatched, or sent on its own."""
        if self._collecting is not None:
            self._collecting.append(cmd)
        else:
            self.publish([cmd])

    def send_many(self, stamp_ns: int, substructures, step: int, u, law: str) -> None:
        """The commands of several hosted controllers that one law computed for one step, as columns
        (``substructures`` 1-based and ``u`` (N) sequences of equal length): what :meth:`send` of each
        command in order does, without a command tuple per controller (a host of 500 makes one call)."""
        part = Columns(stamp_ns, tuple(substructures), step, tuple(u), law)
        if self._collecting is not None:
            self._collecting.append(part)
        else:
            self.publish([part])

    def publish(self, commands: list) -> None:
        """One signed batch of ``commands`` (:class:`lss_ros.wire.Command` or :class:`Columns`, in order;
        none: it tells the plant which substructures the host holds)."""
        if len(commands) == 1 and type(commands[0]) is Columns:
            c = commands[0]
            n = len(c.substructures)
            columns = (c.substructures, (c.step,) * n, c.u, (c.law,) * n)
        else:
            subs, steps, us, laws = [], [], [], []
            for c in commands:
                if type(c) is Columns:
                    n = len(c.substructures)
                    subs += c.substructures
                    steps += (c.step,) * n
                    us += c.u
                    laws += (c.law,) * n
                else:
                    subs.append(c.substructure)
                    steps.append(c.step)
                    us.append(c.u)
                    laws.append(c.law)
            columns = (tuple(subs), tuple(steps), tuple(us), tuple(laws))
        batch = wire.CommandBatch(
            commands[0].stamp_ns if commands else 0,
            self.host,
            tuple(sorted(self.hosted())),
            *columns,
            NO_MAC,
        )
        self.publisher.publish(message_auth.signed_encoded(self.signer, batch))  # encoded once


class Columns(NamedTuple):
    """Commands of one law for one step, as :meth:`CommandBatcher.send_many` takes them."""

    stamp_ns: int
    substructures: tuple
    step: int
    u: tuple
    law: str


# ----------------------------------------------------------------------------- sources (the plant)


class CommandSources:
    """Where the plant takes each substructure's command from; every command goes to ``offer``.

    ``node``: the plant node (it creates the subscriptions); ``gate``: its
    :class:`lss_core.lockstep.plant_gate.LockstepGate` (which steps it has);
    ``offer(i, substructure, step, u, authentic, now, law)``: offers a command
    to the gate and returns its :class:`Verdict`; ``advance()``: called after
    a command was accepted. ``local``: the composed deployment's in-process
    delivery, from which every command comes (no topic and no batch is read).
    """

    def __init__(self, node, gate, signer, qos: dict, offer, advance, local=None) -> None:
        self.node = node
        self.gate = gate
        self.signer = signer
        self.qos = qos
        self.offer = offer
        self.advance = advance
        self.local = local
        #: Substructure i's control-topic subscription (index i - 1), None while a batch or this process carries it.
        self.subscriptions: list = []
        #: Substructure i's control topic (index i - 1): the channel its commands are signed for.
        self.control_topics: list[str] = []
        #: A writer was seen on the control topic (index i - 1).
        self.controller_seen: list[bool] = []
        #: host node -> the substructures its latest batch says it hosts: their control topics are not read
        #: (the batch carries their commands); a timeout of one of them drops the claim (poll reads it again).
        self.batched: dict[str, set[int]] = {}
        self.batch_subscription = None
        #: Set by the plant: a host's batch offered whole ((substructures, steps, u, laws, now) -> True if one
        #: was accepted; LockstepGate.offer_batch), else each command through ``offer``.
        self.offer_batch = None
        if local is None:
            self.batch_subscription = node.create_subscription(
                ControlCommandBatch, ros_graph.COMMAND_BATCH_TOPIC, self._on_batch, qos["batch_reader"], raw=True
            )
        else:
            local.command_reader = self._on_local_command
            local.batch_reader = self._on_local_batch
            local.controller_unloaded = self._controller_unloaded

    def add_substructure(self, i: int) -> None:
        """Substructure i was attached: read its control topic (unless its commands come in-process)."""
        self.controller_seen.append(False)
        self.control_topics.append(ros_graph.control_topic(i))
        self.subscriptions.append(None if self.local is not None else self._subscription(i))

    def _subscription(self, i: int):
        # Raw CDR, decoded by hand: a flood of foreign messages costs a few microseconds each (lss_ros.wire).
        return self.node.create_subscription(
            ControlCommand,
            ros_graph.control_topic(i),
            lambda data, i=i: self._on_command(i, data),
            self.qos["control_reader"],
            raw=True,
        )

    def _controller_unloaded(self, i: int) -> None:
        """Controller i left this process: from now on its commands come over DDS (another node may answer)."""
        if not self.node.finished and 1 <= i <= len(self.subscriptions) and self.subscriptions[i - 1] is None:
            self.subscriptions[i - 1] = self._subscription(i)

    # -- the three paths ----------------------------------------------------------------------
    def _on_command(self, i: int, data: bytes) -> None:
        """Controller i's serialized command, from its control topic."""
        now = time.monotonic()
        try:
            cmd = wire.decode_command(data)
        except wire.DecodeError:
            self.gate.offer_command(i, 0, 0, 0.0, authentic=False, now=now)  # counted as unauthenticated
            return
        # Signed for this topic: a command of another substructure's topic, moved here, is refused.
        self._take(i, cmd, message_auth.wire_authentic(self.signer, cmd, self.control_topics[i - 1], data), now)

    def _on_local_command(self, i: int, cmd: wire.Command) -> None:
        """Controller i's command from this process (lss_ros.intra_process): its fields, authentic."""
        self._take(i, cmd, True, time.monotonic())

    def _on_local_batch(self, columns) -> None:
        """Commands of controllers of this process as columns ``(substructures, steps, u, laws)``: authentic,
        offered whole (:meth:`LockstepGate.offer_batch`) when the plant takes batches, else one by one."""
        substructures, steps, u, laws = columns
        now = time.monotonic()
        if self.offer_batch is not None:
            if self.offer_batch(substructures, steps, u, laws, now):
                self.advance()
            return
        for i, step, ui, law in zip(substructures, steps, u, laws):
            self._take(i, wire.Command(0, i, step, ui, law, NO_MAC), True, now)

    def _take(self, i: int, cmd: wire.Command, authentic: bool, now: float) -> None:
        if authentic and self.is_batched(i):
            return  # its host's batch carries it (this reader is left until the next poll): not a second copy
        if self.offer(i, cmd.substructure, cmd.step, cmd.u, authentic, now, cmd.law) is Verdict.ACCEPTED:
            self.advance()

    def _on_batch(self, data: bytes) -> None:
        """A controller host's commands (lss_msgs/ControlCommandBatch), each offered as if from its topic.

        What fails to decode or authenticate is counted as ``rejected_unauthenticated_0`` (0: this topic).
        A command of a substructure whose topic was read until now may already be in: not a second copy.
        """
        now = time.monotonic()
        try:
            batch = wire.decode_command_batch(data)
            authentic = message_auth.wire_authentic(self.signer, batch, data=data)  # on the bytes as they came
        except wire.DecodeError:
            authentic = False
        if not authentic:
            self.gate.offer_command(0, 0, 0, 0.0, authentic=False, now=now)
            return
        # Set operations throughout (C, no Python per substructure: a batch holds up to N commands).
        hosted = set(batch.hosted)
        was_batched = hosted & set().union(*self.batched.values())
        self.batched[batch.host] = hosted
        gate, subscriptions = self.gate, self.subscriptions
        # Commands whose topic is still read and that came in from it already are not offered a second time.
        skip = set()
        if not was_batched.issuperset(batch.substructure):
            skip = {
                r
                for r, (i, step) in enumerate(zip(batch.substructure, batch.step))
                if i not in was_batched
                and 1 <= i <= len(subscriptions)
                and subscriptions[i - 1] is not None
                and (step < gate.k or (step == gate.k and gate.have[i - 1]))
            }
        offer_batch = self.offer_batch
        if offer_batch is not None:
            rows = [r for r in range(len(batch.substructure)) if r not in skip] if skip else None
            pick = (lambda seq: [seq[r] for r in rows]) if rows is not None else (lambda seq: seq)
            accepted = offer_batch(pick(batch.substructure), pick(batch.step), pick(batch.u), pick(batch.law), now)
        else:
            accepted = False
            for r, (i, step, u, law) in enumerate(batch.commands()):
                if r not in skip:
                    accepted |= self.offer(i, i, step, u, True, now, law) is Verdict.ACCEPTED
        if accepted:
            self.advance()

    # -- which topics are read ----------------------------------------------------------------
    def is_batched(self, i: int) -> bool:
        """Whether a host's batch carries substructure i's commands."""
        return any(i in hosted for hosted in self.batched.values())

    def drop_claim(self, i: int) -> None:
        """Substructure i timed out: its host may be gone, so its control topic is read again (poll)."""
        for hosted in self.batched.values():
            hosted.discard(i)

    def poll(self) -> None:
        """Between spins: read the control topics no host's batch carries, and no others (never in a callback)."""
        if self.local is not None:
            return
        claimed = set().union(*self.batched.values())  # (is_batched of each: O(N x hosts) Python)
        for idx, sub in enumerate(self.subscriptions):
            batched = idx + 1 in claimed
            if sub is None and not batched:
                self.subscriptions[idx] = self._subscription(idx + 1)
            elif sub is not None and batched:
                self.node.destroy_subscription(sub)
                self.subscriptions[idx] = None

    def departed(self) -> list[int]:
        """Substructures whose controller was on its control topic and left before its first answer (once each)."""
        gone = []
        for idx, sub in enumerate(self.subscriptions):
            if sub is None or self.gate.answered_once[idx] or self.gate.gone[idx]:
                continue
            if sub.get_publisher_count():
                self.controller_seen[idx] = True
            elif self.controller_seen[idx]:
                gone.append(idx + 1)
        return gone
