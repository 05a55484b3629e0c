"""The plant reads the control topics of hosted controllers that timed out again, a few at a time.

A host's batch carries its controllers' commands, so the plant reads no control topic of theirs
(:class:`lss_ros.command_paths.CommandSources`). When one of them times out, its host may be gone and the
controller may come back on its own topic, so the plant drops the host's claim and subscribes to the topic
again. A host of 500 controllers that dies made 500 such subscriptions in one poll, and at N = 1000 each
one costs the plant milliseconds of Fast DDS endpoint matching against the thousands of endpoints on the
domain (and every other participant as much again): the plant stood still for seconds, with no step and
no status, so the assembly manager took it for dead ("the plant is gone"). A restarted host whose first
batch lists only the few nodes it has created so far does the same: every other substructure of its range
is claimed by no batch any more, and its topic was read at once.

- :class:`PlantCommandSources` is the plant's :class:`CommandSources` whose ``poll`` creates subscriptions
  for at most :data:`REREAD_BUDGET` wall s per call (at least one), the rest at the next polls; it drops
  subscriptions as before.
- :class:`ControlTopicRereads` drops a timed-out controller's claim only if its host sent no batch since the
  timeout (a live host that was slow claims it again with its next batch: reading its topic would be undone
  at once) and it is still lost.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from lss_ros import ros_graph
from lss_ros.command_paths import CommandSources

#: Wall s of new control-topic subscriptions per poll (the plant polls every ~0.2 s between spins: ~10 % of it).
REREAD_BUDGET = 0.02
#: Wall s after a timeout before its claim may be dropped: a live host's next batch (one a plant step) comes
#: well within it and keeps the claim.
CLAIM_GRACE = 0.5


#: The claim of the controllers of a run whose controllers are all hosted (``batched``), before a host's batch
#: lists them: the name of no host (a host never sends a batch under it).
HOSTS_TO_COME = "(the hosts' batches, to come)"


class PlantCommandSources(CommandSources):
    """:class:`CommandSources` whose :meth:`poll` spreads new subscriptions over polls (``budget`` wall s each).

    ``batched``: the run's controllers are all hosted (the plant's ``controllers_batched``), so a substructure
    attached is claimed by :data:`HOSTS_TO_COME` instead of being read on its control topic, until a host's
    batch lists it: at N = 1000 the plant's 1000 control-topic readers, matched against every hosted node's
    control writer as the hosts created them, were a large part of the start-up (the coordinator measured
    29.7 -> 22.6 s to step 0). A controller no batch ever lists times out and is read then, as one whose host
    died. ``clock``: wall s (monotonic). :attr:`created` counts the subscriptions its polls made, :attr:`cost`
    is the wall s per subscription of the last poll that made one.
    """

    def __init__(
        self,
        *args,
        budget: float = REREAD_BUDGET,
        clock: Callable[[], float] = time.monotonic,
        batched: bool = False,
        **kw,
    ):
        super().__init__(*args, **kw)
        self.budget = float(budget)
        self.clock = clock
        self.created = 0
        self.cost: float | None = None
        self.hosts_to_come: set[int] | None = set() if batched and self.local is None else None
        if self.hosts_to_come is not None:
            self.batched[HOSTS_TO_COME] = self.hosts_to_come

    def add_substructure(self, i: int) -> None:
        """Substructure i was attached: read its control topic, unless a host's batch is to carry it."""
        if self.hosts_to_come is None:
            super().add_substructure(i)
            return
        self.controller_seen.append(False)
        self.control_topics.append(ros_graph.control_topic(i))
        self.subscriptions.append(None)
        self.hosts_to_come.add(i)

    def unread(self) -> int:
        """Control topics no batch carries that are not read yet (waiting for a poll's budget)."""
        if self.local is not None:
            return 0
        claimed = set().union(*self.batched.values())
        return sum(1 for idx, sub in enumerate(self.subscriptions) if sub is None and idx + 1 not in claimed)

    def poll(self) -> None:
        """Between spins: read the control topics no host's batch carries (for at most ``budget`` wall s of new
        subscriptions, at least one), and no others."""
        if self.local is not None:
            return
        claimed = set().union(*self.batched.values())
        clock = self.clock
        t0 = clock()
        made = 0
        for idx, sub in enumerate(self.subscriptions):
            batched = idx + 1 in claimed
            if sub is None and not batched:
                if made and clock() - t0 >= self.budget:
                    continue  # the next poll goes on
                self.subscriptions[idx] = self._subscription(idx + 1)
                made += 1
            elif sub is not None and batched:
                self.node.destroy_subscription(sub)
                self.subscriptions[idx] = None
        if made:
            self.created += made
            self.cost = (clock() - t0) / made

    def _on_batch(self, data: bytes) -> None:
        super()._on_batch(data)
        if self.hosts_to_come:
            self.hosts_listed()

    def hosts_listed(self) -> None:
        """What the hosts' latest batches list is theirs now: no longer claimed as to come (a host that then
        unloads one, a node swap, leaves it to be read on its topic)."""
        to_come = self.hosts_to_come
        for hosted in list(self.batched.values()):
            if hosted is not to_come:
                to_come.difference_update(hosted)


class ControlTopicRereads:
    """Which timed-out hosted controllers' claims the plant drops (so that their topics are read again).

    ``commands``: the plant's :class:`CommandSources` (``batched``: host -> the set its latest batch listed;
    each batch replaces its host's set, so another set at a substructure's turn means a newer batch;
    ``drop_claim``); ``is_lost(i)``: whether the 1-based substructure i is still substituted (the gate).
    """

    def __init__(
        self,
        commands,
        is_lost: Callable[[int], bool],
        grace: float = CLAIM_GRACE,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.commands = commands
        self.is_lost = is_lost
        self.grace = float(grace)
        self.clock = clock
        #: Timed-out substructure -> (the claims, sets of ``commands.batched`` holding it, it had then; wall s).
        self._claims: dict[int, tuple[tuple[set, ...], float]] = {}
        self.dropped = 0

    def timed_out(self, substructures: Iterable[int]) -> None:
        """These controllers timed out (the plant's gate substituted their commands)."""
        claims = self.commands.batched.values()
        now = self.clock()
        for i in substructures:
            if i not in self._claims:
                claim = tuple(hosted for hosted in claims if i in hosted)
                if claim:  # hosted: a batch carried it (else its topic is read already)
                    self._claims[i] = (claim, now)

    @property
    def pending(self) -> int:
        return len(self._claims)

    def poll(self) -> list[int]:
        """Drop the claims of those still lost whose host sent no batch in the :data:`CLAIM_GRACE` s since
        their timeout; then ``commands.poll()``. Returns the substructures whose claims were dropped now."""
        dropped = []
        if self._claims:
            current = list(self.commands.batched.values())
            now = self.clock()
            for i, (claim, at) in list(self._claims.items()):
                claimers = [hosted for hosted in current if i in hosted]
                newer = any(all(hosted is not old for old in claim) for hosted in claimers)
                if newer or not claimers or not self.is_lost(i):
                    # A newer batch lists it, or none does (poll reads it), or it answers again: nothing to drop.
                    del self._claims[i]
                elif now - at >= self.grace:
                    del self._claims[i]
                    self.commands.drop_claim(i)
                    dropped.append(i)
            self.dropped += len(dropped)
        self.commands.poll()
        return dropped
