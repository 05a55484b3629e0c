"""A reader of a run channel that takes every waiting sample, checks it, and drops the forged ones.

A peer on the domain without the run's key can publish on any topic. A
KEEP_LAST reader shared by every writer keeps the newest samples whoever sent
them, so a forged sample that lands after the real one and before it is taken
used to push it out (``/lss/plant/step`` and ``/lss/assembly_state`` had depth 1,
``/lss/controller_hosts`` depth 100): the real step, state or announcement was
lost before its MAC could be checked. An :class:`AuthenticReader` therefore

- reads through a KEEP_ALL history (``ros_graph.qos_profiles()``'s
  ``*_reader`` profiles): nothing that DDS delivered is dropped before it is
  taken, and a reliable writer's samples wait in the writer when the reader's
  history is full (the DDS resource limits), so the real writer's samples are
  delayed by a flood, never replaced;
- takes every sample waiting when one arrives (one callback drains the
  reader), checks each (``check``: decode and authenticate; None means refused),
  counts and drops the refused ones, and hands the authentic ones to
  ``deliver`` in the order they came, or only the newest of them
  (``newest``: the key that orders them, e.g. the step): a controller that
  joins late, or fell behind, answers the newest step instead of every step the
  latched topic replays, as the depth-1 reader did;
- logs the first refusal and then at most one line per :data:`LOG_PERIOD`
  with the count since, so a flood cannot flood the log too.

rclpy's message info carries no writer identity (no publisher GID in rclpy
7.1.6), so a forged sample cannot be traced to its writer and that writer
ignored from then on: each sample is checked on its own (a MAC is about 1 µs).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from lss_ros import spin_slices

#: Wall s between two log lines about refused samples on one channel (the first is logged at once).
LOG_PERIOD = 10.0
#: Samples one callback takes at most before it hands over what it has (the rest come with the next one).
MAX_TAKE = 1000
#: Bytes of samples a reader keeps while its signer knows no run yet (the newest are kept).
MAX_HELD_BYTES = 16 * 2**20


class RejectionLog:
    """Counts refused samples of one channel and logs the first, then at most one line per ``period`` s.

    ``logger``: an rclpy logger; ``what``: the channel in words (e.g. "plant step on /lss/plant/step").
    """

    def __init__(self, logger, what: str, period: float = LOG_PERIOD, clock=time.monotonic) -> None:
        self.logger = logger
        self.what = what
        self.period = float(period)
        self.clock = clock
        #: Samples refused in all.
        self.count = 0
        self._logged_count = 0
        self._logged_at: float | None = None

    def refused(self, n: int = 1) -> None:
        """``n`` more samples refused."""
        self.count += n
        now = self.clock()
        if self._logged_at is None:
            self.logger.warning(
                f"refused an unauthenticated {self.what} (a peer without the run's key: counted from now on)"
            )
        elif now - self._logged_at >= self.period:
            self.logger.warning(
                f"refused {self.count - self._logged_count} more unauthenticated {self.what} "
                f"in {now - self._logged_at:.0f} s ({self.count} in all)"
            )
        else:
            return
        self._logged_at, self._logged_count = now, self.count


class AuthenticReader:
    """``node``'s reader of ``topic`` (``msg_type``, raw CDR) through ``qos``, which hands on authentic samples only.

    ``check(data: bytes)`` returns the sample decoded and authenticated, or None (refused);
    ``deliver(value)`` is called for each authentic sample, in arrival order, or with
    ``newest(value)`` (a sortable key) for the newest of those taken together only;
    ``on_refused(n)``: called with the count of samples refused by one callback (a node's counters);
    ``what``: the channel in words for the log.
    """

    def __init__(
        self,
        node,
        msg_type,
        topic: str,
        qos,
        check: Callable[[bytes], object | None],
        deliver: Callable[[object], None],
        what: str,
        newest: Callable[[object], object] | None = None,
        on_refused: Callable[[int], None] | None = None,
    ) -> None:
        self.node = node
        self.msg_type = msg_type
        self.check = check
        self.deliver = deliver
        self.newest = newest
        self.on_refused = on_refused
        self.log = RejectionLog(node.get_logger(), f"{what} on {topic}")
        #: Samples refused (and counted) while the signer knew no run yet (an external host before its first
        #: load, or nodes started without $LSS_RUN_ID), newest last, up to :data:`MAX_HELD_BYTES`: checked again
        #: if it joins one, and the run's delivered (the latched state came before the first load).
        self.held: list[bytes] = []
        self._held_bytes = 0
        self._signer = getattr(check, "signer", None)
        if self._signer is not None and self._signer.base is not None and self._signer.run_id is None:
            self._signer.on_join.append(self._joined)
        #: Readers taken first whenever this one has a sample (:meth:`drain`): the lockstep's reader before a
        #: flooded channel's. The EventsExecutor calls back in arrival order, so a plant step that came
        #: behind thousands of forged states would wait for all their callbacks.
        self.first: list[AuthenticReader] = []
        self.subscription = node.create_subscription(msg_type, topic, self._on_sample, qos, raw=True)

    @property
    def rejected(self) -> int:
        """Samples refused so far."""
        return self.log.count

    def _take_waiting(self, first: bytes | None) -> list[bytes]:
        """``first`` and every sample waiting in the reader's history (up to :data:`MAX_TAKE`), oldest first."""
        taken = [] if first is None else [first]
        sub = self.subscription
        try:
            with sub.handle:
                while len(taken) < MAX_TAKE:
                    got = sub.handle.take_message(self.msg_type, True)
                    if got is None:
                        break
                    taken.append(got[0])
        except Exception:  # the subscription was destroyed meanwhile (rclpy's InvalidHandle): what we have
            pass
        return taken

    def _joined(self, run_id: str) -> None:
        """The signer joined a run: what was held is checked again (and refused for good if not the run's)."""
        held, self.held, self._held_bytes = self.held, [], 0
        if held:
            self._check_all(held, hold=False, count=False)  # each was counted when it came

    def drain(self) -> None:
        """Take, check and hand on what waits in this reader now (its callbacks for them then find nothing)."""
        waiting = self._take_waiting(None)
        if waiting:
            self._check_all(waiting, hold=True)

    def _on_sample(self, data: bytes) -> None:
        for reader in self.first:
            reader.drain()
        self._check_all(self._take_waiting(data), hold=True)
        spin_slices.due()  # a flood's callbacks keep the executor busy: the process's loop runs all the same

    def _check_all(self, samples, hold: bool, count: bool = True) -> None:
        good = []
        refused = 0
        holding = hold and self._signer is not None and self._signer.base is not None and self._signer.run_id is None
        for sample in samples:
            try:
                value = self.check(sample)
            except Exception:  # a forged sample that fails to decode in a way the codec did not foresee
                value = None
            if value is None:
                refused += 1
                if holding:  # refused for now; checked again if the signer joins a run
                    self.held.append(bytes(sample))
                    self._held_bytes += len(sample)
                    while self._held_bytes > MAX_HELD_BYTES and len(self.held) > 1:
                        self._held_bytes -= len(self.held.pop(0))
            else:
                good.append(value)
        if refused and count:
            self.log.refused(refused)
            if self.on_refused is not None:
                self.on_refused(refused)
        if not good:
            return
        if self.newest is not None:
            good = [max(good, key=self.newest)]
        for value in good:
            self.deliver(value)


# -- checks of the run's channels -----------------------------------------------------------------------


def plant_step_check(signer, topic: str | None = None, decode=None, full_checks_per_s: float | None = None):
    """``check`` for ``/lss/plant/step``: the decoded :class:`lss_ros.wire.PlantStep` if well formed and the
    run's, signed for ``topic`` (default the plant step's). ``decode``: bytes -> PlantStep, raising
    :class:`lss_ros.wire.DecodeError` (default :func:`lss_ros.wire.decode_plant_step`).

    The MAC is checked on the bytes before they are decoded, as the plant writes them
    (:func:`lss_ros.message_auth.bytes_authentic`: one MAC, 2.5 µs at N = 5); bytes that check does not
    take are decoded and checked in full at most ``full_checks_per_s`` (default :data:`FULL_CHECKS_PER_S`)
    times a second, and refused unchecked beyond. Decoding every forged step first (9 µs at N = 5, 115 µs
    at N = 1000, then its MAC) left the readers behind a flood of 5,000 forged steps a second: the run
    stood still for the whole flood."""
    from lss_ros import message_auth, wire

    decode = decode or wire.decode_plant_step
    well_formed, authentic, fast = wire.well_formed_step, message_auth.wire_authentic, message_auth.bytes_authentic
    cls = wire.PlantStep

    def full(data: bytes, verified):
        try:
            p = decode(data)
        except wire.DecodeError:
            return None
        return p if well_formed(p) and (verified or authentic(signer, p, topic, data)) else None

    budget = _Budget(FULL_CHECKS_PER_S if full_checks_per_s is None else full_checks_per_s)
    check = _bytes_first(lambda data: fast(signer, cls, data, topic), full, budget)
    check.signer = signer
    return check


def _bytes_first(fast, full, budget, skip=None):
    """A ``check`` that takes what ``fast(data)`` vouches for on the bytes as they came (a few µs, no decoding)
    and checks anything else in full at most as often as ``budget`` allows, refusing the rest unchecked: a
    flood of forged samples costs a reader the fast check each. ``full(data, verdict)`` decodes (and, unless
    the fast ``verdict`` vouched, authenticates); ``skip(data)`` refuses before both, spending nothing."""

    def check(data: bytes):
        if skip is not None and skip(data):
            return None
        verdict = fast(data)
        if not verdict and not budget.take():
            return None
        return full(data, verdict)

    return check


def wire_check(signer, decode, topic: str | None = None):
    """``check`` for a lockstep message decoded by ``decode`` (an :mod:`lss_ros.wire` decoder): it if the run's,
    signed for ``topic`` (default the topic its fields name, :func:`lss_ros.message_auth.topic_of`)."""
    from lss_ros import message_auth, wire

    def check(data: bytes):
        try:
            m = decode(data)
        except wire.DecodeError:
            return None
        return m if message_auth.wire_authentic(signer, m, topic, data) else None

    check.signer = signer
    return check


#: Full checks (:func:`lss_ros.state_bytes.state_authentic_bytes`, ~45 µs) of assembly states that the fast
#: check did not take, per second and reader at most (and a burst of as many): the run's manager writes
#: states the fast check takes; a flood of forged ones costs a reader the fast check each, no more.
FULL_CHECKS_PER_S = 100.0


class _Budget:
    """A token bucket: :meth:`take` is True at most ``rate`` times a second (``rate`` at once after a quiet s)."""

    __slots__ = ("clock", "rate", "tokens", "updated")

    def __init__(self, rate: float, clock=None) -> None:
        self.rate, self.clock = float(rate), clock or time.monotonic
        self.tokens, self.updated = float(rate), self.clock()

    def take(self) -> bool:
        now = self.clock()
        self.tokens = min(self.rate, self.tokens + (now - self.updated) * self.rate)
        self.updated = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


def message_check(signer, msg_type, topic: str | None = None, full_checks_per_s: float = FULL_CHECKS_PER_S):
    """``check`` for a message read as an object (``msg_type``): the deserialized message if its MAC is the
    run's for ``topic`` (default its type's topic, :func:`lss_ros.message_auth.topic_of`).

    An ``lss_msgs/AssemblyState`` is checked on its bytes before it is decoded: first as the run's manager
    writes it (:func:`lss_ros.state_bytes.state_authentic_fast`, a few µs), else in full
    (:func:`lss_ros.state_bytes.state_authentic_bytes`) at most ``full_checks_per_s`` times a second; a
    state beyond is refused unchecked. Before both, a reader bound to a run refuses a state whose
    ``header.frame_id`` names another run or none (:func:`lss_ros.state_bytes.state_of_another_run`, ~1 µs):
    a flood of such states neither costs MACs nor spends the full checks' budget that a real state
    serialized otherwise needs. A flood of forged states then costs a reader what its MACs cost
    (decoding each and encoding it again to check it took 110 µs: a flood of 8,800 a second was a whole
    core in every reader process)."""
    from rclpy.serialization import deserialize_message

    from lss_ros import message_auth, state_bytes

    if msg_type.__name__ == "AssemblyState" and msg_type.__module__.startswith("lss_msgs"):
        fast, full = state_bytes.state_authentic_fast, state_bytes.state_authentic_bytes

        def state_in_full(data: bytes, verdict):
            if verdict == "if finished":  # a host of no run yet: another run's state, taken only if finished
                msg = deserialize_message(data, msg_type)
                return msg if msg.finished else None
            return deserialize_message(data, msg_type) if verdict or full(signer, data, topic) else None

        check = _bytes_first(
            lambda data: fast(signer, data, topic),
            state_in_full,
            _Budget(full_checks_per_s),
            # names no run or another (~1 µs): no MAC, no full check spent on it
            skip=lambda data: state_bytes.state_of_another_run(signer, data),
        )

    elif msg_type.__name__ == "ControllerHostAnnouncement" and msg_type.__module__.startswith("lss_msgs"):
        # As a state: the bytes a host writes (message_auth.announcement_encoded) first, else in full within
        # the budget. Decoding each forged announcement first (42 µs) left the manager behind a flood of
        # 8,000 a second, and the real host's latched announcement waited behind it past host_wait.
        fast = message_auth.announcement_bytes_authentic

        def announcement_in_full(data: bytes, verified):
            msg = deserialize_message(data, msg_type)
            return msg if verified or message_auth.authentic(signer, msg, topic) else None

        check = _bytes_first(lambda data: fast(signer, data, topic), announcement_in_full, _Budget(full_checks_per_s))

    else:

        def check(data: bytes):
            msg = deserialize_message(data, msg_type)
            return msg if message_auth.authentic(signer, msg, topic) else None

    check.signer = signer
    return check
