"""A controller's step synchroniser and law schedule (ROS-free).

:class:`StepSynchroniser` decides when a controller can compute step k: it
needs its own step-k measurement and those of its neighbours, all of the
stage it knows from the assembly state. A measurement of a newer stage than
the assembly state known is held until that state arrives, so neighbour
lists and gain positions are always those of the step's stage. A measurement
of an older stage than the newest state known (the manager publishes stage
s+1's state while the plant still waits for step k of stage s, so a
controller that reads the state first, e.g. slowed by a flood of forged
states, sees step k after it) is computed with that older stage's
neighbours and position, kept until a step of a newer stage is answered: it
used to wait for a state of its stage that never came again, and the plant
timed that controller out. A controller that starts late answers the newest
step only, not the history of the (transient-local) topics.

:class:`LawSchedule` holds the law in effect and a switch requested for a
later step (``switch_law``): the new law computes every step from
``at_step`` on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lss_core.control.base import ControlLaw, Measurement, position_of


@dataclass(frozen=True)
class StepInputs:
    """What the law needs for one step: own and neighbours' measurements (m, m/s), the position, the stamp."""

    step: int
    own: Measurement
    neighbours: tuple[Measurement, ...]
    position: str
    stamp: Any


def structure_problem(stage: int, substructures: dict[int, list[int]]) -> str | None:
    """Why the structure of an assembly state is not one (None: it is): it must list substructures
    1..``stage``, each with neighbours that are attached and list it back. O(N) for N substructures."""
    if len(substructures) != stage or sorted(substructures) != list(range(1, stage + 1)):
        return f"stage {stage} must list substructures 1..{stage}, not {sorted(substructures)}"
    for i, neighbours in substructures.items():
        for j in neighbours:
            if j not in substructures or i not in substructures[j] or j == i:
                return f"substructure {i} lists neighbour {j}, which does not list it back"
    return None


