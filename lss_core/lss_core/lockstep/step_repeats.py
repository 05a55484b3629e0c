"""When the plant sends its step again: a reader flooded with forged plant steps can lose the real one.

Every reader of ``/lss/plant/step`` keeps its newest samples (``lss_ros.ros_graph.PLANT_STEP_READER_DEPTH``).
A reader that takes fewer samples than come (a flood of forged steps on a loaded machine) falls that many
behind, and from then on each new sample pushes the oldest out, the real step among them: its controller
never answers that step, and the plant waits for it until the flood wait (10 command timeouts) substitutes
the command. So while a peer writes on the plant step's topic and step k has waited :data:`REPEAT_AFTER`
since it (or its last repeat) went out, the plant sends step k again, the same bytes and MAC. Its readers
take a step they already have as nothing new: a controller or host answers a step once, the manager acks it
once, a run's recorder writes it once.
"""

from __future__ import annotations

#: Wall s a step waits, while a peer writes on the plant step's topic, before it is sent again (and between
#: two repeats).
REPEAT_AFTER = 0.5


class StepRepeats:
    """Whether the waiting step is due to go out again (:meth:`due`); :attr:`count` repeats so far."""

    def __init__(self, period: float = REPEAT_AFTER) -> None:
        self.period = float(period)
        self.sent_at: float | None = None
        self.count = 0

    def sent(self, now: float) -> None:
        """A new step went out at wall time ``now`` (s)."""
        self.sent_at = now

    def due(self, now: float, waiting: bool, flooded: bool) -> bool:
        """At wall time ``now`` (s): True (and counted) if the step that went out is to be sent again, because
        it still ``waiting`` (for commands or the ack) while ``flooded`` (a writer not the plant's on its
        topic) for :attr:`period` since it or its last repeat went out."""
        if not (waiting and flooded) or self.sent_at is None or now - self.sent_at < self.period:
            return False
        self.sent_at = now
        self.count += 1
        return True
