"""What to attach when: the decisions of an assembly plan, step by step.

Shared by the offline loop and the assembly-manager node, so both grow the
structure at the same steps. After the outputs of step k are known,
:meth:`AssemblySchedule.after_step` says which substructures to attach at
the next step boundary (they are present from t_{k+1} on) and whether the
run ends after step k.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lss_core.plan import Plan
from lss_core.stage_rule import StageClock


@dataclass(frozen=True)
class ScheduleDecision:
    """``append``: type names to attach at boundary k+1, in order; ``finish``: end after step k."""

    append: tuple = ()
    finish: bool = False


@dataclass
class AssemblySchedule:
    """Stage bookkeeping of one run of ``plan``.

    Without a ``stage_end`` rule, stage i is present from its start step
    (:func:`lss_core.plan.step_of_time`, the rule swaps use too) and the run ends at t_end. With a rule, the
    next stage is attached at the boundary after the rule ends the current
    one, and the run ends when the last stage ends (or at t_end).
    """

    plan: Plan
    n_attached: int = 0
    stage_started_at: list[float] = field(default_factory=list)
    settling_time: list[float] = field(default_factory=list)
    _clock: StageClock | None = None

    def attach_initial(self) -> list[str]:
        """Attach the stages present at t = 0 and return their types, in order (call once, first)."""
        if self.n_attached:
            raise RuntimeError("the initial stages are already attached")
        if self.plan.stage_end is not None:
            stages = self.plan.stages[:1]
        else:
            stages = [s for s in self.plan.stages if s.step(self.plan.h) == 0]
        self._attached(len(stages), 0.0)
        return [s.type_name for s in stages]

    def _attached(self, count: int, t: float) -> None:
        for _ in range(count):
            self.n_attached += 1
            self.stage_started_at.append(t)
            self.settling_time.append(math.nan)
        if self.plan.stage_end is not None and count:
            self._clock = StageClock(self.plan.stage_end, t)

    def after_step(self, k: int, y: np.ndarray) -> ScheduleDecision:
        """Decide from step k's outputs ``y`` (m, one per attached substructure)."""
        plan = self.plan
        t_next = (k + 1) * plan.h
        if plan.stage_end is not None:
            ended = self._clock.update(k * plan.h, y)
            if ended:
                self.settling_time[self.n_attached - 1] = self._clock.settling_time
            if k >= plan.n_steps or (ended and self.complete):
                return ScheduleDecision(finish=True)
            if not ended:
                return ScheduleDecision()
            nxt = plan.stages[self.n_attached].type_name
            self._attached(1, t_next)
            return ScheduleDecision(append=(nxt,))
        if k >= plan.n_steps:
            return ScheduleDecision(finish=True)
        due = [s.type_name for s in plan.stages[self.n_attached :] if s.step(plan.h) <= k + 1]
        self._attached(len(due), t_next)
        return ScheduleDecision(append=tuple(due))

    @property
    def complete(self) -> bool:
        return self.n_attached == len(self.plan.stages)