class StepSynchroniser:
    """Buffers measurements of substructure ``index`` and its chain neighbours until a step is complete.

    Parameters
    ----------
    index : int
        1-based substructure this controller controls.
    last : int
        Substructures of the plan (0: unknown); none past it is read.
    """

    def __init__(self, index: int, last: int = 0) -> None:
        if index < 1:
            raise ValueError(f"substructure index {index} must be >= 1")
        self.index = index
        #: Substructures whose measurements this controller may read: itself and its chain neighbours.
        self.reads = [j for j in (index - 1, index, index + 1) if j >= 1 and (not last or j <= last)]
        self.stage = 0  # stage of the assembly state known
        self.neighbours: list[int] = []
        self.n_present = 0
        self.answered = -1  # last step handed out
        self.newest_own = -1  # newest step of our own measurement seen
        self._buffer: dict[int, dict[int, tuple]] = {}  # step -> {j: (y, ydot, stage, stamp)}
        #: Stage -> (neighbours, substructures present) of each state known whose steps may still come:
        #: the newest, and older ones until a step of a newer stage is answered (one or two entries).
        self._structures: dict[int, tuple[list[int], int]] = {}

    def on_state(
        self, stage: int, substructures: dict[int, list[int]], structure_checked: bool = False
    ) -> tuple[list[StepInputs], list[int]]:
        """An assembly state: ``substructures`` maps each 1-based index to its neighbours.

        Returns the steps now complete and the neighbours that were refused
        (not adjacent in the chain). A state that does not list this
        substructure, or of an older stage than the one known, is ignored.
        ``structure_checked``: :func:`structure_problem` found nothing wrong with it already (a host checks a
        state once for all its controllers): only its stage is checked against this controller's.
        """
        mine = substructures.get(self.index)
        if mine is None or self.state_problem(stage, substructures, structure_checked) is not None:
            return [], []
        self.stage = stage
        self.n_present = len(substructures)
        neighbours = sorted(int(j) for j in mine)
        refused = [j for j in neighbours if j not in self.reads]
        self.neighbours = [j for j in neighbours if j in self.reads]
        self._structures[stage] = (self.neighbours, self.n_present)
        ready = []
        for step in sorted(self._buffer):
            ready.extend(self._try(step))
        return ready, refused

    def state_problem(
        self, stage: int, substructures: dict[int, list[int]], structure_checked: bool = False
    ) -> str | None:
        """Why an assembly state cannot be the run's next one, or None.

        Stages only grow; a state lists substructures 1..stage, each with
        neighbours that are attached and list it back (:func:`structure_problem`,
        skipped when ``structure_checked``).
        """
        if stage < self.stage:
            return f"stage {stage} is older than the stage {self.stage} known"
        if stage < self.n_present:
            return f"stage {stage} lists fewer substructures than the {self.n_present} known"
        return None if structure_checked else structure_problem(stage, substructures)

    def on_measurement(self, j: int, step: int, y: float, ydot: float, stage: int, stamp=None) -> list[StepInputs]:
        """Substructure ``j``'s measurement of ``step``; returns the step if it is now complete."""
        if step <= self.answered or j not in self.reads:
            return []  # history of a transient-local topic, a duplicate, or not ours to read
        if j == self.index:
            self.newest_own = max(self.newest_own, step)
        self._buffer.setdefault(step, {})[j] = (y, ydot, stage, stamp)
        return self._try(step)

    def _try(self, step: int) -> list[StepInputs]:
        got = self._buffer.get(step)
        if not got or self.index not in got or step < self.newest_own:
            return []  # a node started late answers the newest step only, not the topic's history
        for old in [s for s in self._buffer if s < step]:
            del self._buffer[old]  # neighbours' history older than our first own step
        own = got[self.index]
        stage = own[2]
        structure = self._structures.get(stage)
        if structure is None:
            return []  # wait for the assembly state of this stage
        neighbours, n_present = structure
        if any(j not in got for j in neighbours):
            return []
        inputs = StepInputs(
            step,
            Measurement(own[0], own[1]),
            tuple(Measurement(got[j][0], got[j][1]) for j in neighbours),
            position_of(self.index, n_present),
            own[3],
        )
        for s in [s for s in self._buffer if s <= step]:
            del self._buffer[s]
        self.answered = step
        if len(self._structures) > 1:
            for s in [s for s in self._structures if s < stage]:
                del self._structures[s]  # no later step is of an older stage: stages only grow
        return [inputs]


class LawSchedule:
    """The law in effect and one pending switch; :meth:`law_for` applies the switch at its step."""

    #: Switches requested of any schedule of this process so far: a controller host reuses the grouping of a
    #: steady step while it is unchanged (one comparison, not a look at each hosted controller's schedule).
    requested = 0

    def __init__(self, law: ControlLaw) -> None:
        self.law = law
        self.pending: tuple[ControlLaw, int] | None = None  # (law, first step) of a switch not yet in effect

    def law_for(self, step: int) -> tuple[ControlLaw, bool]:
        """The law that computes ``step``, and whether a switch took effect with it."""
        if self.pending is not None and step >= self.pending[1]:
            self.law, self.pending = self.pending[0], None
            return self.law, True
        return self.law, False

    def request(self, law: ControlLaw, at_step: int, next_step: int, strict: bool) -> tuple[bool, int, str]:
        """Switch to ``law`` from ``at_step`` (0: ``next_step``, the next step to compute).

        STRICT (``strict``) fails on any error and installs even an
        identical law; BEST_EFFORT answers ok when the requested law and
        parameters are already in place. Returns (ok, effective step, message).
        """
        at = int(at_step) or next_step
        if at < next_step:
            return False, 0, f"step {at} is already computed (next step is {next_step})"
        current = self.pending[0] if self.pending is not None else self.law
        if law.same_as(current) and not strict:
            return True, at, f"{law.name} with these parameters is already in place"
        self.pending = (law, at)
        LawSchedule.requested += 1
        return True, at, f"{law.name} from step {at}"
